"""Energy partition of the free expansion (Hoover 2007, section III): K/N and Phi/N plateaus, workflow."""

import json
import math

import numpy as np
import pytest

from twoview.analysis.partition import energy_partition
from twoview.errors import InputError, ReadError
from twoview.workflows.analysis import partition_workflow


def write_thermo_run(run, n=100, rows=401, dt=0.05, seed=0):
    """thermo.csv relaxing as K/N = 1.5 (1 - exp(-t/2)) + noise, Phi/N = 2 - K/N; summary.json."""
    run.mkdir()
    rng = np.random.default_rng(seed)
    steps = np.arange(rows)
    t = steps * dt
    ke = n * (1.5 * (1 - np.exp(-t / 2.0)) + 0.01 * rng.normal(size=rows))
    pe = 2.0 * n - ke
    text = "".join(f"{s},{float(ti)!r},{float(k)!r},{float(p)!r},{float(k + p)!r}\n" for s, ti, k, p in zip(steps, t, ke, pe))
    (run / "thermo.csv").write_text("step,time,ke,pe,etotal\n" + text)
    (run / "summary.json").write_text(json.dumps({"dt": dt, "n_particles": n, "scene": "synthetic",
                                                  "engine": "test"}))
    return t, ke / n, pe / n


def test_plateau_over_the_last_quarter(tmp_path):
    t, ke, pe = write_thermo_run(tmp_path / "run")
    p = energy_partition(tmp_path / "run")
    assert p["n_particles"] == 100
    assert np.allclose(p["ke_per_particle"], ke) and np.allclose(p["pe_per_particle"], pe)
    win = t >= 15.0  # t runs 0..20: the last quarter starts at 15
    assert p["plateau"]["window"] == pytest.approx([15.0, 20.0]) and p["plateau"]["rows"] == win.sum() == 101
    # The window holds t_k = 15 + 0.05 k, k = 0..100: the mean of 1.5 (1 - exp(-t/2)) there is a geometric sum,
    # 1.5 - 1.5 e^{-7.5} (1 - e^{-0.025 * 101}) / (101 (1 - e^{-0.025})); the noise (std 0.01) moves it by ~1e-3.
    geometric = 1.5 - 1.5 * math.exp(-7.5) * (1 - math.exp(-0.025 * 101)) / (101 * (1 - math.exp(-0.025)))
    assert p["plateau"]["ke_per_particle"]["mean"] == pytest.approx(geometric, abs=3 * 0.01 / math.sqrt(101))
    assert p["plateau"]["pe_per_particle"]["std"] == pytest.approx(p["plateau"]["ke_per_particle"]["std"], rel=1e-12)
    # 1.5 (1 - e^{-t/2}) over t in [15, 20]: within 1e-3 of 3/2, noise 0.01/sqrt(101) = 1e-3.
    assert p["plateau"]["ke_per_particle"]["mean"] == pytest.approx(1.5, abs=5e-3)
    assert p["plateau"]["e_per_particle"]["mean"] == pytest.approx(2.0, abs=1e-12)  # E/N = 2 by construction
    # The paper's mean-field values: K/N 0 -> 3/2, Phi/N 2 -> 1/2 for rho 4 -> 1 at E/N = 2.
    mf = p["mean_field"]
    assert (mf["ke_per_particle"], mf["pe_per_particle"], mf["e_per_particle"]) == (1.5, 0.5, 2.0)
    assert mf["initial"]["pe_per_particle"] == 2.0 and mf["initial"]["rho"] == 4.0
    whole = energy_partition(tmp_path / "run", tail=1.0)
    assert whole["plateau"]["rows"] == 401


def test_bad_tail_and_missing_files(tmp_path):
    write_thermo_run(tmp_path / "run")
    for tail in (0.0, -0.1, 1.5, float("nan")):
        with pytest.raises(InputError, match="tail"):
            energy_partition(tmp_path / "run", tail=tail)
    (tmp_path / "empty").mkdir()
    with pytest.raises(ReadError):
        energy_partition(tmp_path / "empty")


def test_partition_workflow_writes_files_and_refuses_existing(tmp_path):
    write_thermo_run(tmp_path / "run")
    partition_workflow(tmp_path / "run", tmp_path / "out")
    data = json.loads((tmp_path / "out" / "partition.json").read_text())
    assert (tmp_path / "out" / "partition.png").is_file()
    assert len(data["time"]) == 401 and data["plateau"]["ke_per_particle"]["mean"] == pytest.approx(1.5, abs=5e-3)
    assert data["mean_field"]["pe_per_particle"] == 0.5
    with pytest.raises(InputError, match="already holds"):
        partition_workflow(tmp_path / "run", tmp_path / "out")
    assert not any(p.name.startswith(".out2") for p in tmp_path.iterdir())
    with pytest.raises(ReadError):
        partition_workflow(tmp_path / "nope", tmp_path / "out2")  # failure leaves no output directory
    assert not (tmp_path / "out2").exists()
    assert not any(p.name.startswith(".out2") for p in tmp_path.iterdir())


def test_plateau_of_an_alternating_tail_has_its_closed_form(tmp_path):
    # K/N = 1.5 + 0.01 (-1)^k on the last quarter (101 rows, 51 of them +): mean 1.5 + 0.01/101 and, from
    # E[x^2] - mean^2 with deviations +-0.01, std 0.01 sqrt(1 - 1/101^2); the earlier rows (K/N = 0) must not count.
    run = tmp_path / "alt"
    run.mkdir()
    steps = np.arange(401)
    t = 0.05 * steps
    ke = np.where(t >= 15.0, 1.5 + 0.01 * (-1.0) ** steps, 0.0)
    rows = "".join(f"{k},{float(ti)!r},{float(e)!r},{float(2 - e)!r},2.0\n" for k, ti, e in zip(steps, t, ke))
    (run / "thermo.csv").write_text("step,time,ke,pe,etotal\n" + rows)
    (run / "summary.json").write_text(json.dumps({"dt": 0.05, "n_particles": 1}))
    p = energy_partition(run)["plateau"]
    assert p["rows"] == 101 and p["window"] == [15.0, 20.0]
    assert p["ke_per_particle"]["mean"] == pytest.approx(1.5 + 0.01 / 101, rel=1e-14)
    assert p["ke_per_particle"]["std"] == pytest.approx(0.01 * math.sqrt(1 - 1 / 101**2), rel=1e-10)
    assert p["pe_per_particle"]["mean"] == pytest.approx(0.5 - 0.01 / 101, rel=1e-14)
