"""Both engines end to end on the chain: outputs, agreement, MPI, the bare lmp executable."""

import json
import subprocess
import sys

import numpy as np
import pytest

from twoview.comparison import compare_runs
from twoview.workflows.run import run_scene
from twoview.rundir import output_steps as frame_steps
from twoview.engines.lammps.loader import executable
from twoview.rundir import RUN_FILES, read_summary, read_thermo
from twoview.scenes import load_scene
from twoview.trajio import iter_frames

SUMMARY_KEYS = {"scene", "engine", "integrator", "dt", "steps", "n_particles", "parameters", "energy",
                "wall_seconds", "force_evaluations", "status", "message", "versions", "observables"}


@pytest.fixture(scope="module")
def verlet_pair(tmp_path_factory):
    base = tmp_path_factory.mktemp("pair")
    scene = load_scene("chain", ["integrator=verlet", "dt=0.04", "time=40.96"])
    ref = run_scene(scene, base / "ref", "reference", progress=False)
    lmp = run_scene(scene, base / "lmp", "lammps", progress=False)
    return base, scene, ref, lmp


def test_run_directory_format(verlet_pair):
    base, scene, ref, lmp = verlet_pair
    for d, s in ((base / "ref", ref), (base / "lmp", lmp)):
        assert all((d / f).is_file() for f in RUN_FILES)
        assert SUMMARY_KEYS <= set(s) and s["status"] == "ok"
        assert set(s["energy"]) >= {"initial", "final", "final_rel_error", "max_abs_rel_error"}
        th = read_thermo(d)
        assert list(th["step"]) == list(range(scene.run.steps + 1))  # every step by default
        # Velocity Verlet solves the lowest mode exactly as u_i(n) = A cos(theta n) cos(2 pi i/8), with
        # cos theta = 1 - (w dt)^2/2 and, by time reversibility, v_i(n) = -A cos(2 pi i/8) sin(theta n) sin(theta)/dt.
        # With w^2 = 4 sin^2(pi/8) (unit springs and masses) and sum_i cos^2(2 pi i/8) = 4, as totals:
        # Phi_n = 2 A^2 w^2 cos^2(theta n),  K_n = 2 A^2 sin^2(theta) sin^2(theta n) / dt^2.
        a, dt, n = scene.parameters["amplitude"], scene.run.dt, th["step"]
        w2 = 4.0 * np.sin(np.pi / 8) ** 2
        theta = np.arccos(1.0 - w2 * dt * dt / 2.0)
        assert np.allclose(th["pe"], 2 * a * a * w2 * np.cos(theta * n) ** 2, rtol=0, atol=1e-12)
        assert np.allclose(th["ke"], 2 * a * a * np.sin(theta) ** 2 * np.sin(theta * n) ** 2 / dt**2, rtol=0, atol=1e-12)
        assert th["etotal"][0] == pytest.approx(2 * a * a * w2, rel=1e-14)  # at rest: all potential
    assert ref["force_evaluations"] == scene.run.steps + 1
    assert lmp["versions"]["lammps"].startswith("2025")


def test_reference_and_lammps_verlet_agree_step_for_step(verlet_pair):
    base, scene, ref, lmp = verlet_pair
    rec, _ = compare_runs(base / "ref", base / "lmp")
    # Same algorithm and operation order: differences are rounding only (unit roundoff 1.1e-16, |x| <= 8).
    assert rec["max_position_difference"] < 1e-12
    assert rec["max_velocity_difference"] < 1e-12
    assert rec["max_energy_difference"] < 1e-12
    assert rec["n_frames_compared"] == len(frame_steps(scene.run.steps, scene.outputs.dump_every))


def test_verlet_energy_matches_shadow_prediction(verlet_pair):
    # observables.predicted_final_rel_error comes from the exact shadow energy (derivation in linear_theory).
    for s in verlet_pair[2:]:
        assert abs(s["observables"]["final_rel_error_minus_predicted"]) < 1e-12


def exact_rk4_chain_error(dt: str, steps: int) -> float:
    """(E_n - E_0)/E_0 of RK4 for the 8-chain's lowest mode, in 60-digit decimal arithmetic.

    w^2 = 4 sin^2(pi/8) = 2 - sqrt 2 (unit springs and masses); per step the mode's energy is multiplied by
    |R(i y)|^2 = 1 - y^6/72 + y^8/576, y = w dt (twoview.physics.linear_theory derives it)."""
    from decimal import Decimal, localcontext

    with localcontext() as ctx:
        ctx.prec = 60
        y2 = (2 - Decimal(2).sqrt()) * Decimal(dt) ** 2
        return float((1 - y2**3 / 72 + y2**4 / 576) ** steps - 1)


def test_rk4_reference_matches_amplification_factor(tmp_path):
    s = run_scene(load_scene("chain", ["dt=0.16", "time=102.4"]), tmp_path / "rk4", "reference", progress=False)
    assert s["force_evaluations"] == 4 * 640 + 1
    pred = s["observables"]["predicted_final_rel_error"]
    # The code's prediction (float64, expm1/log1p) against the exact decimal value: rounding only.
    assert pred == pytest.approx(exact_rk4_chain_error("0.16", 640), rel=1e-12)
    # The run itself: the amplification factor to 1e-6 relative (rounding over 640 steps is ~1e-13 absolute).
    assert s["energy"]["final_rel_error"] == pytest.approx(exact_rk4_chain_error("0.16", 640), rel=1e-6)


def test_two_mpi_ranks_match_one(tmp_path, verlet_pair):
    base, scene, _, _ = verlet_pair
    s = run_scene(scene, tmp_path / "np2", "lammps", ranks=2, progress=False)
    assert s["status"] == "ok" and s["ranks"] == 2
    rec, _ = compare_runs(base / "lmp", tmp_path / "np2")
    assert rec["max_position_difference"] < 1e-12


def test_deck_runs_under_bare_lmp(tmp_path, verlet_pair):
    base, scene, _, _ = verlet_pair
    out = tmp_path / "deck"
    cli = [sys.executable, "-m", "twoview"]
    subprocess.run(cli + ["deck", "chain", "--integrator", "verlet", "--dt", "0.04", "--time", "40.96",
                          "-o", str(out)], check=True, capture_output=True)
    subprocess.run([executable("lmp"), "-in", "in.lmp"], cwd=out, check=True, capture_output=True)
    # The bare run writes the same thermo.csv and traj.dump as the in-process run.
    a, b = read_thermo(out), read_thermo(base / "lmp")
    assert np.array_equal(a["step"], b["step"]) and np.array_equal(a["etotal"], b["etotal"])
    fa = list(iter_frames(out / "traj.dump"))
    fb = list(iter_frames(base / "lmp" / "traj.dump"))
    assert len(fa) == len(fb) and np.array_equal(fa[-1].x, fb[-1].x)
    r = subprocess.run(cli + ["collect", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert read_summary(out)["energy"]["final_rel_error"] == pytest.approx(
        read_summary(base / "lmp")["energy"]["final_rel_error"], rel=1e-12)


@pytest.mark.parametrize("engine,integrator,dt", [("reference", "rk4", 1.5), ("reference", "verlet", 1.05),
                                                  ("lammps", "verlet", 1.05)])
def test_beyond_the_stability_limit_the_run_says_unstable(tmp_path, engine, integrator, dt):
    # mode=all excites w = 2: RK4 is stable for w dt <= 2 sqrt 2 (dt 1.414), Verlet for w dt < 2 (dt 1).
    scene = load_scene("chain", ["mode=all", "amplitude=0.3", f"integrator={integrator}", f"dt={dt}", "steps=2000"])
    s = run_scene(scene, tmp_path / "u", engine, progress=False)
    assert s["status"] == "unstable"
    assert "smaller dt" in s["message"] and s["steps_completed"] < 2000
    assert json.loads((tmp_path / "u" / "summary.json").read_text())["status"] == "unstable"


@pytest.mark.parametrize("engine,integrator,dt", [("reference", "rk4", 1.35), ("reference", "verlet", 0.95),
                                                  ("lammps", "verlet", 0.95)])
def test_just_inside_the_stability_limit_the_run_is_stable(tmp_path, engine, integrator, dt):
    scene = load_scene("chain", ["mode=all", "amplitude=0.3", f"integrator={integrator}", f"dt={dt}", "steps=2000"])
    s = run_scene(scene, tmp_path / "s", engine, progress=False)
    assert s["status"] == "ok" and s["energy"]["max_abs_rel_error"] < 1.0


def test_lammps_error_carries_lammps_message_and_keeps_the_log(tmp_path, monkeypatch):
    from twoview.engines.lammps import engine as lammps_engine
    from twoview.errors import EngineError

    real = lammps_engine.write_deck

    def broken(scene):
        deck = real(scene)
        deck.setup.append("bogus_command 1 2")
        return deck

    monkeypatch.setattr(lammps_engine, "write_deck", broken)
    scene = load_scene("chain", ["integrator=verlet", "steps=10"])
    with pytest.raises(EngineError, match="Unknown command: bogus_command"):
        run_scene(scene, tmp_path / "e", "lammps", progress=False)
    s = read_summary(tmp_path / "e")
    assert s["status"] == "error" and "bogus_command" in s["message"]
    assert (tmp_path / "e" / "log.lammps").is_file()


def test_mdanalysis_reads_both_engines_alike(verlet_pair):
    # Analysis reads dumps through MDAnalysis (float32 positions, box shifted to start at 0).
    from twoview.trajio import open_universe

    base, scene, _, _ = verlet_pair
    ua = open_universe(base / "ref" / "traj.dump", dt=scene.run.dt)
    ub = open_universe(base / "lmp" / "traj.dump", dt=scene.run.dt)
    assert len(ua.trajectory) == len(ub.trajectory) == len(frame_steps(scene.run.steps, scene.outputs.dump_every))
    for tsa, tsb in zip(ua.trajectory[::20], ub.trajectory[::20]):
        pa = ua.atoms.positions[np.argsort(ua.atoms.ids)].copy()
        pb = ub.atoms.positions[np.argsort(ub.atoms.ids)]
        d = (pa - pb)[:, 0]
        d -= 8.0 * np.round(d / 8.0)  # minimum image along the chain
        assert np.max(np.abs(d)) < 1e-5  # float32 resolution at |x| <= 8
