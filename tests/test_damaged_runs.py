"""Damaged run directories are refused by every command and reader that reads one, with a one-line error and
exit code 2, never analysed as if whole.

Three kinds of damage to a small real run: a traj.dump of random bytes, a traj.dump cut at a frame boundary
(a valid dump of fewer frames: only summary.json's recorded size and sha256 tell it from the run's), a
thermo.csv cut inside a number (which parses as another number).  The commands check the files against
summary.json's record first (twoview.rundir.verify_recorded); the readers themselves refuse the malformed
files where there is no record (a folder written by hand).
"""

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from twoview import api
from twoview.analysis.entropy import entropy_series
from twoview.analysis.fields import fields_at_times
from twoview.analysis.mixing import interpenetration_series
from twoview.analysis.partition import energy_partition
from twoview.comparison import compare_runs
from twoview.errors import ReadError
from twoview.rundir import read_thermo, verify_recorded
from twoview.scenes import load_scene
from twoview.trajio import frame_steps, iter_frames, last_frame
from twoview.workflows.run import run_scene

# 64 Lucy particles, 50 steps, a frame every 10: frames 0, 10, ..., 50 (six)
RUN = {"steps": 50, "dump_every": 10, "thermo_every": 5, "integrator": "verlet"}


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    out = tmp_path_factory.mktemp("damaged") / "whole"
    scene = load_scene("spam-free-expansion", ["n=64", "h=1.5"], RUN)
    assert run_scene(scene, out, "reference", progress=False)["status"] == "ok"
    assert frame_steps(out / "traj.dump").tolist() == [0, 10, 20, 30, 40, 50]
    return out


def binary_dump(run):
    (run / "traj.dump").write_bytes(np.random.default_rng(1).bytes(5000))


def dump_cut_at_a_frame(run):
    text = (run / "traj.dump").read_text()
    starts = [k for k in range(len(text)) if text.startswith("ITEM: TIMESTEP", k)]
    (run / "traj.dump").write_text(text[: starts[2]])  # frames 0 and 10 of six


def thermo_cut_in_a_number(run):
    text = (run / "thermo.csv").read_text()
    (run / "thermo.csv").write_text(text[: len(text) - 6])  # the last row's etotal loses its last digits


DAMAGE = {"binary-dump": binary_dump, "dump-cut-at-a-frame": dump_cut_at_a_frame,
          "thermo-cut-in-a-number": thermo_cut_in_a_number}


def damaged(whole, tmp_path, kind, keep_record=True):
    run = tmp_path / kind
    shutil.copytree(whole, run)
    DAMAGE[kind](run)
    if not keep_record:  # as a run written by hand: nothing recorded to check against
        s = json.loads((run / "summary.json").read_text())
        s.pop("files")
        (run / "summary.json").write_text(json.dumps(s))
    return run


def twoview(*args):
    return subprocess.run([sys.executable, "-m", "twoview", *map(str, args)], capture_output=True, text=True,
                          timeout=300)


# each command with the file it reads; the damage to a file a command does not read is not its to refuse
COMMANDS = {
    "compare": (lambda run, whole, out: ("compare", whole, run, "-o", out), ("traj.dump", "thermo.csv")),
    "fields": (lambda run, whole, out: ("fields", run, "--grid", "8", "-o", out), ("traj.dump",)),
    "entropy": (lambda run, whole, out: ("entropy", run, "-o", out), ("traj.dump",)),
    "partition": (lambda run, whole, out: ("partition", run, "-o", out), ("thermo.csv",)),
    "interpenetration": (lambda run, whole, out: ("interpenetration", run, "-o", out), ("traj.dump",)),
}
FILE_OF = {"binary-dump": "traj.dump", "dump-cut-at-a-frame": "traj.dump", "thermo-cut-in-a-number": "thermo.csv"}
CLI_CASES = [pytest.param(c, k, id=f"{c}-{k}") for c in COMMANDS for k in DAMAGE if FILE_OF[k] in COMMANDS[c][1]]


@pytest.mark.parametrize("command,kind", CLI_CASES)
def test_commands_refuse_a_damaged_run(whole, tmp_path, command, kind):
    run = damaged(whole, tmp_path, kind)
    args, _ = COMMANDS[command]
    r = twoview(*args(run, whole, tmp_path / "out"))
    assert r.returncode == 2, (r.returncode, r.stderr[-800:])
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert FILE_OF[kind] in lines[0] and "summary.json" in lines[0], lines[0]
    assert not (tmp_path / "out").exists()  # nothing written


def test_the_whole_run_passes(whole, tmp_path):
    verify_recorded(whole)
    r = twoview("interpenetration", whole, "-o", tmp_path / "e")  # quadrants of two labels
    assert r.returncode == 0, r.stderr


# readers of a file (which know no record: they refuse what is malformed) and readers of a run directory
FILE_READERS = {
    "traj.dump": [lambda run: list(iter_frames(run / "traj.dump")), lambda run: last_frame(run / "traj.dump")],
    "thermo.csv": [lambda run: read_thermo(run)],
}
RUN_READERS = {
    "traj.dump": [lambda run: list(entropy_series(run, 1.5)["particle"]), lambda run: fields_at_times(run, 8, None, 1.5),
                  lambda run: interpenetration_series(run, 1.5), lambda run: api.open_run(run).last_frame(),
                  lambda run: list(api.open_run(run).frames()), lambda run: api.open_run(run).universe()],
    "thermo.csv": [lambda run: energy_partition(run), lambda run: api.open_run(run).thermo],
}


@pytest.mark.parametrize("keep_record", [True, False], ids=["recorded", "hand-written"])
@pytest.mark.parametrize("kind", DAMAGE)
def test_readers_refuse_damage(whole, tmp_path, kind, keep_record):
    """With the record every reader of a run directory refuses the three kinds; without it, and for the
    readers of a file, the dump of fewer frames is a valid dump (nothing to tell it by) and the other two are
    malformed, refused by the readers themselves."""
    run = damaged(whole, tmp_path, kind, keep_record)
    name = FILE_OF[kind]
    malformed = kind != "dump-cut-at-a-frame"
    readers = (FILE_READERS[name] if malformed else []) + (RUN_READERS[name] if keep_record or malformed else [])
    for read in readers:
        with pytest.raises(ReadError) as err:
            read(run)
        assert "\n" not in str(err.value) and name in str(err.value)
    if not malformed and not keep_record:
        assert len(list(iter_frames(run / "traj.dump"))) == 2  # what the record alone tells from the run


def test_compare_of_runs_cut_alike_is_refused(whole, tmp_path):
    """compare_runs of two runs whose dumps lost the same frames: each differs from its own record."""
    a, b = damaged(whole, tmp_path / "a", "dump-cut-at-a-frame"), damaged(whole, tmp_path / "b",
                                                                          "dump-cut-at-a-frame")
    with pytest.raises(ReadError, match="bytes, not the .* summary.json records"):
        compare_runs(a, b)


def test_a_dump_cut_inside_a_number_is_refused(whole, tmp_path):
    run = tmp_path / "r"
    shutil.copytree(whole, run)
    text = (run / "traj.dump").read_text()
    (run / "traj.dump").write_text(text[:-3])  # the last row's last number loses its last digits
    with pytest.raises(ReadError, match="ends inside a line"):
        list(iter_frames(run / "traj.dump"))


def test_the_column_analysis_refuses_an_edited_scene(tmp_path):
    """The column analyses take the run's scene from its scene.toml: one edited after the run (a spring, a
    width) would measure another scene's run, so the record is checked first."""
    from twoview.workflows.column import column_workflow

    run = tmp_path / "col"
    scene = load_scene("md-column", ["n=40", "width=4", "equilibration=0.2", "collapse=0.2"], {"integrator": "verlet"})
    assert run_scene(scene, run, "reference", progress=False)["status"] == "ok"
    text = (run / "scene.toml").read_text()
    (run / "scene.toml").write_text(text.replace("width = 4", "width = 5", 1))
    assert (run / "scene.toml").read_text() != text  # the edit took
    with pytest.raises(ReadError, match="scene.toml .*summary.json"):
        column_workflow(run, tmp_path / "out")
    assert not (tmp_path / "out").exists()
