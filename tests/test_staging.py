"""The staging folder and the lock beside an output: races for one -o, empty output directories that cannot be
replaced (read-only, a mount point), and a finished run that cannot be moved into place leave no hidden copy."""

import os
import stat
import subprocess
import sys

import pytest

from twoview import rundir
from twoview.errors import InputError
from twoview.rundir import staged


def _hidden(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def test_concurrent_runs_to_one_output_give_one_run_and_no_hidden_copy(tmp_path):
    # 4 runs started together: one writes o, the others refuse (exit 2) before computing anything
    args = [sys.executable, "-m", "twoview", "run", "chain", "--engine", "reference", "--steps", "200", "-q",
            "-o", str(tmp_path / "o")]
    procs = [subprocess.Popen(args, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
             for _ in range(4)]
    codes = sorted(p.wait(timeout=300) for p in procs)
    errs = [p.stderr.read() for p in procs]
    assert codes == [0, 2, 2, 2], errs
    assert _hidden(tmp_path) == [] and (tmp_path / "o" / "summary.json").is_file()


def test_a_run_that_waited_for_the_lock_refuses_before_computing(tmp_path, monkeypatch):
    # the race the lock alone misses: this run checked o (empty), then another run to o finished and let the lock
    # go, then this run took it; holding the lock it must see the finished run and refuse, leaving nothing
    out = tmp_path / "o"
    take = rundir._take_lock

    def another_run_finishes_first(lock, target):
        out.mkdir()
        (out / "summary.json").write_text("{}")
        return take(lock, target)

    monkeypatch.setattr(rundir, "_take_lock", another_run_finishes_first)
    body = []
    with pytest.raises(InputError, match="already holds another run"):
        with staged(out):
            body.append(1)
    assert body == [] and _hidden(tmp_path) == []


def test_a_lock_left_by_a_killed_run_does_not_block(tmp_path):
    (tmp_path / ".o.lock").write_text("999999\n")  # no process holds it (flock dies with its holder)
    with staged(tmp_path / "o") as stage:
        (stage / "x").write_text("1")
    assert (tmp_path / "o" / "x").read_text() == "1" and _hidden(tmp_path) == []


def test_a_live_holder_is_named(tmp_path):
    with staged(tmp_path / "o"):
        child = subprocess.run([sys.executable, "-c", "from twoview.rundir import staged\n"
                                f"with staged({str(tmp_path / 'o')!r}): pass"], capture_output=True, text=True,
                               timeout=60)
    assert f"another twoview run (pid {os.getpid()}) is writing" in child.stderr


def test_an_empty_read_only_output_directory_is_refused_and_kept(tmp_path):
    # refused rather than replaced by a writable directory: the mode is the user's decision
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    r = subprocess.run([sys.executable, "-m", "twoview", "run", "chain", "--engine", "reference", "--steps", "10",
                        "-q", "-o", str(ro)], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "is not writable" in r.stderr and len(r.stderr.splitlines()) == 1
    assert stat.S_IMODE(ro.stat().st_mode) == 0o555 and list(ro.iterdir()) == [] and _hidden(tmp_path) == []


def test_an_empty_output_directory_keeps_its_mode(tmp_path):
    d = tmp_path / "d"
    d.mkdir()
    d.chmod(0o750)
    with staged(d) as stage:
        (stage / "x").write_text("1")
    assert stat.S_IMODE(d.stat().st_mode) == 0o750 and (d / "x").is_file()


def test_a_mount_point_as_output_is_refused_before_anything(tmp_path, monkeypatch):
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    real = os.path.ismount
    monkeypatch.setattr(rundir.os.path, "ismount", lambda p: str(p) == str(mnt) or real(p))
    with pytest.raises(InputError, match="is a mount point.*-o '.*mnt/run'"):
        with staged(mnt):
            pass
    assert _hidden(tmp_path) == [] and list(mnt.iterdir()) == []


def test_a_run_that_cannot_be_moved_into_place_leaves_no_hidden_copy(tmp_path, monkeypatch):
    def fails(stage, path):
        raise OSError(16, "Device or resource busy")

    monkeypatch.setattr(rundir, "_move_into_place", fails)
    with pytest.raises(InputError, match="could not be moved into place"):
        with staged(tmp_path / "o") as stage:
            (stage / "thermo.csv").write_text("x")
    assert _hidden(tmp_path) == []


def test_an_adopted_stage_that_cannot_be_moved_stays(tmp_path, monkeypatch):
    old = tmp_path / ".o.partial-999999"
    old.mkdir()
    (old / "resume.json").write_text("{}")
    monkeypatch.setattr(rundir, "_move_into_place", lambda s, p: (_ for _ in ()).throw(OSError(16, "busy")))
    with pytest.raises(InputError, match="stays in"):
        with staged(tmp_path / "o", resumable=True, adopt=old):
            pass
    assert len(list(tmp_path.glob(".o.partial-*"))) == 1
