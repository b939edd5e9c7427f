"""compare, study timestep and validate, end to end."""

import json
import subprocess
import sys

import pytest

import numpy as np

from twoview.comparison import compare_runs, compare_to_dir
from twoview.workflows.run import run_scene
from twoview.scenes import load_scene
from twoview.workflows.timestep_study import fit_slope, run_study
from twoview.workflows.validate import validate


def test_fit_slope_recovers_a_power_law():
    dt = [0.01, 0.02, 0.04, 0.08]
    assert fit_slope(dt, [3.0 * d**5 for d in dt], [1, 1, 1, 1])[0] == pytest.approx(5.0, abs=1e-12)
    assert fit_slope(dt, [1e-20] * 4, [10] * 4) is None  # all below the rounding floor


def test_compare_writes_record_and_figure(tmp_path):
    scene = load_scene("chain", ["integrator=verlet", "dt=0.08", "steps=200"])
    run_scene(scene, tmp_path / "a", "reference", progress=False)
    run_scene(scene, tmp_path / "b", "lammps", progress=False)
    rec = compare_to_dir(tmp_path / "a", tmp_path / "b", tmp_path / "c")
    saved = json.loads((tmp_path / "c" / "comparison.json").read_text())
    assert (tmp_path / "c" / "comparison.png").stat().st_size > 10_000
    assert saved["n_frames_compared"] == rec["n_frames_compared"] == 21  # steps 0, 10, ..., 200
    assert saved["max_position_difference"] == rec["max_position_difference"] < 1e-12


def test_compare_matches_the_exact_verlet_phase_error(tmp_path):
    # Velocity Verlet moves the chain's lowest mode as u_i = A cos(theta t/dt) cos(2 pi i/8), cos theta =
    # 1 - (w dt)^2/2, w = 2 sin(pi/8): two timesteps drift apart in phase, and at each common time the largest
    # particle difference (|cos(2 pi i/8)| = 1 at i = 0) is A |cos(theta_a t/dt_a) - cos(theta_b t/dt_b)|.
    for dt, name in ((0.08, "a"), (0.04, "b")):
        scene = load_scene("chain", ["integrator=verlet", f"dt={dt}", "time=40.96", "dump_every=32"])
        run_scene(scene, tmp_path / name, "reference", progress=False)
    rec, series = compare_runs(tmp_path / "a", tmp_path / "b")
    w = 2 * np.sin(np.pi / 8)
    t = series["frame_time"]
    ua = np.cos(np.arccos(1 - (w * 0.08) ** 2 / 2) * t / 0.08)
    ub = np.cos(np.arccos(1 - (w * 0.04) ** 2 / 2) * t / 0.04)
    assert len(t) == 17  # frames every 32 steps of dt = 0.08 meet the dt = 0.04 frames every 64 steps: t = 0..40.96
    assert np.allclose(series["position_difference"], 0.5 * np.abs(ua - ub), rtol=0, atol=1e-12)
    assert rec["max_position_difference"] == pytest.approx(0.5 * np.max(np.abs(ua - ub)), abs=1e-12)


def test_timestep_study_slopes(tmp_path):
    # Short run (t = 25.6) keeps the test quick; slopes as in Fig. 4: RK4 5, Verlet 2.
    s = run_study("chain", [], [0.04, 0.08, 0.16, 0.32], tmp_path / "s", time=25.6, progress=False)
    saved = json.loads((tmp_path / "s" / "study.json").read_text())
    assert len(saved["rows"]) == 12
    assert set(saved["rows"][0]) >= {"engine", "integrator", "dt", "final_rel_error", "max_abs_rel_error",
                                     "wall_seconds", "force_evaluations"}
    assert s["slopes"]["reference/rk4"] == pytest.approx(5.0, abs=0.1)
    assert s["slopes"]["reference/verlet"] == pytest.approx(2.0, abs=0.05)
    assert s["slopes"]["lammps/verlet"] == pytest.approx(2.0, abs=0.05)
    assert (tmp_path / "s" / "error_vs_dt.png").is_file()


def test_validate_chain_passes_and_reports(tmp_path):
    r = validate("chain", tmp_path / "v", progress=False)
    assert r["passed"], [c["name"] for c in r["checks"] if not c["passed"]]
    saved = json.loads((tmp_path / "v" / "report.json").read_text())
    assert set(saved) >= {"scene", "passed", "checks"}
    assert all(set(c) >= {"name", "value", "expected", "tolerance", "passed", "source"} for c in saved["checks"])
    html = (tmp_path / "v" / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 5
    assert r["slopes"]["reference/rk4"] == pytest.approx(5.0, abs=0.1)


def test_validate_detects_a_wrong_expectation(tmp_path, monkeypatch):
    # The checks can fail: with the RK4 slope expected at 4 the report must say FAILED and the CLI exit 1.
    import dataclasses

    from twoview.workflows import validate as v

    real = v.load_case

    def wrong(path):
        case = real(path)
        checks = tuple(dataclasses.replace(c, expected=4.0) if c.name == "rk4_slope" else c for c in case.checks)
        return dataclasses.replace(case, checks=checks)

    monkeypatch.setattr(v, "load_case", wrong)
    r = validate("chain", tmp_path / "w", progress=False)
    failed = [c["name"] for c in r["checks"] if not c["passed"]]
    assert failed == ["rk4_slope"] and not r["passed"]


@pytest.mark.slow
def test_validate_chain_with_every_mode_of_a_longer_chain(tmp_path):
    # All modes of a 64-particle chain at once: the RK4 prediction sums |R(i w_q dt)|^(2n) over 32 modes,
    # Verlet's shadow energy holds for the superposition, and the engines still agree step for step.
    r = subprocess.run([sys.executable, "-m", "twoview", "validate", "chain", "--set", "n=64", "--set", "mode=all",
                        "--set", "amplitude=0.2", "-q", "-o", str(tmp_path / "v")], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    rec = json.loads((tmp_path / "v" / "report.json").read_text())
    assert rec["passed"] and rec["n_checks"] == 25  # no single-mode (w dt)^2/4 checks for mode=all
