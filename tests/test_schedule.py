"""The output schedule is pinned on every path: thermo rows and dump frames at other steps than those asked for
(every 2 where 4 were asked, a schedule off by one, the right count at wrong steps, a step past the run) end a
run ``error`` or ``interrupted``, never ``ok``, with a message naming the first wrong step.

Each path (reference, in-process LAMMPS, mpiexec, resume on both engines, `twoview collect` of a bare-lmp deck
run) makes one small real run; its staging folder is copied just before the path hands it to the status logic
(twoview.workflows.run.finish_run, which calls rundir.output_problems), the copy's thermo.csv or traj.dump is
rewritten with the same rows and frames at other steps, and the same call is made on it.  The expected steps
come from the request alone: 8 steps, a row and a frame every 4 -> steps 0, 4, 8.
"""

import shutil
import subprocess
import sys

import pytest

from twoview.engines.lammps.loader import executable
from twoview.scenes import load_scene
from twoview.workflows import run as run_mod
from twoview.workflows.collect import collect

STEPS, EVERY = 8, 4
RUN = {"steps": STEPS, "thermo_every": EVERY, "dump_every": EVERY, "integrator": "verlet"}
# name -> (steps written, status, first wrong step as the message names it); want = 0, 4, 8
CASES = {
    "every-2": ([0, 2, 4, 6, 8], "error", "step 2 where step 4 was expected"),
    "off-by-one": ([0, 3, 7, 8], "error", "step 3 where step 4 was expected"),
    "shifted": ([1, 5, 9], "error", "step 1 where step 0 was expected"),
    "right-count-wrong-steps": ([0, 6, 8], "error", "step 6 where step 4 was expected"),
    "past-the-end": ([0, 4, 8, 12], "error", "step 12 follows the last expected step 8"),
    "short": ([0, 4, 6], "interrupted", "ends at step 6 of 8"),
}
FILES = ("thermo.csv", "traj.dump")
FINISH_RUN = run_mod.finish_run  # the status logic itself, before a test wraps it


def restep_thermo(path, steps):
    """thermo.csv with its rows, taken in turn, labelled with ``steps``."""
    lines = path.read_text().splitlines(keepends=True)
    head, rows = lines[0], [ln for ln in lines[1:] if not ln.startswith("#")]  # fix print's title on a resume
    path.write_text(head + "".join(f"{s}," + rows[k % len(rows)].split(",", 1)[1] for k, s in enumerate(steps)))


def restep_dump(path, steps):
    """traj.dump with its frames, taken in turn, labelled with ``steps``."""
    frames = ["ITEM: TIMESTEP\n" + f for f in path.read_text().split("ITEM: TIMESTEP\n")[1:]]
    out = []
    for k, s in enumerate(steps):
        lines = frames[k % len(frames)].split("\n")
        lines[1] = str(s)
        out.append("\n".join(lines))
    path.write_text("".join(out))


def damage(folder, name, steps):
    (restep_thermo if name == "thermo.csv" else restep_dump)(folder / name, steps)


def capture(monkeypatch, tmp_path, stop_first=False):
    """Record each call of finish_run with a copy of its staging folder as the engine left it; with
    ``stop_first`` the first call stops the run as Ctrl-C would (its checkpoint then continues it)."""
    calls = []

    def finish(scene, stage, **kw):
        if stop_first and not calls:
            calls.append(None)
            raise KeyboardInterrupt
        snap = tmp_path / f"snap-{len(calls)}"
        shutil.copytree(stage, snap)
        calls.append((scene, snap, kw))
        return FINISH_RUN(scene, stage, **kw)

    monkeypatch.setattr(run_mod, "finish_run", finish)
    return calls


def check_every_case(tmp_path, status_of):
    """``status_of(folder)`` -> (status, message) of a copy of the path's outputs; every case refused."""
    for case, (steps, status, first) in CASES.items():
        for name in FILES:
            folder = tmp_path / f"{case}-{name}"
            status_of.copy(folder)
            damage(folder, name, steps)
            got, message = status_of(folder)
            want = status if name == "thermo.csv" or status == "error" else "error"
            # a short dump with complete thermo rows: every step ran but a frame is missing -> error
            assert got == want, (case, name, message)
            assert name in message and first in message, (case, name, message)


class Finish:
    """The status logic of a run_scene or resume_run path: finish_run with the arguments the path gave."""

    def __init__(self, call):
        self.scene, self.snap, self.kw = call

    def copy(self, folder):
        shutil.copytree(self.snap, folder)

    def __call__(self, folder):
        s = FINISH_RUN(self.scene, folder, **self.kw)
        return s["status"], s["message"]


@pytest.mark.parametrize("engine,ranks", [("reference", 1), ("lammps", 1), ("lammps", 2)],
                         ids=["reference", "lammps-in-process", "lammps-mpiexec"])
def test_wrong_steps_are_refused_on_each_run_path(tmp_path, monkeypatch, engine, ranks):
    calls = capture(monkeypatch, tmp_path)
    summary = run_mod.run_scene(load_scene("chain", [], RUN), tmp_path / "run", engine, ranks=ranks,
                                progress=False, analyses=False)
    assert summary["status"] == "ok"  # the undamaged outputs
    check_every_case(tmp_path, Finish(calls[-1]))


@pytest.mark.parametrize("engine", ["reference", "lammps"])
def test_wrong_steps_are_refused_after_a_resume(tmp_path, monkeypatch, engine):
    calls = capture(monkeypatch, tmp_path, stop_first=True)
    scene = load_scene("chain", [], RUN)
    with pytest.raises(KeyboardInterrupt):
        run_mod.run_scene(scene, tmp_path / "run", engine, progress=False, analyses=False, checkpoint_every=3)
    summary = run_mod.resume_run(tmp_path / "run", progress=False)
    assert summary["status"] == "ok" and summary["resumed_from_step"] > 0
    check_every_case(tmp_path, Finish(calls[-1]))


class Collect:
    """`twoview collect` of a deck folder in which bare lmp ran."""

    def __init__(self, deck):
        self.deck = deck

    def copy(self, folder):
        shutil.copytree(self.deck, folder)

    def __call__(self, folder):
        s = collect(folder)
        return s["status"], s["message"]


def test_wrong_steps_are_refused_by_collect(tmp_path):
    deck = tmp_path / "deck"
    made = subprocess.run([sys.executable, "-m", "twoview", "deck", "chain", "--integrator", "verlet", "--steps",
                           str(STEPS), "--thermo-every", str(EVERY), "--dump-every", str(EVERY), "-o", str(deck)],
                          capture_output=True, text=True, timeout=120)
    assert made.returncode == 0, made.stderr
    ran = subprocess.run([executable("lmp"), "-in", "in.lmp"], cwd=deck, capture_output=True, text=True,
                         timeout=120)
    assert ran.returncode == 0, ran.stdout[-500:]
    status_of = Collect(deck)
    whole = tmp_path / "whole"
    status_of.copy(whole)
    assert status_of(whole) == ("ok", "")  # the undamaged outputs
    check_every_case(tmp_path, status_of)
