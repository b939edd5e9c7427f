"""`twoview check` treats a run folder as evidence: it never reads outside it, and an edited summary.json is
caught by what its own files say."""

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import twoview.workflows.check as check_module
from twoview.rundir import energy_record, file_hashes, read_thermo
from twoview.scenes import load_scene
from twoview.workflows.check import check_run
from twoview.workflows.run import run_scene


@pytest.fixture(scope="module")
def base_run(tmp_path_factory):
    # chain, 8 particles, RK4, 100 steps of dt = 0.04, thermo every step, a frame every 10
    out = tmp_path_factory.mktemp("base") / "run"
    s = run_scene(load_scene("chain", ["dump_every=10"], {"dt": 0.04, "steps": 100}), out, "reference",
                  progress=False)
    assert s["status"] == "ok"
    return out


@pytest.fixture
def run(base_run, tmp_path):
    d = tmp_path / "run"
    shutil.copytree(base_run, d)
    return d


def edit_summary(run_dir, change):
    s = json.loads((run_dir / "summary.json").read_text())
    change(s)
    (run_dir / "summary.json").write_text(json.dumps(s))


def test_the_untouched_run_verifies(run):
    s, problems = check_run(run)
    assert problems == [] and s["status"] == "ok"


@pytest.mark.parametrize("name", ["../../../../etc/passwd", "/etc/passwd", "sub/../../x", "./thermo.csv", ""])
def test_files_entries_out_of_the_folder_are_problems_and_never_read(run, monkeypatch, name):
    edit_summary(run, lambda s: s["files"].update({name: {"sha256": "0" * 64, "bytes": 1}}))
    opened = []

    def hashing(p):
        opened.append(Path(p).resolve())
        return real(p)
    real = check_module.sha256_of
    monkeypatch.setattr(check_module, "sha256_of", hashing)
    _, problems = check_run(run)
    assert f"summary.json lists {name!r}: not a file of the run folder (refused, not read)" in problems
    assert opened and all(p.is_relative_to(run.resolve()) for p in opened)  # only the run's own files


def test_a_link_to_an_identical_file_outside_is_a_problem(run, tmp_path):
    # the same bytes, so the recorded size and sha256 match: only the link itself tells
    outside = tmp_path / "elsewhere.dump"
    shutil.copy(run / "traj.dump", outside)
    (run / "traj.dump").unlink()
    os.symlink(outside, run / "traj.dump")
    _, problems = check_run(run)
    assert "traj.dump is a symbolic link (not verified, not followed)" in problems


def test_a_linked_folder_is_not_walked(run, tmp_path):
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "secret").write_text("x")
    os.symlink(tmp_path / "other", run / "more")
    _, problems = check_run(run)
    assert problems == ["more is a symbolic link (not verified, not followed)"]


def test_a_linked_summary_is_refused(run, tmp_path):
    shutil.move(run / "summary.json", tmp_path / "s.json")
    os.symlink(tmp_path / "s.json", run / "summary.json")
    r = subprocess.run([sys.executable, "-m", "twoview", "check", str(run)], capture_output=True, text=True)
    assert r.returncode == 2 and "summary.json is a symbolic link" in r.stderr and len(r.stderr.splitlines()) == 1


# ------------------------------------------------------------------------ the summary's own values


def first_last_energy(run_dir):
    # thermo.csv's etotal column, read here without twoview
    rows = (run_dir / "thermo.csv").read_text().splitlines()[1:]
    return float(rows[0].split(",")[4]), float(rows[-1].split(",")[4])


@pytest.mark.parametrize("key", ["initial", "final"])
def test_an_edited_energy_value_is_caught(run, key):
    e0, e1 = first_last_energy(run)
    true = {"initial": e0, "final": e1}[key]
    assert json.loads((run / "summary.json").read_text())["energy"][key] == true  # the file's own value
    edited = true
    for _ in range(5):  # five units in the last place: beyond the margin of exact arithmetic (4)
        edited = math.nextafter(edited, math.inf)
    edit_summary(run, lambda s: s["energy"].update({key: edited}))
    _, problems = check_run(run)
    assert any(p.startswith(f"summary.json records energy {key} = ") for p in problems), problems


def test_a_smaller_energy_error_is_caught(run):
    edit_summary(run, lambda s: s["energy"].update({"max_abs_rel_error": 0.0}))
    _, problems = check_run(run)
    assert any(p.startswith("summary.json records energy max_abs_rel_error = 0.0;") for p in problems)


def test_edited_counts_are_caught(run):
    def change(s):
        s["n_particles"] = 9  # traj.dump's frames hold the chain's 8
        s["steps_completed"] = 90  # thermo.csv ends at 100
    edit_summary(run, change)
    _, problems = check_run(run)
    assert "summary.json records n_particles = 9; traj.dump's first frame holds 8 atoms" in problems
    assert "summary.json records steps_completed = 90; thermo.csv ends at step 100" in problems


def test_a_shortened_run_passed_off_as_complete_is_caught(run):
    # steps and steps_completed lowered together, thermo.csv and traj.dump cut to match and their hashes
    # re-recorded: only scene.toml, the run's scene, still says 100
    lines = (run / "thermo.csv").read_text().splitlines(keepends=True)
    (run / "thermo.csv").write_text("".join(lines[:52]))  # header + steps 0..50
    text = (run / "traj.dump").read_text()
    (run / "traj.dump").write_text(text[: text.index("ITEM: TIMESTEP\n60\n")])

    def change(s):
        s["steps"] = s["steps_completed"] = 50
        s["files"] = file_hashes(run)
        s["energy"] = energy_record(read_thermo(run))
    edit_summary(run, change)
    _, problems = check_run(run)
    assert problems == ["summary.json records steps = 50; scene.toml, the run's scene, has 100"]


def test_an_edited_dt_is_caught_by_the_times(run):
    edit_summary(run, lambda s: s.update({"dt": 0.05}))
    _, problems = check_run(run)
    assert "thermo.csv time 0.04 at step 1 is not step x dt with the dt = 0.05 summary.json " \
           "records" in problems
    assert "summary.json records dt = 0.05; scene.toml, the run's scene, has 0.04" in problems


@pytest.mark.parametrize("key,value", [("steps_completed", "100"), ("steps_completed", 100.0),
                                       ("wall_seconds", True), ("ranks", "2"), ("force_evaluations", -1),
                                       ("outputs.thermo_every", "1"), ("outputs.dump_every", True),
                                       ("outputs.dump_every", 0)])
def test_numbers_of_the_wrong_type_are_problems(run, key, value):
    def change(s):
        where, k = (s["outputs"], key.split(".")[1]) if "." in key else (s, key)
        where[k] = value
    edit_summary(run, change)
    _, problems = check_run(run)
    name = key.split(".")[-1]
    assert any(f"summary.json {name}" in p and (repr(value) in p or "below" in p) for p in problems), problems


def test_check_exit_code_for_an_edited_summary(run):
    edit_summary(run, lambda s: s["energy"].update({"final": 0.0}))
    r = subprocess.run([sys.executable, "-m", "twoview", "check", str(run)], capture_output=True, text=True)
    assert r.returncode == 1 and "summary.json records energy final = 0.0" in r.stderr


def test_an_ok_status_over_a_blown_up_energy_is_caught(run):
    # the last row's energy made non-finite, its hash re-recorded: only the status still claims ok
    lines = (run / "thermo.csv").read_text().splitlines(keepends=True)
    step = lines[-1].split(",")[0]
    lines[-1] = f"{step},{lines[-1].split(',')[1]},nan,nan,nan\n"
    (run / "thermo.csv").write_text("".join(lines))

    def change(s):
        s["files"] = file_hashes(run)
        s["energy"] = energy_record(read_thermo(run))
    edit_summary(run, change)
    _, problems = check_run(run)
    assert problems == [f"status ok, but thermo.csv holds a non-finite energy at step {step}: the run blew up"]


def test_a_pipe_in_place_of_a_file_is_missing_not_read(run):
    # opening a FIFO for reading would block until a writer comes: check must never open one
    (run / "scene.toml").unlink()
    os.mkfifo(run / "scene.toml")
    r = subprocess.run([sys.executable, "-m", "twoview", "check", str(run)], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 1 and "scene.toml is missing" in r.stderr
