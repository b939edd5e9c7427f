"""Classic RK4 on LAMMPS forces (twoview.engines.lammps.rk4_driver): against the reference engine's RK4, the exact
normal-mode solution of the chain, and the run-directory rules every LAMMPS run follows."""

import dataclasses
import json
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from twoview.cli import main
from twoview.comparison import compare_runs
from twoview.engines.lammps.loader import executable
from twoview.physics.chain import displacements, frequencies
from twoview.physics.linear_theory import rk4_amplification
from twoview.rundir import output_steps, read_thermo
from twoview.scenes import load_scene
from twoview.trajio import frame_steps, iter_frames
from twoview.workflows.run import run_scene

RK4 = ("integrator",)  # rk4 asked for explicitly: the lammps engine runs the RK4 driver


def run(scene, out, engine):
    return run_scene(scene, out, engine, progress=False, fixed=RK4)


def both(tmp_path, name, sets, over):
    """(reference RK4 run, LAMMPS RK4 run) of one scene: (scene, summary, folder) each."""
    scene = load_scene(name, sets, {"integrator": "rk4", **over})
    return [(scene, run(scene, tmp_path / engine, engine), tmp_path / engine) for engine in ("reference", "lammps")]


def test_the_chain_matches_the_reference_rk4_step_for_step(tmp_path):
    # Every mode 1..n/2 excited (omega up to 2, omega dt = 0.02), 1000 steps.  Same integrator, same forces: the
    # engines differ by rounding only (coordinates of size n a = 8 carry eps * 8 ~ 2e-15 per operation), far below
    # 1e-11 of the displacement scale, the amplitude A = 0.3 (max |dx| / A is the normalised difference).
    (scene, ref, ref_dir), (_, lmp, lmp_dir) = both(tmp_path, "chain", ["mode=all", "amplitude=0.3"],
                                                    {"steps": 1000, "dump_every": 10})
    rec, _ = compare_runs(lmp_dir, ref_dir)
    assert rec["n_frames_compared"] == 101
    assert rec["max_position_difference"] / 0.3 <= 1e-11
    assert rec["max_energy_difference"] / ref["energy"]["scale"] <= 1e-12
    # the run directory of a LAMMPS run, its integrator told as it is
    assert lmp["status"] == "ok" and lmp["engine"] == "lammps" and lmp["integrator"] == "rk4"
    assert "notes" not in lmp and "rk4_driver" in lmp and lmp["lammps_options"]["potential"] == "exact"
    assert lmp["force_evaluations"] == ref["force_evaluations"] == 4 * 1000 + 1  # the reference counts the same
    deck = (lmp_dir / "in.lmp").read_text()
    assert "Python RK4 driver" in deck and "`lmp -in in.lmp` gives the Verlet run" in deck
    assert "fix twv_nve all nve" in deck  # what bare lmp can run
    assert main(["check", str(lmp_dir)]) == 0  # every file hashed, every row and frame, LAMMPS's closing line


def test_the_lucy_fluid_matches_the_reference_rk4_within_the_lyapunov_horizon(tmp_path):
    # n = 256 (box side L = 16), 200 steps of dt = 0.05, t = 10: the Lucy fluid separates at ~0.3-0.35 per unit
    # time (validate free-expansion's fit), so rounding (~1e-16 L) grows at most ~e^3.5 ~ 33-fold by t = 10:
    # inside the horizon at which it could reach 1e-11 L (a factor 1e5: t ~ 35).  The pair potential is LAMMPS's lepton
    # expression against the reference's compiled formula.
    sets = ["n=256", "lammps.potential=exact"]
    over = {"steps": 200, "dump_every": 10}
    (scene, ref, ref_dir), (_, lmp, lmp_dir) = both(tmp_path, "free-expansion", sets, over)
    side = float(scene.box.lengths[0])
    assert side == 16.0
    rec, series = compare_runs(lmp_dir, ref_dir)
    assert rec["n_frames_compared"] == 21 and lmp["status"] == "ok"
    assert rec["max_position_difference"] / side <= 1e-11
    assert lmp["potential"]["force_error"][0]["force_max_rel_error"] < 1e-12  # lepton: rounding only
    # the comparison sees a force difference when there is one: a 20000-point table (~1e-4 of the rms force)
    table = load_scene("free-expansion", ["n=256", "lammps.potential=table"], {"integrator": "rk4", **over})
    run(table, tmp_path / "table", "lammps")
    rec_t, _ = compare_runs(tmp_path / "table", ref_dir)
    assert rec_t["max_position_difference"] / side > 1e-8


def test_the_driver_follows_lammps_folding_atoms_into_the_box(tmp_path):
    # The whole gas drifts at 3.2 units per unit time: over t = 10 every particle crosses the periodic box
    # (L = 16) twice.  The forces are Galilean invariant, so the reference run with the same drift is the
    # comparison; an RK4 base that did not follow LAMMPS's folding would write atoms two boxes away, which
    # LAMMPS loses.
    scene = load_scene("free-expansion", ["n=256"], {"integrator": "rk4", "steps": 200, "dump_every": 20})
    p = scene.particles
    drift = dataclasses.replace(p, velocities=np.asarray(p.velocities) + np.array([3.2, -1.6]))
    scene = dataclasses.replace(scene, particles=drift)
    for engine in ("reference", "lammps"):
        assert run(scene, tmp_path / engine, engine)["status"] == "ok"
    rec, _ = compare_runs(tmp_path / "lammps", tmp_path / "reference")
    assert rec["max_position_difference"] / 16.0 <= 1e-11


def _column(over_sets, steps, controls=True):
    """A 200-particle md-column (10 wide, 20 rows: box 10 x 41) with RK4, dumped every 10 steps."""
    scene = load_scene("md-column", ["n=200", "width=10", *over_sets],
                       {"integrator": "rk4", "steps": steps, "dump_every": 10, "thermo_every": 7})
    return scene if controls else dataclasses.replace(scene, controls=())


def _both_engines(tmp_path, scene):
    for engine in ("reference", "lammps"):
        assert run(scene, tmp_path / engine, engine)["status"] == "ok"
    return compare_runs(tmp_path / "lammps", tmp_path / "reference")


def test_gravity_and_the_mirror_wall_match_the_reference_rk4_step_for_step(tmp_path):
    # The column without its controls: pair forces, gravity and the mirror wall only, 300 steps (t = 3) of the
    # 200 particles falling onto the wall from the lattice.  Same integrator, same forces: the engines differ by
    # rounding (~1e-15 at step 10), which the dense fluid's chaos amplifies about 1e3-fold by t = 3 (measured
    # 1.4e-11 absolute), below 1e-11 of the box side 10.  The wall's force must reach the callback: without it
    # the lowest row falls through y = 0 by g t^2 / 2 ~ 2 within t = 3.
    scene = _column([], 300, controls=False)
    assert scene.kinds() == ["pair", "gravity", "mirror_wall"]
    rec, _ = _both_engines(tmp_path, scene)
    assert rec["n_frames_compared"] == 31
    assert rec["max_position_difference"] / 10.0 <= 1e-11
    # LAMMPS's pe holds the energies of fix gravity and fix wall/lepton (fix_modify energy yes): m g y alone is
    # ~ 200 * 0.5 * 10 = 1000 of the ~ 700 total, so a pe without it would differ by ~1, not by rounding
    assert rec["max_energy_rel_difference"] <= 1e-12


def _open_frames(path) -> list[int]:
    """The steps whose dump header says x is open (ITEM: BOX BOUNDS ss ..., shrink-wrapped as LAMMPS's boundary s
    writes it)."""
    lines = path.read_text().splitlines()
    return [int(lines[k + 1]) for k, ln in enumerate(lines) if ln == "ITEM: TIMESTEP"
            and lines[k + 4].startswith("ITEM: BOX BOUNDS ss")]


@pytest.mark.parametrize("control", ["rescale", "relax"])
def test_the_kinetic_control_and_the_release_match_the_reference_rk4_step_for_step(tmp_path, control):
    # equilibration = 1: the control acts at the end of steps 1..100 and x is released after step 100; 250
    # steps cross it.  The same control function at the same point of the step, the same release: rounding
    # only, amplified by the chaos (max |dx| 9e-13 with rescale, 9e-12 with relax, measured), below 1e-11 of the
    # box side 10.
    # The lattice is shifted along x by 0.49 (its last column at x = 9.99) and drifts along x at 3 (forces are
    # translation and Galilean invariant along x): particles keep crossing the periodic boundary before the
    # release (LAMMPS folds them, the driver's RK4 base follows) and drift out of the former cell after it.
    scene = _column(["equilibration=1", f"control={control}"], 250)
    p = scene.particles
    scene = dataclasses.replace(scene, particles=dataclasses.replace(
        p, positions=p.positions + [0.49, 0.0], velocities=p.velocities + [3.0, 0.0]))
    assert scene.control("kinetic_control").until_step == scene.control("lateral_release").at_step == 100
    rec, _ = _both_engines(tmp_path, scene)
    assert rec["n_frames_compared"] == 26 and rec["n_thermo_rows_compared"] == 37
    assert rec["max_position_difference"] / 10.0 <= 1e-11
    assert rec["max_energy_rel_difference"] <= 1e-12
    # the release is at step 100 in both: from there on the dump headers say x is open
    for engine in ("reference", "lammps"):
        assert _open_frames(tmp_path / engine / "traj.dump") == list(range(100, 251, 10))
    # and LAMMPS's box is open: the drifting column leaves the former cell [0, 10) (a periodic x folds it back)
    last = list(iter_frames(tmp_path / "lammps" / "traj.dump"))[-1]
    assert last.step == 250 and np.sum(last.x[:, 0] >= 10.0) >= 10
    # the force error LAMMPS's run records at its end is against the exact forces of the open box (lepton: rounding)
    end = json.loads((tmp_path / "lammps" / "summary.json").read_text())["potential"]["force_error"][-1]
    assert end["step"] == 250 and end["force_max_rel_error"] < 1e-12
    th = read_thermo(tmp_path / "lammps")
    if control == "rescale":
        # rescaling at the end of every step sets K = N kT = 200 * 0.5 = 100 exactly (to rounding), drift
        # included, at steps 1..100 (step 0 has the drift's 200 * 9 / 2 = 900 more)
        assert th["ke"][0] == pytest.approx(1000.0, rel=1e-12)
        held = (th["step"] >= 1) & (th["step"] <= 100)
        assert np.max(np.abs(th["ke"][held] - 100.0)) <= 1e-12
        assert abs(th["ke"][~held][0] - 100.0) > 1e-6  # and lets it go after the release
    # the commands LAMMPS ran (log.lammps): the forces' fixes and the release, but not LAMMPS's temp fixes (the
    # driver rescales its own velocities; in.lmp, the Verlet deck, keeps them)
    log = (tmp_path / "lammps" / "log.lammps").read_text()
    assert "fix twv_gravity" in log and "fix twv_wall" in log and "change_box all boundary s s p" in log
    assert "temp/rescale" not in log and "temp/berendsen" not in log
    assert ("temp/rescale" if control == "rescale" else "temp/berendsen") in (tmp_path / "lammps" / "in.lmp").read_text()


def test_the_energy_watch_counts_the_work_of_the_kinetic_control(tmp_path):
    # A cold column (velocities / 100: K0 = 0.4) held at kT = 20: the first rescale adds N kT = 200 * 20 = 4000,
    # 6.5 times the energy scale max(|E0|, K0 + |Phi0|) = 610.4, beyond the watch's bound 1.  The reference's
    # watch follows E - (the energy the control added), which only the integration changes: both engines run
    # to the end, and both reach K = N kT exactly at step 1.
    scene = load_scene("md-column", ["n=200", "width=10", "equilibration=0.5", "kT=20"],
                       {"integrator": "rk4", "steps": 100, "thermo_every": 1})
    p = scene.particles
    scene = dataclasses.replace(scene, particles=dataclasses.replace(p, velocities=p.velocities * 0.01))
    for engine in ("reference", "lammps"):
        summary = run(scene, tmp_path / engine, engine)
        assert summary["status"] == "ok", summary["message"]
        th = read_thermo(tmp_path / engine)
        assert th["ke"][0] == pytest.approx(0.4, rel=1e-12) and th["ke"][1] == pytest.approx(4000.0, rel=1e-12)
    rec, _ = compare_runs(tmp_path / "lammps", tmp_path / "reference")
    assert rec["max_energy_rel_difference"] <= 1e-12


@pytest.mark.slow
def test_the_md_column_report_splits_the_cross_code_difference(tmp_path):
    # validate md-column --quick (~12 s): the split's parts telescope particle by particle (reference RK4 - LAMMPS
    # table = code + integrator + tabulation), so by the triangle inequality the total differs from the
    # integrator part by at most the other two; the code part is roundoff (same integrator, same forces), the
    # integrator part Verlet's truncation error (~5e-3 in 50 steps, second order in dt)
    from twoview.workflows.validate import validate

    r = validate("md-column", tmp_path / "v", quick=True, progress=False)
    assert r["passed"], [c["name"] for c in r["checks"] if not c["passed"]]
    parts = {row["part"]: row for row in r["error_split"]["rows"]}
    for t in ("short", "long"):
        total, integ = parts["total"][t], parts["integrator"][t]
        assert abs(total - integ) <= parts["code (roundoff)"][t] + parts["tabulation"][t] + 1e-12
    assert parts["code (roundoff)"]["short"] <= 1e-11 < 1e-4 < parts["integrator"]["short"]
    split = next(t for t in r["tables"] if t["caption"].startswith("The cross-code difference"))
    assert split["rows"][-1][0] == "chaos"
    assert not any("not split" in n for n in r["notes"])


def _max_error_against_the_normal_mode(run_dir, scene) -> float:
    """max over frames and particles of |x - x_exact|, x_exact = (i + 1/2) a + u_i(0) cos(w_1 t) (mode 1)."""
    p = scene.parameters
    n, a = p["n"], p["spacing"]
    w = frequencies(n, p["spring"], p["mass"])[1]
    u0 = displacements(n, "1", p["amplitude"])
    worst = 0.0
    for fr in iter_frames(run_dir / "traj.dump"):
        d = fr.x[:, 0] - ((np.arange(n) + 0.5) * a + u0 * np.cos(w * fr.step * scene.run.dt))
        d -= n * a * np.round(d / (n * a))
        worst = max(worst, float(np.max(np.abs(d))))
    return worst


def _rk4_error_predicted(scene) -> float:
    """The exact position error of RK4 on mode 1 from rest: u_k = u0 Re(R(i w dt)^k) against u0 cos(w k dt),
    largest where |u0| = A; maximum over the frames."""
    p = scene.parameters
    w = frequencies(p["n"], p["spring"], p["mass"])[1]
    dt, k = scene.run.dt, output_steps(scene.run.steps, scene.outputs.dump_every)
    r = rk4_amplification(1j * w * dt)
    return float(p["amplitude"] * np.max(np.abs(np.real(r ** k - np.exp(1j * w * k * dt)))))


def test_both_engines_are_fourth_order_on_the_chain(tmp_path):
    # Mode 1 of the eight-particle chain, t = 20.48 at dt = 0.16 and 0.08 (w dt = 0.12, 0.06): halving dt divides
    # RK4's global error by 2^4 = 16 (16.05 here, from the amplification factor R(i w dt)).  Each
    # engine's error must be the exact RK4 error to 1e-7 (the rounding floor is ~1e-15 against errors of 1e-6).
    errors = {}
    for dt in (0.16, 0.08):
        scene = load_scene("chain", [], {"integrator": "rk4", "dt": dt, "time": 20.48, "dump_every": 1})
        predicted = _rk4_error_predicted(scene)
        for engine in ("reference", "lammps"):
            out = tmp_path / f"{engine}-{dt}"
            run(scene, out, engine)
            errors[engine, dt] = _max_error_against_the_normal_mode(out, scene)
            assert errors[engine, dt] == pytest.approx(predicted, rel=1e-7)
        errors["theory", dt] = predicted
    ratio_theory = errors["theory", 0.16] / errors["theory", 0.08]
    assert 15.0 < ratio_theory < 17.0
    for engine in ("reference", "lammps"):
        assert errors[engine, 0.16] / errors[engine, 0.08] == pytest.approx(ratio_theory, rel=1e-6)


def test_rows_and_frames_at_the_steps_of_every_lammps_run(tmp_path):
    # thermo every 7 and dumps every 13 of 50 steps: 0, 7, ..., 49 and the last step, as the Verlet deck writes
    # them (fix print, dump custom) and as the run-directory format requires
    over = {"steps": 50, "thermo_every": 7, "dump_every": 13}
    rk4 = run(load_scene("chain", [], {"integrator": "rk4", **over}), tmp_path / "rk4", "lammps")
    verlet = run(load_scene("chain", [], {"integrator": "verlet", **over}), tmp_path / "verlet", "lammps")
    assert rk4["status"] == verlet["status"] == "ok" and verlet["integrator"] == "verlet"
    for name in ("rk4", "verlet"):
        assert read_thermo(tmp_path / name)["step"].tolist() == output_steps(50, 7).tolist()
        assert frame_steps(tmp_path / name / "traj.dump").tolist() == output_steps(50, 13).tolist()
    head = lambda p: (p / "thermo.csv").read_text().splitlines()[0]  # noqa: E731
    assert head(tmp_path / "rk4") == head(tmp_path / "verlet")


def test_bare_lmp_on_the_deck_of_an_rk4_run_gives_the_verlet_run(tmp_path):
    # What in.lmp's header says: the deck integrates with fix nve.  Its thermo.csv under bare lmp equals the
    # lammps/verlet run's, and differs from the RK4 run's by Verlet's energy error ((w dt)^2 / 4 ~ 4e-6 at
    # w = 0.77, dt = 0.01, against RK4's 1e-13).
    over = {"steps": 100}
    run(load_scene("chain", [], {"integrator": "rk4", **over}), tmp_path / "rk4", "lammps")
    run(load_scene("chain", [], {"integrator": "verlet", **over}), tmp_path / "verlet", "lammps")
    bare = tmp_path / "bare"
    bare.mkdir()
    for name in ("in.lmp", "data.lmp"):
        shutil.copy(tmp_path / "rk4" / name, bare / name)
    subprocess.run([executable("lmp"), "-in", "in.lmp", "-log", "none", "-screen", "none"], cwd=bare, check=True,
                   stdin=subprocess.DEVNULL, timeout=60)
    e_bare, e_verlet, e_rk4 = (read_thermo(d)["etotal"] for d in (bare, tmp_path / "verlet", tmp_path / "rk4"))
    assert np.max(np.abs(e_bare - e_verlet)) <= 1e-15
    assert np.max(np.abs(e_bare - e_rk4)) / e_rk4[0] > 1e-7


def test_an_unstable_timestep_is_unstable_at_the_reference_step(tmp_path, capsys):
    # dt = 1.6 beyond RK4's limit 2 sqrt 2 / w_max = 1.41 (every mode excited): the energy jumps at the first step
    args = ["--set", "mode=all", "--set", "amplitude=0.3", "--dt", "1.6", "--steps", "500", "--integrator", "rk4",
            "-q"]
    for engine in ("reference", "lammps"):
        assert main(["run", "chain", "--engine", engine, *args, "-o", str(tmp_path / engine)]) == 3
    ref, lmp = (json.loads((tmp_path / e / "summary.json").read_text()) for e in ("reference", "lammps"))
    assert lmp["status"] == "unstable" and "smaller dt" in lmp["message"]
    assert lmp["steps_completed"] == ref["steps_completed"] == 1
    assert lmp["message"] == ref["message"]  # the same watch, the same words
    assert capsys.readouterr().err.strip().splitlines()[-1].startswith("twoview: unstable: ")


@pytest.mark.parametrize("argv,words", [
    (["run", "sph-gas"], "fix sph"),
    (["run", "chain", "--np", "2"], "runs in-process on one rank"),
    (["run", "chain", "--checkpoint-every", "10"], "checkpoints are not available for RK4"),
    (["deck", "chain"], "a LAMMPS deck integrates with velocity Verlet"),
])
def test_what_the_driver_cannot_do_is_refused_in_one_line(tmp_path, capsys, argv, words):
    out = tmp_path / "out"
    run_options = ["--engine", "lammps", "-q"] if argv[0] == "run" else []
    rc = main([*argv, *run_options, "--integrator", "rk4", "-o", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and words in err[0] and err[0].startswith("twoview: error: ")
    assert not out.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_ctrl_c_and_sigterm_stop_the_driver_and_leave_nothing(tmp_path, sig, code):
    # n = 4096 runs ~40 s; the signal comes once the driver has written rows (its staging folder's thermo.csv)
    proc = subprocess.Popen([sys.executable, "-m", "twoview", "run", "free-expansion", "--set", "n=4096",
                             "--engine", "lammps", "--integrator", "rk4", "-q", "-o", str(tmp_path / "o")],
                            stdin=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        rows = [p for p in tmp_path.glob(".o.partial-*/thermo.csv") if p.stat().st_size > 200]
        if rows:
            break
        time.sleep(0.05)
    assert rows, "the run did not start"
    t0 = time.monotonic()
    proc.send_signal(sig)
    err = proc.communicate(timeout=30)[1]
    assert proc.returncode == code and "Traceback" not in err, err
    assert time.monotonic() - t0 < 5  # stopped after the current force evaluation, not at the end
    assert list(tmp_path.iterdir()) == []  # nothing under the output name, no staging folder, no lock
