"""Execute a written deck: in-process through the LAMMPS Python API, or as ``mpiexec -np N lmp``.

In-process, the deck's commands run as written in ``in.lmp``: one ``run`` per
phase, split only at checkpoints.  Progress and the energy watch come from the
rows of thermo.csv as LAMMPS writes them, in-process (a thread beside the run)
and under mpiexec (ThermoWatch); a bad row stops the run.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import math
import os
import re
import select
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from ...checkpoint_record import PrefixHashes, commit, make_record, write_pending
from ...errors import EngineError
from ...monitor import Progress, check_energy, energy_scale, first_bad_row
from ...rundir import read_thermo
from .loader import executable, lammps_class


# LAMMPS errors that mean the particles flew apart (or came too close), not that the deck is wrong,
# each with what to try.
BLOW_UP_SIGNS = {
    "Bond atoms": "try a smaller dt",
    "Lost atoms": "try a smaller dt",
    "Out of range atoms": "try a smaller dt",
    "Non-numeric atom coords": "try a smaller dt",
    "Too many neighbor": "try a smaller dt",
    "Pair distance < table inner cutoff": "two particles came closer than the table's inner cutoff: use the exact "
                                          "expression instead of a table (or a smaller dt if they should not meet)",
    "Bond length < table inner cutoff": "a bond became shorter than its table covers: try a smaller dt",
    "Bond length > table outer cutoff": "a bond became longer than its table covers: try a smaller dt",
    "Particle on or inside fix wall": "a particle crossed the wall: try a smaller dt",
    "cannot be 0.0": "the kinetic-energy control found a zero temperature (particles at rest or lost): "
                     "try a smaller dt",
    "Bond/angle/dihedral extent": "a bond stretched across more than half the box: try a smaller dt",
}
def blow_up_advice(message: str) -> str | None:
    """What to try, when a LAMMPS error message means the particles flew apart (None: it means something else)."""
    return next((a for sign, a in BLOW_UP_SIGNS.items() if sign in message), None)


LEPTON_HINT = ("LAMMPS's pair_style lepton divides the force by r, so two particles at exactly zero separation "
               "give non-finite forces (the reference engine evaluates F/r directly); otherwise try a smaller dt")


@dataclass
class Execution:
    status: str
    message: str
    force_evaluations: int
    wall_seconds: float
    measurements: list | None = None


def _lammps_message(err: Exception) -> str:
    text = " ".join(str(err).split())
    return text or type(err).__name__


def _runs(phases, size):
    """(steps, commands before, whether it needs a full setup) of each run command: every phase in pieces of
    ``size()`` steps, asked afresh before each piece."""
    for n, pre in phases:
        left, first = n, True
        while left > 0:
            m = min(size(), left)
            yield m, (pre if first else []), first
            left -= m
            first = False


CHECKPOINT_RECORD = "checkpoint.json"  # names the restart file checkpoint-STEP.restart it commits


def resume_setup(deck, step: int, restart: str) -> list[str]:
    """The deck's setup continuing from the restart file of ``step``: read_restart instead of read_data (the
    restart holds the box, boundary and atom style), fix print appending without a new title line, and the
    dump appending from the step after the checkpoint (the checkpoint's own frame is written already)."""
    out = []
    for ln in deck.setup:
        if ln.startswith(("boundary ", "atom_style ")):
            continue
        if ln.startswith("read_data "):
            ln = f"read_restart {restart}"
        elif ln.startswith(("fix twv_thermo ", "fix twv_control ")):
            ln = _appending(ln)
        out.append(ln)
    return out + [f"dump_modify twv_traj append yes delay {step + 1}"]


def _appending(fix_print: str) -> str:
    """A fix print of the deck appending to its file (thermo.csv's header comment line is dropped when the run
    finishes)."""
    return re.sub(r" file (\S+) ", r" append \1 ", fix_print).split(' "title"')[0].split(" title ")[0]


# Reads a restart file in a child process and prints its atom count: LAMMPS's read_restart trusts the file (a
# damaged one can make it loop forever in C, where no signal reaches Python), so a resume reads it there first.
_PROBE = ("import sys\n"
          "from twoview.engines.lammps.loader import lammps_class\n"
          "lmp = lammps_class()(cmdargs=['-log', 'none', '-screen', 'none', '-nocite'])\n"
          "lmp.command('read_restart ' + sys.argv[1])\n"
          "print('natoms', int(lmp.get_natoms()))\n")
PROBE_SECONDS = 15.0  # and 1 s more per MB: a restart that a fresh LAMMPS cannot read in that time is refused


def restart_problem(folder: Path, name: str, natoms: int) -> str | None:
    """Why the restart file ``folder/name`` cannot continue a run of ``natoms`` atoms (None: it can), from a
    child LAMMPS that reads it under a time limit and is killed (with its process group) when over it."""
    size_mb = (Path(folder) / name).stat().st_size / 1e6
    limit = PROBE_SECONDS + size_mb
    src = str(Path(__file__).resolve().parents[3])  # the folder that holds this twoview package
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (src, os.environ.get("PYTHONPATH")) if p)}
    proc = subprocess.Popen([sys.executable, "-c", _PROBE, name], cwd=folder, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, text=True, start_new_session=True,
                            preexec_fn=_die_with_parent, env=env)
    try:
        out, _ = proc.communicate(timeout=limit)
    except subprocess.TimeoutExpired:
        return f"LAMMPS did not finish reading {name} within {limit:.0f} s"
    finally:
        stop_group(proc, grace=0.5)
    m = re.search(r"^natoms (\d+)$", out or "", re.MULTILINE)
    if proc.returncode != 0 or m is None:
        errors = [ln.strip() for ln in (out or "").splitlines() if "ERROR" in ln or "Error" in ln]
        why = errors[-1].split(" (src/")[0].removeprefix("Exception: ") if errors else f"exit {proc.returncode}"
        return f"LAMMPS cannot read {name}: {why}"
    if int(m[1]) != natoms:
        return f"{name} holds {m[1]} atoms, the scene {natoms}"
    return None


def resume_plan(deck, step: int) -> tuple[list[str], list]:
    """(the phase commands to replay before continuing, the phases left) from ``step`` on."""
    replay, plan, a = [], [], 0
    for n, pre in deck.run_phases():
        b = a + n
        if a <= step:
            replay += [c for c in pre if not c.startswith("print ")]  # its output was written before the stop
        if b > step:
            plan.append((b - max(a, step), [] if a <= step else pre))
        a = b
    return replay, plan


def _save_checkpoint(lmp, deck, folder: Path, record: dict, hashes: PrefixHashes) -> None:
    """write_restart to a file of its own step, then the record naming it (renamed into place: the record is
    what commits the checkpoint), then the older restart files go.  A kill leaves the previous checkpoint or
    the new one, each with the record of its own step.  fix print buffers thermo.csv: it is closed (unfix) for
    the record of its size, and defined again, appending."""
    lmp.command("unfix twv_thermo")
    lmp.command(_appending(next(ln for ln in deck.setup if ln.startswith("fix twv_thermo "))))
    name = f"checkpoint-{record['step']}.restart"
    lmp.command(f"write_restart {name}")
    sizes = {"thermo.csv": (folder / "thermo.csv").stat().st_size, "traj.dump": (folder / "traj.dump").stat().st_size}
    record = make_record(folder, engine="lammps", step=record["step"], data_file=name, output_bytes=sizes,
                         hashes=hashes, **{k: v for k, v in record.items() if k != "step"}, restart=name,
                         thermo_bytes=sizes["thermo.csv"],
                         dump_bytes=sizes["traj.dump"])
    write_pending(folder, record)
    commit(folder)
    for old in folder.glob("checkpoint-*.restart"):
        if old.name != name:
            old.unlink(missing_ok=True)


def _quietly(fn):
    def call():
        try:
            fn()
        except Exception:  # noqa: BLE001 - measure() runs the same work again and reports its error there
            pass
    return call


@contextlib.contextmanager
def c_stdout_silenced():
    """Send what C code prints to stdout (e.g. MACHDYN's banners, printed even with -screen none) to /dev/null
    for the duration: twoview's own output stays readable.  Python's sys.stdout is flushed first and C's stdio
    buffer before fd 1 is restored."""
    libc = ctypes.CDLL(None)
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError, AttributeError):  # no usable fd 1 (e.g. captured output): nothing to silence
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        libc.fflush(None)
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


class _RunWatcher(threading.Thread):
    """While LAMMPS runs in this process (the Python API releases the GIL), read the thermo.csv rows it writes:
    progress, the energy watch of :class:`ThermoWatch`, and a Ctrl-C or SIGTERM, which are delivered to Python
    only when the LAMMPS call returns.  A bad row or a signal makes LAMMPS stop the run at its next timer check
    (``lammps_force_timeout``), so the deck's single ``run N`` is what runs, with no Python work per step."""

    POLL = 0.2  # seconds between reads of thermo.csv

    def __init__(self, lmp, deck, folder: Path, bar):
        super().__init__(daemon=True)
        self.lmp, self.bar = lmp, bar
        self.watch = ThermoWatch(folder / "thermo.csv", deck.dt, deck.watch_from,
                                 folder / "control.csv" if deck.control_fix else None)
        self.bad: str | None = None
        self.lock = threading.Lock()
        self.halt = threading.Event()
        self.wake = None
        if threading.current_thread() is threading.main_thread():
            a, b = socket.socketpair()
            a.setblocking(False)
            b.setblocking(False)
            try:
                self.old_fd = signal.set_wakeup_fd(a.fileno(), warn_on_full_buffer=False)
                self.wake = (a, b)
            except (ValueError, OSError):
                a.close()
                b.close()

    def run(self) -> None:
        while not self.halt.is_set():
            if self.wake is not None:
                ready, _, _ = select.select([self.wake[1]], [], [], self.POLL)
                if self.halt.is_set():  # finish() woke this thread: the run is over
                    return
                if ready:
                    with contextlib.suppress(OSError):
                        self.wake[1].recv(64)
                    self.lmp.force_timeout()  # the signal's Python handler runs once the run returns
            elif self.halt.wait(self.POLL):
                return
            self.check()
            if self.bad:
                self.lmp.force_timeout()
                return

    def check(self) -> str | None:
        """Read the rows written since the last read (from this thread or the caller's); the first bad row's
        message, if any."""
        with self.lock:
            if self.bad is None:
                self.bad = self.watch.poll()
            self.bar.update(self.watch.last_step)
            return self.bad

    def finish(self) -> str | None:
        """Stop the thread, read the last rows; the first bad row's message, if any."""
        self.halt.set()
        if self.is_alive():
            if self.wake is not None:
                with contextlib.suppress(OSError):
                    self.wake[0].send(b"\0")  # end its select() now rather than at the next poll
            self.join()
        if self.wake is not None:
            with contextlib.suppress(ValueError):
                signal.set_wakeup_fd(self.old_fd)
            for sock in self.wake:
                sock.close()
            self.wake = None
        self.check()
        return self.bad


def run_inprocess(deck, folder: Path, label: str, progress: bool = True, measure=None,
                  checkpoint_every: int = 0, resume: bool = False, install=None, prepare=None) -> Execution:
    """Run the deck in this process, with the commands of in.lmp: one ``run`` per phase (split only at
    checkpoints, continuing with ``run M pre no post no``).  Progress and the energy watch come from the rows of
    thermo.csv as LAMMPS writes them (:class:`_RunWatcher`).  ``measure(lmp, step) -> dict``, if given, is
    called after the first run command and at the end (its time is not counted in wall_seconds).
    ``checkpoint_every``: write a restart file and its record every that many steps; ``resume``: continue from
    them.  ``install(lmp)``, if given, runs after the setup commands (e.g. to set a fix external callback).
    ``prepare()``, if given, runs in a thread beside the first run command (LAMMPS releases the GIL) and is
    waited for before ``measure``; what it raises is left for ``measure`` to meet again."""
    lmp_cls = lammps_class()
    old = os.getcwd()
    os.chdir(folder)
    t0 = time.perf_counter()
    lmp = watcher = helper = None
    done, runs, m, status, message = 0, 0, 0, "ok", ""
    measured, t_measure = [], 0.0
    setup, phases, replay = deck.setup, deck.run_phases(), []
    if resume:
        rec = json.loads((Path(folder) / CHECKPOINT_RECORD).read_text())
        done, runs = int(rec["step"]), int(rec["runs"])
        for name in ("thermo.csv", "traj.dump"):
            with open(Path(folder) / name, "r+b") as fh:
                fh.truncate(int(rec[f"{'thermo' if name == 'thermo.csv' else 'dump'}_bytes"]))
        setup = resume_setup(deck, done, str(rec["restart"]))
        replay, phases = resume_plan(deck, done)
    try:
        lmp = lmp_cls(cmdargs=["-log", "none" if resume else "log.lammps", "-screen", "none", "-nocite"])
        if resume:
            lmp.command("log log.lammps append")
        with c_stdout_silenced():
            lmp.commands_list(setup)
        lmp.commands_list(replay)
        if install is not None:
            install(lmp)
        runs_before = runs  # the first run command of this process needs the full setup
        setup_needed = False  # and so does the one after a checkpoint (its fix print is new)
        bar = Progress(label, deck.steps, progress)
        size = (lambda: checkpoint_every - done % checkpoint_every) if checkpoint_every else (lambda: deck.steps)
        hashes = PrefixHashes()
        watcher = _RunWatcher(lmp, deck, Path(folder), bar)
        watcher.start()
        if prepare is not None and measure is not None:
            helper = threading.Thread(target=_quietly(prepare), name="twoview-prepare", daemon=True)
            helper.start()
        for m, pre, fresh in _runs(phases, size):
            lmp.commands_list(pre)
            full = runs == runs_before or (fresh and pre) or setup_needed
            lmp.command(f"run {m}" if full else f"run {m} pre no post no")
            setup_needed = False
            reached = int(lmp.extract_global("ntimestep"))
            if reached < done + m:  # the watcher or fix halt (an energy bound checked inside the run) ended it
                done, runs = reached, runs + 1
                status = "unstable"
                message = watcher.finish() or first_bad(folder, float(deck.dt)) or halt_message(reached,
                                                                                               float(deck.dt))
                break
            runs += 1
            done += m
            if watcher.check():  # every row of this run read before anything goes on from its end state
                status, message = "unstable", watcher.finish()
                break
            if checkpoint_every and done % checkpoint_every == 0 and done < deck.steps:
                removed = lmp.extract_fix(deck.control_fix, 0, 0) if done <= deck.watch_from and deck.control_fix \
                    else 0.0
                _save_checkpoint(lmp, deck, Path(folder), {"step": done, "runs": runs, "removed": removed}, hashes)
                setup_needed = True
            if measure is not None and (runs == 1 or done == deck.steps):
                tm = time.perf_counter()
                if helper is not None:
                    helper.join()
                measured.append(measure(lmp, done))
                t_measure += time.perf_counter() - tm
        if status == "ok":
            lmp.commands_list(deck.final_output(done))
            bad = watcher.finish()  # the rows written after the last poll, the final one included
            if bad:
                status, message = "unstable", bad
            elif watcher.watch.unjudged():
                raise EngineError(watcher.watch.unjudged())
        if status == "unstable" and "non-finite" in message and deck.lepton:
            message = message.split(": the integration")[0] + ": " + LEPTON_HINT
        bar.update(done)
        bar.done()
    except EngineError:
        raise
    except Exception as err:  # the lammps module raises plain Exception with LAMMPS's message
        msg = _lammps_message(err)
        advice = blow_up_advice(msg)
        if advice is None:
            raise EngineError(f"LAMMPS: {msg}") from None
        status = "unstable"
        message = (f"LAMMPS stopped between steps {done} and {done + m}: {msg.split(' (src/')[0]}; "
                   f"{advice} (dt now {float(deck.dt):g})")
    finally:
        if watcher is not None:
            watcher.finish()
        if helper is not None:
            helper.join()  # never left running into the interpreter's exit
        if lmp is not None:
            lmp.close()
        os.chdir(old)
    # Verlet: one force evaluation per step plus one in the setup of each run command.
    return Execution(status, message, done + runs, time.perf_counter() - t0 - t_measure, measured or None)


@contextlib.contextmanager
def lammps_session(folder: Path):
    """A LAMMPS instance working in ``folder`` (no log, no screen); its errors become EngineError."""
    old = os.getcwd()
    os.chdir(folder)
    lmp = None
    try:
        lmp = lammps_class()(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
        yield lmp
    except EngineError:
        raise
    except Exception as err:  # the lammps module raises plain Exception with LAMMPS's message
        raise EngineError(f"LAMMPS: {_lammps_message(err)}") from None
    finally:
        if lmp is not None:
            lmp.close()
        os.chdir(old)


def time_steps(deck, folder: Path, steps: int, ranks: int = 1, install=None) -> float:
    """Seconds per ``fix nve`` step, without output, over ``steps`` steps after the setup.

    One rank: in-process, timing ``run steps pre no post no``.  Several ranks:
    ``mpiexec -np ranks lmp`` on a bare deck, the loop time read from LAMMPS's log.
    """
    deck.write(folder)
    if ranks == 1:
        with lammps_session(folder) as lmp:
            lmp.commands_list(deck.bare_setup())
            if install is not None:
                install(lmp)
            lmp.command("run 0")
            t0 = time.perf_counter()
            lmp.command(f"run {steps} pre no post no")
            return (time.perf_counter() - t0) / steps
    (folder / "bare.lmp").write_text("\n".join(deck.bare_setup() + [f"run {steps}"]) + "\n")
    cmd = [executable("mpiexec"), "-np", str(ranks), executable("lmp"), "-in", "bare.lmp", "-log", "bare.log",
           "-screen", "none", "-nocite"]
    proc = subprocess.run(cmd, cwd=folder, capture_output=True, text=True, stdin=subprocess.DEVNULL)
    log = (folder / "bare.log").read_text(errors="replace") if (folder / "bare.log").exists() else ""
    m = re.search(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps", log)
    if proc.returncode != 0 or m is None:
        errors = [ln for ln in (log + proc.stdout + proc.stderr).splitlines() if "ERROR" in ln]
        raise EngineError(f"LAMMPS under mpiexec -np {ranks} failed: {errors[0] if errors else 'no loop time in log'}")
    return float(m[1]) / int(m[3])


def _die_with_parent() -> None:
    """In the child before exec (Linux): SIGKILL it when the process that started it dies."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        pass


def stop_group(proc, grace: float = 3.0) -> None:
    """End a child started with start_new_session and every process of its group: SIGTERM, then SIGKILL."""
    if proc.poll() is not None:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(proc.pid, signal.SIGKILL)  # ranks left behind by a mpiexec that ended
        return
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, signal.SIGTERM)
    try:
        proc.wait(grace)
    except subprocess.TimeoutExpired:
        pass
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()


# LAMMPS's fix halt prints this line (src/fix_halt.cpp, FixHalt::end_of_step) on rank 0 when its condition is
# met, then ends the run through the timer (error soft): the run stops early without any error.
_HALT_LINE = re.compile(r"Fix halt condition for fix-id twv_halt met on step (\d+)")


def halt_step(folder: Path) -> int | None:
    """The step at which the deck's energy watch (fix halt twv_halt) stopped the run, from log.lammps (None: it
    did not)."""
    log = Path(folder) / "log.lammps"
    try:
        m = _HALT_LINE.search(log.read_text(errors="replace"))
    except OSError:
        return None
    return int(m[1]) if m else None


def halt_message(step: int, dt: float) -> str:
    return (f"LAMMPS's energy watch (fix halt) stopped the run at step {step}: the total energy changed beyond "
            f"its bound or became non-finite; try a smaller dt (now {dt:g})")


def first_bad(folder: Path, dt: float) -> str | None:
    """The message for the first row of the folder's thermo.csv that is non-finite or beyond the energy bound."""
    return first_bad_row(read_thermo(folder, whole_rows=True), dt)  # a row LAMMPS was writing when stopped


class _Rows:
    """The complete rows a running LAMMPS has appended to a csv file since the last call."""

    def __init__(self, path: Path):
        self.path, self.offset = path, 0

    def new(self) -> list[list[float]]:
        try:
            with open(self.path, "rb") as fh:
                fh.seek(self.offset)
                chunk = fh.read()
        except OSError:
            return []
        end = chunk.rfind(b"\n")
        if end < 0:
            return []
        self.offset += end + 1
        out = []
        for line in chunk[: end + 1].decode(errors="replace").splitlines():
            try:
                out.append([float(t) for t in line.split(",")])
            except ValueError:
                continue  # a header
        return out


class ThermoWatch:
    """Reads the rows a running LAMMPS appends to thermo.csv and judges each: non-finite energies always; the
    energy bound from ``watch_from`` on, against the energy at step ``watch_from`` exactly; before it, while a
    thermostat acts, the bound on E + the energy it removed, read from control.csv (``control``), against the
    first row.

    control.csv's rows are ``step,removed`` at the thermo cadence and, at the control's last step (the deck
    prints it when that phase's run ends, whatever the cadence) and at the last step of a run that ends under
    the control, ``step,removed,ke,pe,etotal``: the energy after the control is always measured at its last
    step, never at the first thermo row after it (which may come after a blow-up)."""

    def __init__(self, path: Path, dt: float, watch_from: int = 0, control: Path | None = None):
        self.rows, self.dt, self.watch_from = _Rows(path), float(dt), int(watch_from)
        self.control = _Rows(control) if control is not None else None
        self.ref = self.ref0 = None
        self.last_step = 0
        self.removed: dict[int, float] = {}
        self.pending: list[tuple[int, float]] = []  # thermostat-phase rows waiting for their control row
        self.after: list[tuple[int, float]] = []  # rows after the control waiting for the reference at its end

    def _reference(self, step: int, ke: float, pe: float, et: float) -> None:
        if step == self.watch_from and self.ref is None and math.isfinite(et):
            self.ref = (et, energy_scale(et, ke, pe))

    def poll(self) -> str | None:
        if self.control is not None:
            for r in self.control.new():
                if len(r) < 2:
                    continue
                step = int(r[0])
                self.removed[step] = r[1]
                if len(r) >= 5:
                    ke, pe, et = r[2], r[3], r[4]
                    if not math.isfinite(et):
                        return check_energy(step, et, et, 1.0, self.dt)
                    if step <= self.watch_from:
                        self.pending.append((step, et))
                    self._reference(step, ke, pe, et)
        for r in self.rows.new():
            if len(r) < 5:
                continue
            step, ke, pe, et = int(r[0]), r[2], r[3], r[4]
            if step < self.last_step:
                continue
            self.last_step = step
            if self.ref0 is None:
                self.ref0 = (et, energy_scale(et, ke, pe))
            if not math.isfinite(et):
                return check_energy(step, et, et, 1.0, self.dt)
            self._reference(step, ke, pe, et)
            if step > self.watch_from:
                self.after.append((step, et))
            elif self.control is not None:
                self.pending.append((step, et))
        if self.ref is not None:
            for step, et in self.after:
                bad = check_energy(step, et, *self.ref, self.dt)
                if bad:
                    return bad
            self.after = []
        still = []
        for step, et in self.pending:
            if step in self.removed and self.ref0 is not None:
                bad = check_energy(step, et + self.removed[step], *self.ref0, self.dt)
                if bad:
                    return bad + " (E plus the energy the kinetic-energy control removed)"
            else:
                still.append((step, et))
        self.pending = still
        return None

    def unjudged(self) -> str | None:
        """After the last poll: a message when rows after the control could not be judged because the energy at
        its last step was never recorded (a deck without that record), else None."""
        if self.after and self.ref is None:
            return (f"the energy at the end of the kinetic-energy control (step {self.watch_from}) was not "
                    "recorded, so the energy after it cannot be judged")
        return None


def run_mpiexec(deck, folder: Path, ranks: int, label: str, progress: bool = True) -> Execution:
    """``mpiexec -np ranks lmp -in in.lmp`` in ``folder``; progress from the rows of thermo.csv."""
    cmd = [executable("mpiexec"), "-np", str(ranks), executable("lmp"), "-in", "in.lmp",
           "-log", "log.lammps", "-nocite"]
    t0 = time.perf_counter()
    bar = Progress(label, deck.steps, progress)
    with open(folder / "lammps.out", "w") as out:
        # its own process group (signals to twoview's terminal do not reach it directly), killed with twoview:
        # on any exception here (Ctrl-C, SIGTERM) by stop_group, and if twoview is SIGKILLed by the
        # parent-death signal
        proc = subprocess.Popen(cmd, cwd=folder, stdout=out, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=True, preexec_fn=_die_with_parent)
        watch = ThermoWatch(folder / "thermo.csv", deck.dt, deck.watch_from,
                            folder / "control.csv" if deck.control_fix else None)
        bad = None
        try:
            while proc.poll() is None and bad is None:
                time.sleep(0.2)
                bad = watch.poll()
                bar.update(watch.last_step)
            bad = bad or watch.poll()
        finally:
            stop_group(proc)
    bar.done()
    if bad:
        return Execution("unstable", bad, watch.last_step + 1, time.perf_counter() - t0)
    halted = halt_step(folder)
    if halted is not None:  # fix halt (error soft) ended the run and LAMMPS went on to exit 0
        return Execution("unstable", halt_message(halted, float(deck.dt)), halted + 1, time.perf_counter() - t0)
    if proc.returncode != 0:
        text = (folder / "lammps.out").read_text(errors="replace")
        log = folder / "log.lammps"
        if log.is_file():
            text += "\n" + log.read_text(errors="replace")
        errors = [ln.strip() for ln in text.splitlines() if "ERROR" in ln]
        blown = next(((ln, blow_up_advice(ln)) for ln in errors if blow_up_advice(ln)), None)
        if blown is not None:  # the same LAMMPS errors as in-process, reported by any rank
            done = watch.last_step
            return Execution("unstable", f"LAMMPS under mpiexec -np {ranks} stopped after step {done}: "
                             f"{blown[0].split(' (src/')[0]}; {blown[1]} (dt now {float(deck.dt):g})",
                             done + 1, time.perf_counter() - t0)
        raise EngineError(f"LAMMPS under mpiexec -np {ranks} failed (exit {proc.returncode}): "
                          + (errors[0] if errors else text.strip().splitlines()[-1] if text.strip() else "no output"))
    if watch.unjudged():
        raise EngineError(watch.unjudged())
    return Execution("ok", "", deck.steps + 1, time.perf_counter() - t0)
