"""The stability, scaling, table and timestep studies."""

import json

import numpy as np
import pytest

from twoview.errors import InputError
from twoview.workflows.scaling_study import run_scaling_study
from twoview.workflows.stability_study import _bisect, run_stability_study
from twoview.workflows.table_study import run_table_study
from twoview.workflows.timestep_study import crossover, pareto_front, run_study


def test_bisection_finds_a_threshold_within_tolerance():
    lo, hi, runs = _bisect(lambda dt: dt <= 0.7377, 0.01, 30, 1e-6)
    assert lo <= 0.7377 < hi and (hi - lo) / lo <= 1e-6 and runs <= 30


def test_stability_study_matches_linear_theory_on_the_chain(tmp_path):
    s = run_stability_study("chain", ["mode=all", "amplitude=0.3"], tmp_path / "s", progress=False)
    saved = json.loads((tmp_path / "s" / "study.json").read_text())
    assert {r["engine"] + "/" + r["integrator"] for r in saved["rows"]} == {"reference/rk4", "reference/verlet",
                                                                            "lammps/verlet"}
    for r in s["rows"]:
        assert set(r) >= {"engine", "integrator", "max_stable_dt", "theory_dt", "runs"}
        # Theory: w_max dt = 2 sqrt 2 (RK4), 2 (Verlet), w_max = 2: below it no mode grows, so no trial there can
        # be unstable.  Just above it a trial of 5000 steps must grow the energy beyond the bound: for RK4
        # |R(iy)|^2 = 1 + 5.03 (y - 2 sqrt 2) near the limit (y^5/36 there), and the top mode holds a quarter of
        # the energy, so |R|^(2 * 5000) > 5 needs y - 2 sqrt 2 > 6.4e-5, dt above theory by 2.3e-5 relative;
        # Verlet's growth beyond w dt = 2 is faster (|lambda| - 1 ~ sqrt(w dt - 2)).  Bisection stops at 1e-4.
        theory, lo, hi = r["theory_dt"], r["max_stable_dt"], r["first_unstable_dt"]
        assert lo < hi and hi > theory
        assert theory * (1 - 1e-4) <= lo and hi <= theory * (1 + 2.5e-5) + 1e-4 * lo
        assert r["runs"] <= 24


def test_scaling_study_records_costs_and_exponents(tmp_path):
    s = run_scaling_study("chain", [], [256, 1024], tmp_path / "c", steps=10, ranks=(1, 2), progress=False)
    assert [r["n"] for r in s["rows"]] == [256, 1024]
    assert all(r["lammps_seconds_per_step"]["2"] > 0 and r["reference_seconds_per_step"] > 0 for r in s["rows"])
    assert all(np.isfinite(v) for v in s["exponents"].values())


def test_table_study_bonds_are_exact_and_lucy_error_falls(tmp_path):
    s = run_table_study("chain", [], tmp_path / "chain", points=(100, 1000), progress=False)
    # The harmonic bond force is linear in r, so a table uniform in r reproduces it to rounding.
    assert all(r["force_max_rel_error"] < 1e-12 for r in s["rows"])
    assert s["recommended"]["force_max_rel_error"] <= 1e-6  # the tolerance shown met (which table is cheapest is timing)
    s = run_table_study("free-expansion", ["n=256"], tmp_path / "fe", points=(1000, 10000), styles=("linear",),
                        spacings=("rsq",), tolerance=1e-4, progress=False)
    e = {r["points"]: r["force_max_rel_error"] for r in s["rows"]}
    assert e[10000] < e[1000] / 5 and s["exact"]["force_max_rel_error"] < 1e-12
    assert s["recommended"] is not None and s["recommended"]["force_max_rel_error"] <= 1e-4  # the tolerance met
    s = run_table_study("free-expansion", ["n=256"], tmp_path / "none", points=(100,), styles=("linear",),
                        spacings=("rsq",), tolerance=1e-12, progress=False)
    assert s["recommended"] is None and "exact expression" in s["advice"]


def test_pareto_and_crossover_logic():
    rows = [{"engine": "reference", "integrator": i, "force_evaluations": c, "err": e, "status": "ok", "steps": 10}
            for i, c, e in (("verlet", 100, 1e-2), ("verlet", 200, 2.5e-3), ("verlet", 400, 6.25e-4),
                            ("rk4", 400, 1e-2), ("rk4", 800, 6.25e-4), ("rk4", 1600, 3.90625e-5))]
    assert [rows[i]["force_evaluations"] for i in pareto_front(rows, "err")] == [100, 200, 400, 1600]
    cx = crossover(rows, "err")
    # Verlet: err = 100/c^2; RK4: err = 1e-2 (400/c)^4 = 2.56e8/c^4; equal where c^2 = 2.56e6: c = 1600.
    assert cx["force_evaluations"] == pytest.approx(1600.0, rel=1e-9)
    assert cx["error"] == pytest.approx(100 / 1600**2, rel=1e-9)


def test_timestep_study_on_the_free_expansion_inside_the_lyapunov_horizon(tmp_path):
    s = run_study("free-expansion", ["n=256"], [0.05, 0.1, 0.2], tmp_path / "t", progress=False)
    assert s["time"] == 10.0 and "Lyapunov" in s["horizon_choice"]
    assert all(r["trajectory_error"] is not None for r in s["rows"])
    # Verlet is second order in the trajectory error too (slope ~2; the fit spans dt = 0.05..0.2).
    assert s["trajectory_slopes"]["reference/verlet"] == pytest.approx(2.0, abs=0.3)
    assert (tmp_path / "t" / "error_vs_cost.png").is_file() and (tmp_path / "t" / "advice.txt").is_file()
    with pytest.raises(InputError, match="whole number of steps"):
        run_study("free-expansion", ["n=256"], [0.03], tmp_path / "u", progress=False)
