"""A resume verifies the stopped run before it touches it, refuses any mismatch with one line (exit 2), never
removes the stage it adopted, and cannot hang on a LAMMPS restart file.

The stopped runs are made in this process: the checkpoint writer is wrapped to raise KeyboardInterrupt (as
Ctrl-C does) right after its second checkpoint, so the stage holds a committed checkpoint of a known step."""

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from twoview import checkpoint_record
from twoview.errors import ReadError
from twoview.scenes import load_scene
from twoview.workflows.run import resume_run, run_scene

STEPS, EVERY = 400, 100  # the reference run is stopped after its checkpoint of step 200


def _stage(parent):
    found = sorted(parent.glob(".o.partial-*"))
    assert len(found) == 1, found
    return found[0]


def _stopped(tmp_path_factory, monkeypatch_module, engine, target):
    """A stopped run to DIR/o whose last checkpoint is the second one; returns (DIR, the whole run's folder)."""
    base = tmp_path_factory.mktemp(f"stopped-{engine}")
    scene = load_scene("chain", sets=["mode=all"], overrides={"steps": STEPS, "dt": 0.04 if engine == "lammps"
                                                               else 0.01, "thermo_every": 7})
    run_scene(scene, base / "whole", engine, progress=False)
    module, name = target
    original = getattr(module, name)
    calls = []

    def stop_after_second(*args, **kwargs):
        original(*args, **kwargs)
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt

    monkeypatch_module.setattr(module, name, stop_after_second)
    with pytest.raises(KeyboardInterrupt):
        run_scene(scene, base / "o", engine, progress=False, checkpoint_every=EVERY)
    monkeypatch_module.setattr(module, name, original)
    assert not (base / "o").exists()
    return base


@pytest.fixture(scope="module")
def monkeypatch_module():
    mp = pytest.MonkeyPatch()
    yield mp
    mp.undo()


@pytest.fixture(scope="module")
def stopped_reference(tmp_path_factory, monkeypatch_module):
    from twoview.engines.reference import checkpoint
    return _stopped(tmp_path_factory, monkeypatch_module, "reference", (checkpoint.Checkpoint, "save"))


@pytest.fixture(scope="module")
def stopped_lammps(tmp_path_factory, monkeypatch_module):
    pytest.importorskip("lammps")
    from twoview.engines.lammps import execute
    return _stopped(tmp_path_factory, monkeypatch_module, "lammps", (execute, "_save_checkpoint"))


def _copy(base, tmp_path):
    shutil.copytree(_stage(base), tmp_path / _stage(base).name)
    return _stage(tmp_path)


def _fingerprint(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir()) if p.is_file()}


def _rewrite_npz(stage, **change):
    z = dict(np.load(stage / "checkpoint.npz"))
    for k, f in change.items():
        z[k] = f(z[k])
    np.savez(stage / "checkpoint.npz", **z)


def _edit_json(path, **change):
    rec = json.loads(path.read_text())
    rec.update(change)
    path.write_text(json.dumps(rec))


# each damage, and the words the refusal must contain
DAMAGE = {
    "emptied checkpoint": (lambda s: (s / "checkpoint.npz").write_bytes(b""), "checkpoint.npz holds 0 bytes"),
    "half-written checkpoint": (lambda s: (s / "checkpoint.npz").write_bytes(
        (s / "checkpoint.npz").read_bytes()[:500]), "checkpoint.npz holds 500 bytes"),
    "step -5 in the checkpoint": (lambda s: _rewrite_npz(s, step=lambda v: np.int64(-5)), "sha256 differs"),
    "positions shifted by 0.5": (lambda s: _rewrite_npz(s, s_x=lambda v: v + 0.5), "sha256 differs"),
    "step -5 in the record": (lambda s: _edit_json(s / "checkpoint.json", step=-5), "step -5 is not one of"),
    "step off the schedule": (lambda s: _edit_json(s / "checkpoint.json", step=150), "step 150 is not one of"),
    "step beyond the run": (lambda s: _edit_json(s / "checkpoint.json", step=STEPS), f"step {STEPS} is not one"),
    "truncated thermo.csv": (lambda s: os.truncate(s / "thermo.csv", 100), "thermo.csv holds 100 bytes"),
    "deleted traj.dump": (lambda s: (s / "traj.dump").unlink(), "traj.dump is missing"),
    "edited thermo.csv": (lambda s: (s / "thermo.csv").write_text(
        (s / "thermo.csv").read_text().replace("0,0,", "0,1,", 1)), "first"),
    "scene.toml edited": (lambda s: (s / "scene.toml").write_text(
        (s / "scene.toml").read_text().replace("dt = 0.01", "dt = 0.02")), "scene.toml was changed"),
    "resume.json's engine": (lambda s: _edit_json(s / "resume.json", engine="lammps"), "names 'lammps'"),
    "resume.json's schedule": (lambda s: _edit_json(s / "resume.json", checkpoint_every=50), "resume.json"),
    "resume.json not JSON": (lambda s: (s / "resume.json").write_text("{"), "resume.json cannot be read"),
    "record deleted": (lambda s: (s / "checkpoint.json").unlink(), "without its record"),
}


@pytest.mark.parametrize("damage", DAMAGE)
def test_a_damaged_stopped_run_is_refused_and_kept(stopped_reference, tmp_path, damage):
    stage = _copy(stopped_reference, tmp_path)
    harm, words = DAMAGE[damage]
    harm(stage)
    before = _fingerprint(stage)
    with pytest.raises(ReadError) as err:  # exit 2, one line
        resume_run(tmp_path / "o", progress=False)
    assert words in str(err.value) and "\n" not in str(err.value)
    assert _stage(tmp_path) == stage and _fingerprint(stage) == before  # nothing touched
    assert not (tmp_path / "o").exists() and not (tmp_path / ".o.lock").exists()


def test_a_checkpoint_of_another_scene_is_refused(stopped_reference, tmp_path):
    stage = _copy(stopped_reference, tmp_path)
    other = tmp_path / "other"
    scene = load_scene("chain", sets=["mode=all", "n=16"], overrides={"steps": STEPS, "dt": 0.01})
    from twoview.engines.reference import checkpoint
    calls = []
    original = checkpoint.Checkpoint.save

    def stop(*a, **k):
        original(*a, **k)
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt

    checkpoint.Checkpoint.save = stop
    try:
        with pytest.raises(KeyboardInterrupt):
            run_scene(scene, other / "o", "reference", progress=False, checkpoint_every=EVERY)
    finally:
        checkpoint.Checkpoint.save = original
    foreign = _stage(other)
    for name in ("checkpoint.npz", "checkpoint.json"):  # data and record of the other run, both consistent
        shutil.copy(foreign / name, stage / name)
    with pytest.raises(ReadError, match="scene.toml was changed|does not match"):
        resume_run(tmp_path / "o", progress=False)
    assert _stage(tmp_path) == stage


def test_an_intact_stopped_run_resumes_to_the_uninterrupted_run(stopped_reference, tmp_path):
    _copy(stopped_reference, tmp_path)
    s = resume_run(tmp_path / "o", progress=False)
    assert s["status"] == "ok" and s["resumed_from_step"] == 2 * EVERY
    for name in ("thermo.csv", "traj.dump"):
        assert (tmp_path / "o" / name).read_bytes() == (stopped_reference / "whole" / name).read_bytes()
    assert not list(tmp_path.glob(".o.*"))


def test_a_stop_between_the_checkpoints_two_renames_resumes_from_the_new_one(stopped_reference, tmp_path):
    # checkpoint.npz already replaced, its record still pending: the committed record (made stale here) does
    # not match the data, the pending one does, and the resume goes on from it
    stage = _copy(stopped_reference, tmp_path)
    (stage / "checkpoint.json").rename(stage / checkpoint_record.PENDING)
    stale = json.loads((stage / checkpoint_record.PENDING).read_text())
    (stage / "checkpoint.json").write_text(json.dumps({**stale, "step": EVERY, "file_sha256": "0" * 64}))
    s = resume_run(tmp_path / "o", progress=False)
    assert s["status"] == "ok" and s["resumed_from_step"] == 2 * EVERY
    assert (tmp_path / "o" / "thermo.csv").read_bytes() == (stopped_reference / "whole" / "thermo.csv").read_bytes()


def test_a_resume_that_fails_keeps_the_stage(stopped_reference, tmp_path, monkeypatch):
    from twoview.engines.reference.engine import ReferenceEngine
    stage = _copy(stopped_reference, tmp_path)

    def broken(*a, **k):
        raise RuntimeError("engine failed")

    monkeypatch.setattr(ReferenceEngine, "run", broken)
    with pytest.raises(RuntimeError):
        resume_run(tmp_path / "o", progress=False)
    kept = _stage(tmp_path)  # renamed for this process, which is the same one here
    assert kept == stage and (kept / "checkpoint.npz").is_file() and not (tmp_path / ".o.lock").exists()


# --- LAMMPS: the restart file ----------------------------------------------------------------------------------

def _forge_restart(stage, content: bytes):
    """Replace the restart file and make its record agree (size and sha256): only LAMMPS's read can tell."""
    rec_path = stage / "checkpoint.json"
    rec = json.loads(rec_path.read_text())
    (stage / rec["file"]).write_bytes(content)
    rec.update(file_bytes=len(content), file_sha256=hashlib.sha256(content).hexdigest())
    rec_path.write_text(json.dumps(rec))
    return rec


def test_lammps_restart_changed_after_its_record_is_refused(stopped_lammps, tmp_path):
    stage = _copy(stopped_lammps, tmp_path)
    rec = json.loads((stage / "checkpoint.json").read_text())
    data = bytearray((stage / rec["file"]).read_bytes())
    data[len(data) // 2] ^= 0xFF
    (stage / rec["file"]).write_bytes(bytes(data))
    with pytest.raises(ReadError, match="sha256 differs"):
        resume_run(tmp_path / "o", progress=False)
    assert _stage(tmp_path) == stage


@pytest.mark.parametrize("seed", [1, 2])
def test_lammps_restart_of_random_bytes_behind_a_forged_record_is_refused(stopped_lammps, tmp_path, seed):
    stage = _copy(stopped_lammps, tmp_path)
    rec = json.loads((stage / "checkpoint.json").read_text())
    original = (stage / rec["file"]).read_bytes()
    rng = np.random.default_rng(seed)
    _forge_restart(stage, original[:100] + rng.bytes(len(original) - 100))  # LAMMPS's header, then noise
    t0 = time.monotonic()
    with pytest.raises(ReadError, match="LAMMPS cannot read|did not finish reading"):
        resume_run(tmp_path / "o", progress=False)
    assert time.monotonic() - t0 < 120
    assert _stage(tmp_path) == stage


def test_the_restart_watchdog_kills_a_reader_that_hangs_and_ignores_sigterm(tmp_path, monkeypatch):
    from twoview.engines.lammps import execute
    (tmp_path / "x.restart").write_bytes(b"\0" * 10)
    # a reader that never returns and ignores SIGTERM, as LAMMPS looping in C on a damaged file
    monkeypatch.setattr(execute, "_PROBE", "import signal, sys\nsignal.signal(signal.SIGTERM, signal.SIG_IGN)\n"
                                           "open(sys.argv[1] + '.pid', 'w').write(str(__import__('os').getpid()))\n"
                                           "while True: pass\n")
    monkeypatch.setattr(execute, "PROBE_SECONDS", 2.0)
    t0 = time.monotonic()
    problem = execute.restart_problem(tmp_path, "x.restart", 10)
    assert "did not finish reading x.restart within 2 s" in problem
    assert time.monotonic() - t0 < 30
    pid = int((tmp_path / "x.restart.pid").read_text())
    time.sleep(0.2)
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)  # killed (SIGKILL after the grace), not left spinning


def test_an_intact_lammps_stopped_run_resumes(stopped_lammps, tmp_path):
    _copy(stopped_lammps, tmp_path)
    s = resume_run(tmp_path / "o", progress=False)
    assert s["status"] == "ok" and s["resumed_from_step"] == 2 * EVERY, s["message"]
    # bonds only: the restart changes no sum (test_resume.py), so the resumed run is the uninterrupted one
    assert (tmp_path / "o" / "thermo.csv").read_bytes() == (stopped_lammps / "whole" / "thermo.csv").read_bytes()


def test_the_cli_refuses_with_one_line_and_exit_2(stopped_reference, tmp_path):
    stage = _copy(stopped_reference, tmp_path)
    (stage / "checkpoint.npz").write_bytes(b"")
    dead = tmp_path / ".o.partial-999999"  # a stage of a process that is gone, as after SIGKILL
    stage.rename(dead)
    r = subprocess.run([sys.executable, "-m", "twoview", "resume", str(tmp_path / "o")], capture_output=True,
                       text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert r.stderr.startswith("twoview: error: the checkpoint in") and dead.is_dir()
