"""Analyses refuse, with one line and exit code 2, the runs they do not apply to, instead of reporting inf, nan
or a constant 0 as a result.

* fields and entropy are two-dimensional: a 1D run (the chain) is refused (it gave "particle inf");
* the entropy estimators need neighbours within h and thermal motion: a run at rest or an h below the particle
  spacing is refused (it gave nan);
* an entropy change needs two frames: an ``every`` that leaves one is refused (it printed 0.0000);
* interpenetration needs two labels: a one-label run is refused (it gave 0.000 -> 0.000);
* a smoothing length whose derived quantities are not numbers (Lucy's 5/(pi h^2), the cells about h wide) is
  refused (h = 1e-300 raised ZeroDivisionError).
"""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from twoview.analysis.entropy import entropy_series
from twoview.analysis.fields import fields_at_times, grid_fields
from twoview.analysis.frames import cells_about
from twoview.analysis.mixing import interpenetration, interpenetration_series
from twoview.errors import InputError
from twoview.scenes import load_scene
from twoview.trajio import write_frame
from twoview.workflows.run import run_scene

RUN = {"steps": 50, "dump_every": 10, "thermo_every": 10, "integrator": "verlet"}  # frames 0, 10, ..., 50


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("applies")
    out = {}
    for name, sets in (("chain", []), ("free-expansion", ["n=64", "h=1.5"]),
                       ("spam-free-expansion", ["n=64", "h=1.5"])):
        out[name] = root / name
        assert run_scene(load_scene(name, sets, RUN), out[name], "reference", progress=False)["status"] == "ok"
    return out


def twoview(*args):
    return subprocess.run([sys.executable, "-m", "twoview", *map(str, args)], capture_output=True, text=True,
                          timeout=300)


def refused(r, text):
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and text in lines[0], (r.returncode, r.stderr[-600:])


def test_a_1d_run_has_no_fields_or_entropy(runs, tmp_path):
    with pytest.raises(InputError, match="two-dimensional .* 1D run"):
        entropy_series(runs["chain"], 3.0)
    with pytest.raises(InputError, match="two-dimensional .* 1D run"):
        fields_at_times(runs["chain"], 8, None, 3.0)
    refused(twoview("entropy", runs["chain"], "-o", tmp_path / "e"), "1D run")
    assert not (tmp_path / "e").exists()


def test_entropy_every_must_leave_two_frames(runs, tmp_path):
    run = runs["free-expansion"]
    # six frames: every k uses ceil(6 / k) of them; k = 5 leaves frames 0 and 50, k = 6 leaves frame 0 alone
    assert entropy_series(run, 1.5, every=5)["frame"].tolist() == [0, 5]
    for k in (6, 10, 1000):
        with pytest.raises(InputError, match=f"every = {k} leaves 1 of the run's 6 frames.*every at most 5"):
            entropy_series(run, 1.5, every=k)
    refused(twoview("entropy", run, "--every", "10", "-o", tmp_path / "e"), "leaves 1 of the run's 6 frames")


def test_entropy_needs_neighbours_and_thermal_motion(runs, tmp_path):
    # h = 0.01: far below the lattice spacing 0.5 of the free expansion at rho 4, so no particle has a neighbour
    with pytest.raises(InputError, match="particle entropy estimator is nan at t = 0: no particle has a neighbour"):
        entropy_series(runs["free-expansion"], 0.01)
    # 36 particles at rest on a lattice: T = 0 everywhere, ln 0 = -inf
    run = tmp_path / "rest"
    run.mkdir()
    x = np.stack(np.meshgrid(np.arange(6.0), np.arange(6.0)), axis=-1).reshape(-1, 2) + 0.5
    with open(run / "traj.dump", "w") as fh:
        for step in (0, 1):
            write_frame(fh, step, (0, 0, -0.5), (6, 6, 0.5), (True, True, True), np.arange(1, 37),
                        np.ones(36, int), x, np.zeros_like(x))
    (run / "summary.json").write_text(json.dumps({"dt": 1.0, "dimension": 2}))
    with pytest.raises(InputError, match="no thermal spread"):
        entropy_series(run, 1.5)


def test_interpenetration_needs_two_labels(runs, tmp_path):
    with pytest.raises(InputError, match="two labels .* has type 1 only"):
        interpenetration_series(runs["free-expansion"], 1.5)
    s = interpenetration_series(runs["spam-free-expansion"], 1.5)  # quadrants labelled 1 and 2
    assert np.all((s["interpenetration"] >= 0) & (s["interpenetration"] <= 1))
    refused(twoview("interpenetration", runs["free-expansion"], "-o", tmp_path / "i"), "two labels")


def test_smoothing_lengths_whose_derived_quantities_are_not_numbers(runs, tmp_path):
    # 5 / (pi h^2) at h = 1e-300: h^2 underflows to 0 (below the smallest double, 4.9e-324)
    assert 1e-300 * 1e-300 == 0.0
    x, v = np.array([[1.0, 1.0], [2.0, 2.0]]), np.zeros((2, 2))
    with pytest.raises(InputError, match="too small: Lucy's normalisation"):
        grid_fields(x, v, 1.0, (0, 0), (8, 8), 4, 1e-300)
    refused(twoview("fields", runs["free-expansion"], "--h", "1e-300", "-o", tmp_path / "f"), "too small")
    refused(twoview("entropy", runs["free-expansion"], "--h", "1e-300", "-o", tmp_path / "e"), "too small")
    # cells about h wide on an 8 x 8 box: (8 / 1e-150)^2 = 6.4e301 cells cannot be allocated
    assert cells_about((0, 0), (8, 8), 2.0) == (4, 4)
    assert cells_about((0, 0), (8, 8), 100.0) == (1, 1)  # at least one cell
    with pytest.raises(InputError, match="cells about h wide"):
        cells_about((0, 0), (8, 8), 1e-150)
    for bad in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(InputError, match="positive finite"):
            cells_about((0, 0), (8, 8), bad)
    with pytest.raises(InputError, match="cells about h wide"):
        interpenetration(x, np.array([1, 2]), (0, 0), (8, 8), 1e-150)
