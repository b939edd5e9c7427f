"""A status that never lies: incomplete outputs are never ``ok``, a killed deck collects as ``interrupted``,
blow-ups under mpiexec are ``unstable``, and the outputs say what the run did (dump flags, one row per step)."""

import hashlib
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from twoview.engines.lammps.deck import write_deck
from twoview.engines.lammps.deck_manifest import write_manifest
from twoview.engines.lammps.loader import executable
from twoview.rundir import drop_repeated_thermo_rows, output_problems, read_thermo
from twoview.scene.loader import scene_to_toml
from twoview.scenes import load_scene
from twoview.trajio import iter_frames, write_frame
from twoview.workflows.run import run_scene


def twoview(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "twoview", *args], capture_output=True, text=True, cwd=cwd,
                          stdin=subprocess.DEVNULL, timeout=300)


# ---------------------------------------------------------------- output_problems on hand-written runs

ROW = "{s},{t},1.0,2.0,3.0\n"


def hand_run(path, thermo_steps, dump_steps, cut_row=False, log=None):
    path.mkdir()
    text = "step,time,ke,pe,etotal\n" + "".join(ROW.format(s=s, t=0.1 * s) for s in thermo_steps)
    (path / "thermo.csv").write_text(text + ("12,1.2,1.0" if cut_row else ""))
    with (path / "traj.dump").open("w") as fh:
        for s in dump_steps:
            write_frame(fh, s, [0, 0, 0], [1, 1, 1], (True, True, True), [1], [1], [[0.5]], [[0.0]])
    if log is not None:
        (path / "log.lammps").write_text(log)
    return path


def test_complete_outputs_have_no_problem(tmp_path):
    # steps 10, thermo every 4: rows 0, 4, 8 and the last, 10; dump every 5: 0, 5, 10
    run = hand_run(tmp_path / "r", [0, 4, 8, 10], [0, 5, 10], log="Loop time\nTotal wall time: 0:00:01\n")
    assert output_problems(run, 10, 4, 5) == []
    assert output_problems(run, 10, 4, 5, lammps_log=True) == []


def test_each_missing_part_is_named(tmp_path):
    short = hand_run(tmp_path / "a", [0, 4], [0, 5])
    assert output_problems(short, 10, 4, 5) == ["thermo.csv ends at step 4 of 10", "traj.dump ends at step 5 of 10"]
    gaps = hand_run(tmp_path / "b", [0, 8, 10], [0, 10])
    assert output_problems(gaps, 10, 4, 5) == [
        "thermo.csv holds 3 rows at steps other than the 4 expected (every 4 and the last): step 8 where step 4 "
        "was expected",
        "traj.dump holds 2 frames at steps other than the 3 expected (every 5 and the last): step 10 where step 5 "
        "was expected"]
    cut = hand_run(tmp_path / "c", [0, 4, 8, 10], [0, 5, 10], cut_row=True)
    assert output_problems(cut, 10, 4, 5) == ["the last row of thermo.csv is cut off"]
    empty = hand_run(tmp_path / "d", [], [])
    assert output_problems(empty, 10, 4, 5) == ["thermo.csv holds no rows; expected 4, up to step 10",
                                                 "traj.dump holds no frame; expected 3"]
    unfinished = hand_run(tmp_path / "e", [0, 4, 8, 10], [0, 5, 10], log="Step Time\n 0 0\n")
    assert output_problems(unfinished, 10, 4, 5, lammps_log=True) == [
        "log.lammps does not end with LAMMPS's 'Total wall time' line: LAMMPS did not finish"]
    nolog = hand_run(tmp_path / "f", [0, 4, 8, 10], [0, 5, 10])
    assert output_problems(nolog, 10, 4, 5, lammps_log=True) == ["log.lammps is missing"]


def test_a_frame_cut_in_the_middle_is_a_problem(tmp_path):
    run = hand_run(tmp_path / "r", [0, 4, 8, 10], [0, 5, 10])
    text = (run / "traj.dump").read_text()
    (run / "traj.dump").write_text(text[: len(text) - 20])  # the last frame loses its atom row
    problems = output_problems(run, 10, 4, 5)
    assert len(problems) == 1 and "frame at step 10 is truncated" in problems[0]


def test_repeated_rows_are_dropped_in_place(tmp_path):
    run = hand_run(tmp_path / "r", [0, 4, 4, 8, 8, 10], [0, 5, 10])
    assert drop_repeated_thermo_rows(run) == 2
    assert [ln.split(",")[0] for ln in (run / "thermo.csv").read_text().splitlines()[1:]] == ["0", "4", "8", "10"]
    assert drop_repeated_thermo_rows(run) == 0


# ---------------------------------------------------------------- engines


def test_reference_dump_flags_follow_the_lateral_release(tmp_path):
    # md-column: x periodic during the equilibration, open after the release (the LAMMPS deck's change_box)
    scene = load_scene("md-column", ["n=40", "width=4", "equilibration=0.2", "collapse=0.2", "dump_every=5",
                                     "integrator=verlet"])
    release = scene.control("lateral_release").at_step
    s = run_scene(scene, tmp_path / "ref", "reference", progress=False)
    assert s["status"] == "ok"
    flags = {fr.step: fr.periodic[0] for fr in iter_frames(tmp_path / "ref" / "traj.dump")}
    assert all(flags[k] for k in flags if k < release) and not any(flags[k] for k in flags if k > release)


def test_lammps_md_column_writes_one_thermo_row_per_step(tmp_path):
    scene = load_scene("md-column", ["n=40", "width=4", "equilibration=0.2", "collapse=0.2", "integrator=verlet"])
    s = run_scene(scene, tmp_path / "lmp", "lammps", progress=False)
    assert s["status"] == "ok"
    steps = [int(ln.split(",")[0]) for ln in (tmp_path / "lmp" / "thermo.csv").read_text().splitlines()[1:]]
    assert steps == sorted(set(steps)) and steps[-1] == scene.run.steps


def test_a_blow_up_under_mpiexec_is_unstable(tmp_path):
    # dt = 10 on the chain (w dt = 20 for the fastest mode): bonds stretch beyond any rank's ghost cutoff
    r = twoview("run", "chain", "--engine", "lammps", "--np", "2", "--dt", "10", "-q", "-o", str(tmp_path / "o"))
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert r.returncode == 3, r.stderr
    assert s["status"] == "unstable" and "try a smaller dt" in s["message"]


# ---------------------------------------------------------------- a deck killed under bare lmp


def test_collect_of_a_killed_lmp_says_interrupted(tmp_path):
    scene = load_scene("chain", [], {"integrator": "verlet", "dt": 0.01, "time": 1e5})  # 10^7 steps: never finishes
    deck_dir = tmp_path / "deck"
    deck_dir.mkdir()
    deck = write_deck(scene)
    deck.write(deck_dir)
    (deck_dir / "scene.toml").write_text(scene_to_toml(scene))
    write_manifest(deck_dir, ["scene.toml", "in.lmp", "data.lmp", *deck.files])
    proc = subprocess.Popen([executable("lmp"), "-in", "in.lmp"], cwd=deck_dir, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            th = deck_dir / "thermo.csv"
            if th.is_file() and th.stat().st_size > 2000:
                break
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    r = twoview("collect", str(deck_dir))
    s = json.loads((deck_dir / "summary.json").read_text())
    assert r.returncode == 4, r.stderr
    assert s["status"] == "interrupted"
    assert f"of {scene.run.steps}" in s["message"] and "log.lammps does not end" in s["message"]
    assert 0 < s["steps_completed"] < scene.run.steps
    assert s["observables"] == {}
    th = read_thermo(deck_dir)
    assert th["step"][-1] == s["steps_completed"]


@pytest.mark.parametrize("eos", ["hoover-ideal", "cubic"])
def test_lammps_route_of_a_spam_scene_dumps_rho_and_e(tmp_path, eos):
    # dump_every 7 of 10 steps: the last frame comes from the deck's closing write_dump
    sets = ["n=256", "dump_every=7"] + (["eos=cubic", "density=summation"] if eos == "cubic" else [])
    scene = load_scene("spam-free-expansion", sets, {"integrator": "verlet", "time": 0.5, "dt": 0.05})
    for eng in ("reference", "lammps"):
        assert run_scene(scene, tmp_path / eng, eng, progress=False)["status"] == "ok"
    ref, lmp = (list(iter_frames(tmp_path / eng / "traj.dump")) for eng in ("reference", "lammps"))
    assert [f.step for f in lmp] == [0, 7, 10]
    for a, b in zip(ref, lmp):
        # the same trajectory (one algorithm, rounding only), so the same summation density
        rho = a.columns["rho"]
        if eos == "hoover-ideal":
            assert np.max(np.abs(b.columns["rho"] - rho)) < 1e-12 * np.max(rho)
            np.testing.assert_array_equal(b.columns["e"], 0.5 * b.columns["rho"])  # e = rho/2 on the adiabat
        else:
            assert "rho" not in b.columns  # LAMMPS's eam gives F(rho), not the sign of rho - 1
            np.testing.assert_allclose(b.columns["e"], 0.5 * (rho - 1.0) ** 2, rtol=0, atol=1e-9)


def test_bond_only_deck_gives_the_same_energy_with_the_openmp_suffix(tmp_path):
    # LAMMPS's OPENMP suffix replaces bond styles only when a pair style exists (LAMMPS issue 1577): the chain
    # deck carries pair_style zero, so `lmp -sf omp` must reproduce the plain run's energies
    scene = load_scene("chain", [], {"integrator": "verlet", "dt": 0.04, "time": 4.0})
    rows = {}
    for name, extra in (("plain", []), ("omp", ["-sf", "omp", "-pk", "omp", "2"])):
        d = tmp_path / name
        d.mkdir()
        write_deck(scene).write(d)
        subprocess.run([executable("lmp"), *extra, "-in", "in.lmp"], cwd=d, check=True, capture_output=True,
                       timeout=120)
        rows[name] = read_thermo(d)
    e = rows["plain"]["etotal"]
    assert rows["omp"]["step"].tolist() == rows["plain"]["step"].tolist()
    assert np.max(np.abs(rows["omp"]["etotal"] - e)) <= 1e-12 * abs(e[0])


def test_a_long_chain_deck_runs(tmp_path):
    # a chain of 65536 lies on a line of a 65536 x 65536 box: the pair_style zero of bond-only decks must not
    # ask LAMMPS for (65536 / 0.65)^2 neighbour bins (it refuses more than its int holds)
    scene = load_scene("chain", ["n=65536"], {"integrator": "verlet", "dt": 0.04, "steps": 2})
    assert run_scene(scene, tmp_path / "lmp", "lammps", progress=False)["status"] == "ok"


# ---------------------------------------------------------------- provenance and twoview check


def test_summary_records_provenance_and_every_file(tmp_path):
    scene = load_scene("chain", [], {"integrator": "verlet", "dt": 0.04, "time": 4.0})
    s = run_scene(scene, tmp_path / "r", "lammps", progress=False)
    prov = s["provenance"]
    assert prov["utc"].endswith("+00:00") and prov["twoview"] and prov["host"]
    assert prov["inputs"]["scene.toml"] == hashlib.sha256((tmp_path / "r" / "scene.toml").read_bytes()).hexdigest()
    assert sorted(s["files"]) == ["data.lmp", "in.lmp", "log.lammps", "scene.toml", "thermo.csv", "traj.dump"]
    for name, rec in s["files"].items():
        body = (tmp_path / "r" / name).read_bytes()
        assert rec == {"sha256": hashlib.sha256(body).hexdigest(), "bytes": len(body)}


def check(run_dir):
    return twoview("check", str(run_dir))


def test_check_verifies_a_run_and_names_each_problem(tmp_path):
    run = tmp_path / "r"
    run_scene(load_scene("chain", [], {"integrator": "verlet", "dt": 0.04, "time": 4.0}), run, "reference",
              progress=False)
    r = check(run)
    assert r.returncode == 0 and r.stdout.startswith(f"{run}: verified; status ok, 100 of 100 steps, 3 files")
    text = (run / "traj.dump").read_text()
    (run / "traj.dump").write_text(text.replace("ITEM: TIMESTEP", "ITEM: TIMESTEP", 1)[:-30])  # cut the end
    (run / "notes.txt").write_text("mine")
    (run / "scene.toml").unlink()
    r = check(run)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 1
    assert f"twoview: check: {run}: traj.dump has {len(text) - 30} bytes, not the {len(text)} recorded" in lines
    assert f"twoview: check: {run}: scene.toml is missing" in lines
    assert f"twoview: check: {run}: files not written by the run: notes.txt" in lines
    assert f"twoview: check: {run}: the last line of traj.dump is cut off" in lines


def test_check_of_an_edited_file_of_the_same_size(tmp_path):
    run = tmp_path / "r"
    run_scene(load_scene("chain", [], {"integrator": "verlet", "dt": 0.04, "time": 4.0}), run, "reference",
              progress=False)
    text = (run / "thermo.csv").read_text()
    (run / "thermo.csv").write_text(text.replace("0,0,", "0,1,", 1) if "0,0," in text else text[:-2] + "9\n")
    r = check(run)
    assert r.returncode == 1 and f"{run}: thermo.csv differs from the run's (sha256)" in r.stderr


def test_check_of_something_that_is_not_a_run(tmp_path):
    r = check(tmp_path)
    assert r.returncode == 2 and r.stderr.startswith("twoview: error: ") and len(r.stderr.splitlines()) == 1
