"""Classic fourth-order Runge-Kutta (Hoover 2007, section II) with LAMMPS as the force engine.

twoview integrates, LAMMPS evaluates the forces.  The deck's setup runs in-process without its time-integration
fix (no ``fix nve``); a ``fix external pf/callback`` calls :class:`RK4Stages` after every force evaluation
(post_force: the pair and bond forces are complete, the ghosts' contributions already summed back), and the
callback writes the positions of the next stage into LAMMPS's atoms.  One ``run 4N`` is then N RK4 steps:

* LAMMPS step 4n holds the state of RK4 step n, x_n (its force is k1 of step n + 1);
  steps 4n + 1, 4n + 2, 4n + 3 hold the stage positions x_n + dt/2 v_n, x_n + dt/2 V2 and x_n + dt V3.
* Between evaluations LAMMPS does what it does between two Verlet steps: it compares every displacement since
  the last neighbour build with half the skin (``neigh_modify every 1 delay 0 check yes``) and either
  forward-communicates the ghost positions or rebuilds the lists, folding atoms into the periodic box first.
  The driver keeps its state in LAMMPS's frame: where LAMMPS folded an atom by a box length, the driver shifts
  the atom's RK4 base position by the same length.
* The arithmetic is that of the reference engine's ``rk4_step`` (twoview.engines.reference.steppers), on the
  same (N, d) arrays in id order, so that with the same forces the two differ by the forces' rounding only.
* Gravity (``fix gravity``) and the mirror wall (``fix wall/lepton``) are forces of the positions: the deck
  defines their fixes before the driver's fix external, so that (post_force runs in definition order) the
  callback reads the total force; with ``fix_modify energy yes`` LAMMPS's pe holds their energies.
* The kinetic-energy control is the reference engine's: its ``control_kinetic`` rescales the driver's
  velocities at the end of every RK4 step up to ``until_step``, and the energy watch follows E - (the kinetic
  energy the control added) while it acts, E from then on; the deck's temp/rescale or temp/berendsen fix is
  left out.  The lateral release splits the run at its step, as the Verlet deck's run phases: LAMMPS's own
  ``displace_atoms`` and ``change_box``, then the positions of the reference's ``release_lateral`` written into
  LAMMPS; the next run's setup evaluates the forces in the open box, and RK4 goes on from there.

This costs one LAMMPS force evaluation and one Python call per stage: per evaluation about what a ``fix nve``
step costs at N = 4096 (0.9 of it, benchmarks/bench_lammps_rk4.py), while on a few particles the Python stage
(~20 us) dominates.  A ``run`` command per stage costs more where forces matter: ``run 1 pre no post no`` took
1.9 times as long at N = 4096 (each run sets up its outputs), and ``run 0 pre no post no`` computes no forces
at all.

Outputs are written by the driver in the run-directory format: thermo.csv (``step,time,ke,pe,etotal``; pe is
LAMMPS's, tallied on the evaluations of the rows: a ``fix print`` that prints nowhere asks LAMMPS for it) and
traj.dump (positions as LAMMPS holds them, like its ``dump custom``).  The energy watch is the Verlet path's
(twoview.monitor.check_energy on every row, against the first); non-finite positions at any stage stop the run
too.  Ctrl-C and SIGTERM are held during LAMMPS's run, stop it after the current evaluation, and are raised
again once LAMMPS has returned.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import numpy as np

from ...errors import EngineError
from ...monitor import Progress, check_energy, energy_scale
from ...rundir import format_thermo_row
from ...trajio import write_frame
from .execute import LEPTON_HINT, Execution, _lammps_message, blow_up_advice, c_stdout_silenced, lammps_session
from .loader import lammps_class
from ..reference.engine import control_kinetic, release_lateral
from ..reference.steppers import kinetic_energy

FIX_ID = "twv_rk4"
STAGES = 4  # force evaluations per RK4 step
# the deck's lines the driver leaves out: the time integration, the outputs, and the kinetic-energy control
# (applied by the driver to its own velocities, as the reference engine does)
DRIVER_DROPS = ("fix twv_nve ", "thermo", "compute twv_temp ", "compute_modify twv_temp ", "fix twv_kin ",
                "fix_modify twv_kin ", "fix twv_control ")


def driver_setup(deck, thermo_every: int | None) -> list[str]:
    """The deck's setup for the driver: no time integration, no LAMMPS outputs, the stages' callback fix, and
    (``thermo_every``: RK4 steps between thermo rows; None: no rows) the energy tallied where rows are due."""
    out = [ln for ln in deck.bare_setup() if not ln.startswith(DRIVER_DROPS)]
    out += [
        'print "twoview RK4 driver: no fix integrates; twoview moves the atoms between force evaluations. '
        'LAMMPS step 4n holds RK4 step n, steps 4n+1..4n+3 its stages."',
        f"fix {FIX_ID} all external pf/callback 1 1",
        "thermo_style custom step pe",
        "thermo_modify norm no",
        "thermo 0",
    ]
    if thermo_every:
        # fix print evaluates c_twv_pe on its steps, so LAMMPS tallies the energy there; it prints nowhere
        out.append(f'fix twv_rk4_energy all print {STAGES * int(thermo_every)} "$(c_twv_pe)" screen no')
    return out


class _HeldSignals:
    """SIGINT and SIGTERM recorded instead of raised while LAMMPS runs (an exception raised inside a ctypes
    callback would be printed and lost); :meth:`release` restores the handlers and raises the first one."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.caught: int | None = None
        self.old = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for sig in self.SIGNALS:
                if signal.getsignal(sig) not in (signal.SIG_IGN, None):  # an ignored signal stays ignored
                    self.old[sig] = signal.signal(sig, self._hold)
        return self

    def _hold(self, signum, frame):
        if self.caught is None:
            self.caught = signum

    def __exit__(self, *exc):
        for sig, handler in self.old.items():
            signal.signal(sig, handler)
        self.old = {}
        return False

    def release(self) -> None:
        """Raise the held signal through the handler that was in place (KeyboardInterrupt, twoview's SIGTERM)."""
        sig, self.caught = self.caught, None
        if sig is None:
            return
        handler = signal.getsignal(sig)
        if callable(handler):
            handler(sig, None)
        elif handler == signal.SIG_DFL:
            os.kill(os.getpid(), sig)


class _LostAtoms(Exception):
    """Fewer atoms local than the scene has, on the driver's one rank: LAMMPS lost them (args: how many)."""


class RK4Stages:
    """The callback of fix external: one RK4 stage per call (see the module docstring).

    ``scene`` gives the masses, ids, types, box and outputs; ``th`` and ``dump`` are the open output files
    (None: no outputs, for timing); ``bar`` a Progress."""

    def __init__(self, lmp, scene, deck, th=None, dump=None, bar=None, held: _HeldSignals | None = None):
        p = scene.particles
        self.lmp, self.th, self.dump, self.bar, self.held = lmp, th, dump, bar, held
        self.d = scene.dimension
        self.dt, self.steps = float(scene.run.dt), int(scene.run.steps)
        self.t_every, self.d_every = scene.outputs.thermo_every, scene.outputs.dump_every
        self.inv_m = 1.0 / p.masses[:, None]
        self.masses, self.ids, self.types = p.masses, p.ids, p.types
        self.lo3, self.hi3, self.per3 = scene.box.embedded()
        lengths = (self.hi3 - self.lo3)[: self.d]
        self.period = np.where(np.array(self.per3[: self.d]), lengths, 0.0)
        self.pe_offset, self.lepton = float(deck.pe_offset), bool(deck.lepton)
        self.v = np.array(p.velocities, dtype=float)
        self.ke = kinetic_energy(self.v, self.masses)  # as the reference engine has it (after any control)
        self.box = scene.box
        self.kin, self.release = scene.control("kinetic_control"), scene.control("lateral_release")
        self.work = 0.0  # the kinetic energy the control has added: E - work is conserved while it acts
        self.phase_end = None  # the RK4 step at which the current run command ends (None: at self.steps)
        self.at_boundary = False  # the run ended at phase_end; the next run's setup call continues from it
        self.x = None  # the RK4 base positions x_n, in LAMMPS's frame (set from LAMMPS at the first call)
        self.tag = self.loc = None
        self.written = None  # the positions last written into LAMMPS, (N, d), id order
        self.pending = None  # stage positions made at the setup call, written by write_pending()
        self.k = []  # (x-rate, acceleration) of the stages of the current step
        self.vs = None  # the velocity of the next stage (V2, V3, V4)
        self.done = 0  # RK4 steps completed
        self.e_ref = None  # (E0, scale) of the energy watch
        self.status, self.message, self.failure = "ok", "", None
        self.stopped = False

    # --- LAMMPS's atom order ------------------------------------------------------------------------------
    def _order(self, tag, nlocal: int) -> None:
        tag = np.asarray(tag[:nlocal]).ravel().astype(np.int64)
        if self.tag is not None and np.array_equal(tag, self.tag):
            return
        if nlocal < len(self.ids) and self.tag is not None and self.th is not None:
            raise _LostAtoms(len(self.ids) - nlocal)
        if nlocal != len(self.ids):
            raise EngineError(f"LAMMPS holds {nlocal} atoms, the scene {len(self.ids)}: the RK4 driver runs on "
                              "one rank with every atom local")
        where = np.full(int(max(tag.max(), self.ids.max())) + 1, -1)
        where[tag] = np.arange(nlocal)
        self.tag, self.loc = tag, where[self.ids]
        if np.any(self.loc < 0):
            raise EngineError("LAMMPS's atom ids are not the scene's")

    # --- the callback ---------------------------------------------------------------------------------------
    def __call__(self, caller, ntimestep, nlocal, tag, x, fext):
        if self.stopped:
            return
        try:
            self._stage(int(ntimestep), int(nlocal), tag, x)
        except _LostAtoms as lost:  # LAMMPS dropped atoms that left a non-periodic box (one rank: all are local)
            self._unstable(int(ntimestep) // STAGES + 1,
                           f"LAMMPS lost {lost.args[0]} of {len(self.ids)} atoms during RK4 step "
                           f"{int(ntimestep) // STAGES + 1}: they left the box; try a smaller dt (now {self.dt:g})")
        except Exception as err:  # noqa: BLE001 - a failure here must reach the run's status, not ctypes
            self.failure = f"LAMMPS step {ntimestep}: {type(err).__name__}: {err}"
            self._stop()
        if self.held is not None and self.held.caught is not None:
            self._stop()

    def _stop(self) -> None:
        self.stopped = True
        self.lmp.force_timeout()  # LAMMPS ends the run before its next force evaluation

    def _stage(self, ntimestep: int, nlocal: int, tag, x) -> None:
        self._order(tag, nlocal)
        d, loc = self.d, self.loc
        at = np.array(x[loc, :d], dtype=float)  # where LAMMPS evaluated the forces, id order
        if self.x is None:
            self.x = at.copy()
        elif not np.array_equal(at, self.written):
            # LAMMPS folded atoms into the periodic box at a neighbour rebuild: the base follows
            shift = at - self.written
            self.x += np.where(self.period > 0, self.period * np.round(shift / np.where(self.period > 0,
                                                                                          self.period, 1.0)), 0.0)
        f = np.array(self.lmp.numpy.extract_atom("f")[loc, :d], dtype=float)
        stage = ntimestep % STAGES
        n = ntimestep // STAGES
        a = f * self.inv_m
        dt, half = self.dt, 0.5 * self.dt
        if stage == 0:
            self.done = n
            if n == self.phase_end and n < self.steps and not self.at_boundary:
                self.at_boundary = True  # the next run's setup evaluates the forces here again (after a release)
                self._watch(n, float(self.lmp.extract_compute("twv_pe", 0, 0)) + self.pe_offset)
                return
            if self.at_boundary:
                self.at_boundary = False
                self._new_reference(n)
            self._outputs(n)
            if n >= self.steps or self.stopped:
                return
            self.k = [(self.v, a)]
            nxt = self.x + half * self.v
            self.vs = self.v + half * a  # the stage's velocity, V2
        elif stage in (1, 2):
            vs = self.vs
            self.k.append((vs, a))
            c = half if stage == 1 else dt
            nxt = self.x + c * vs
            self.vs = self.v + c * a  # V3 (then V4)
        else:
            self.k.append((self.vs, a))
            (x1, a1), (x2, a2), (x3, a3), (x4, a4) = self.k
            sixth = dt / 6.0
            nxt = self.x + sixth * (x1 + 2.0 * (x2 + x3) + x4)
            v_new = self.v + sixth * (a1 + 2.0 * (a2 + a3) + a4)
            if np.all(np.isfinite(v_new)) and np.all(np.isfinite(nxt)):
                self.x, self.v = nxt, v_new
                self._control(n + 1)
            else:
                nxt = np.full_like(nxt, np.nan)
        if not np.all(np.isfinite(nxt)):
            self._unstable(n + 1, f"non-finite positions at RK4 step {n + 1} (stage {stage + 1} of 4): the "
                                  f"integration is unstable; try a smaller dt (now {self.dt:g})")
            return
        if ntimestep == 0:
            self.pending = nxt  # written after the setup's measurements (write_pending)
        else:
            self._write(x, nxt)

    def _write(self, x, nxt) -> None:
        x[self.loc, : self.d] = nxt
        self.written = nxt

    def write_pending(self) -> None:
        """Write the stage positions made at the setup call into LAMMPS (between its run commands)."""
        if self.pending is not None:
            nlocal = int(self.lmp.extract_global("nlocal"))
            self._write(self.lmp.numpy.extract_atom("x")[:nlocal], self.pending)
            self.pending = None

    # --- the kinetic-energy control and the lateral release, as the reference engine's time loop -----------
    def _control(self, n: int) -> None:
        """End of RK4 step n: the velocities rescaled by the reference's control_kinetic while the control acts."""
        self.ke = kinetic_energy(self.v, self.masses)
        if self.kin is not None and n <= self.kin.until_step:
            ke_before = self.ke
            self.v, self.ke = control_kinetic(self.v, self.ke, self.kin, len(self.ids), self.dt)
            self.work += self.ke - ke_before

    def release_box(self, x) -> None:
        """The lateral release after RK4 step ``release.at_step``: the positions folded into the periodic cell as
        the reference's release_lateral folds them, written into LAMMPS (whose box is now open in x)."""
        self.x, self.box = release_lateral(self.x, self.box)
        self.lo3, self.hi3, self.per3 = self.box.embedded()
        lengths = (self.hi3 - self.lo3)[: self.d]
        self.period = np.where(np.array(self.per3[: self.d]), lengths, 0.0)
        self._write(x, self.x)

    def _new_reference(self, n: int) -> None:
        """The energy watch's new reference after a phase boundary (the forces were evaluated again)."""
        if self.th is None:
            return
        pe = float(self.lmp.extract_compute("twv_pe", 0, 0)) + self.pe_offset
        ke = self.ke
        if self.release is not None and n == self.release.at_step:
            self.e_ref = (ke + pe - self.work, energy_scale(ke + pe, ke, pe))  # less the released interactions
        if self.kin is not None and n == self.kin.until_step:
            self.e_ref = (ke + pe, energy_scale(ke + pe, ke, pe))  # the energy is conserved from here on
            self.work = 0.0

    # --- outputs and the energy watch --------------------------------------------------------------------
    def _watch(self, n: int, pe: float, row_written: bool = False) -> None:
        if self.th is None:
            return
        ke = self.ke
        if self.e_ref is None:
            self.e_ref = (ke + pe, energy_scale(ke + pe, ke, pe))
        bad = check_energy(n, ke + pe - self.work, *self.e_ref, self.dt)
        if bad:
            if "non-finite" in bad and self.lepton:
                bad = bad.split(": the integration")[0] + ": " + LEPTON_HINT
            self._unstable(n, bad, row_written=row_written)

    def _outputs(self, n: int) -> None:
        if self.th is None:
            return
        last = n == self.steps
        if n % self.t_every == 0 or last:
            pe = float(self.lmp.extract_compute("twv_pe", 0, 0)) + self.pe_offset
            self.th.write(format_thermo_row(n, n * self.dt, self.ke, pe))
            self._watch(n, pe, row_written=True)
        if n % self.d_every == 0 or last or self.status != "ok":  # and the frame of a bad row
            self._frame(n)
        if self.bar is not None and (n % 16 == 0 or last):
            self.bar.update(n)

    def _frame(self, n: int) -> None:
        write_frame(self.dump, n, self.lo3, self.hi3, self.per3, self.ids, self.types, self.x, self.v,
                    shrink_open=True)  # open axes shrink-wrapped, as the deck's boundary s dumps them

    def _unstable(self, n: int, message: str, row_written: bool = False) -> None:
        if self.status == "ok":
            self.status, self.message = "unstable", message
            if self.th is not None and not row_written and n > self.done:
                self.th.write(format_thermo_row(n, n * self.dt, self.ke, float("nan")))
        self._stop()


def _lammps(log: bool):
    return lammps_class()(cmdargs=["-log", "log.lammps" if log else "none", "-screen", "none", "-nocite"])


def run_rk4(deck, scene, folder: Path, label: str, progress: bool = True, measure=None) -> Execution:
    """Run ``scene`` with classic RK4 on LAMMPS forces in ``folder`` (where the deck is written): thermo.csv,
    traj.dump and log.lammps.  ``measure(lmp, step) -> dict``, if given, is called at step 0 and at the end
    (its time is not counted in wall_seconds)."""
    folder = Path(folder)
    old = os.getcwd()
    os.chdir(folder)
    t0 = time.perf_counter()
    t_measure, measured = 0.0, []
    lmp = stages = None
    held = _HeldSignals()
    steps = int(scene.run.steps)
    bar = Progress(label, steps, progress)
    try:
        with open("thermo.csv", "w") as th, open("traj.dump", "w") as dump:
            th.write("step,time,ke,pe,etotal\n")
            try:
                lmp = _lammps(log=True)
                with c_stdout_silenced():
                    lmp.commands_list(driver_setup(deck, scene.outputs.thermo_every))
                stages = RK4Stages(lmp, scene, deck, th, dump, bar, held)
                lmp.set_fix_external_callback(FIX_ID, stages, None)
                with held:
                    lmp.command("run 0")
                held.release()
                if measure is not None and stages.status == "ok" and stages.failure is None:
                    tm = time.perf_counter()
                    measured.append(measure(lmp, 0))
                    t_measure += time.perf_counter() - tm
                if steps and stages.status == "ok" and stages.failure is None:
                    stages.write_pending()
                    _run_phases(lmp, deck, stages, held)
                status, message = stages.status, stages.message
                if stages.failure is not None:
                    raise EngineError(f"the RK4 driver's callback failed at {stages.failure}")
                if status == "ok" and stages.done < steps:
                    status, message = "interrupted", f"LAMMPS stopped the run after RK4 step {stages.done} of {steps}"
                if status == "ok" and measure is not None:
                    tm = time.perf_counter()
                    measured.append(measure(lmp, steps))
                    t_measure += time.perf_counter() - tm
                bar.update(stages.done)
            except (EngineError, KeyboardInterrupt):
                raise
            except Exception as err:  # the lammps module raises plain Exception with LAMMPS's message
                msg = _lammps_message(err)
                advice = blow_up_advice(msg)
                if advice is None:
                    raise EngineError(f"LAMMPS: {msg}") from None
                done = stages.done if stages is not None else 0
                status = "unstable"
                message = (f"LAMMPS stopped during RK4 step {done + 1}: {msg.split(' (src/')[0]}; {advice} "
                           f"(dt now {float(scene.run.dt):g})")
    finally:
        bar.done()
        if lmp is not None:
            lmp.close()  # writes LAMMPS's closing "Total wall time" line into log.lammps
        os.chdir(old)
    done = stages.done if stages is not None else 0
    return Execution(status, message, STAGES * done + 1, time.perf_counter() - t0 - t_measure, measured or None)


def _run_phases(lmp, deck, stages: RK4Stages, held: _HeldSignals) -> None:
    """The deck's run phases as run commands of 4 steps per RK4 step; between them the driver's own release (the
    deck's commands without its kinetic-energy fixes, which the driver replaces)."""
    begin = 0
    for k, (n, pre) in enumerate(deck.run_phases()):
        if k:
            if stages.done != begin or stages.status != "ok" or stages.failure is not None or stages.stopped:
                return
            with c_stdout_silenced():
                lmp.commands_list([c for c in pre if not c.startswith(("unfix twv_kin", "unfix twv_control",
                                                                          "print "))])
            if stages.release is not None and begin == stages.release.at_step:
                nlocal = int(lmp.extract_global("nlocal"))
                stages._order(lmp.numpy.extract_atom("id")[:nlocal], nlocal)
                stages.release_box(lmp.numpy.extract_atom("x")[:nlocal])
        begin += n
        stages.phase_end = begin
        with held:
            lmp.command(f"run {STAGES * n} pre {'yes' if k else 'no'} post no")
        held.release()


def rk4_seconds_per_step(deck, scene, folder: Path, steps: int) -> float:
    """Seconds per RK4 step (four LAMMPS force evaluations and the driver's arithmetic) without outputs, over
    ``steps`` steps after the setup."""
    folder = Path(folder)
    deck.write(folder)
    with lammps_session(folder) as lmp:
        lmp.commands_list(driver_setup(deck, None))
        stages = RK4Stages(lmp, scene, deck)
        stages.steps = steps
        lmp.set_fix_external_callback(FIX_ID, stages, None)
        lmp.command("run 0")
        stages.write_pending()
        t0 = time.perf_counter()
        lmp.command(f"run {STAGES * steps} pre no post no")
        wall = time.perf_counter() - t0
        if stages.failure is not None or stages.done < steps:
            raise EngineError(f"the RK4 driver stopped at step {stages.done} of {steps}: "
                              f"{stages.failure or stages.message}")
        return wall / steps
