"""The NumPy reference engine: one time loop over the state, the scene's rate function, RK4 or Verlet.

Molecular dynamics and smooth particles share the loop: the state is
(x, v) or (x, v, rho, e), the rates come from the scene's terms
(twoview.engines.reference.system), the steppers are generic.  thermo.csv's
``pe`` column is the potential energy plus, for smooth particles, the internal
energy sum m e; traj.dump carries ``rho`` and ``e`` for smooth particles.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ...checkpoint_record import PrefixHashes
from ...monitor import Progress, check_energy, energy_scale
from ...errors import EngineError
from ...physics.kernels import check_kernel
from ...physics.spam import EOS, HEAT_FLUX
from ...rundir import format_thermo_row
from ...scene.model import Box
from ...space import wrap
from ...trajio import write_frame
from ..base import Engine, RunResult
from . import checkpoint
from .solid import solid_reasons, solid_step_cost, solid_time_loop
from .steppers import STEPPERS, kinetic_energy
from .system import System
from .terms import TERMS, SpamStateError, State

SMOOTH_NOTE = "pe is the internal energy sum m e (smooth particles)"


def control_kinetic(v, ke: float, kin, n: int, dt: float):
    """Rescale velocities towards K = N kT (2D, two degrees of freedom a particle, none removed)."""
    target = n * kin.kT
    if ke <= 0:
        return v, ke
    if kin.mode == "rescale":
        lam = np.sqrt(target / ke)
    else:  # Berendsen, as LAMMPS fix temp/berendsen: lambda^2 = 1 + (dt/tau)(T0/T - 1)
        lam = np.sqrt(1.0 + dt / kin.tau * (target / ke - 1.0))
    v = v * lam
    return v, ke * lam * lam


def release_lateral(x, box):
    """Fold x into the periodic cell, then make x open: the column keeps its shape and can spread."""
    x = x.copy()
    lo, length = box.lo[0], box.lengths[0]
    fold = lo + np.mod(x[:, 0] - lo, length)
    # as LAMMPS's Domain::remap: a coordinate that rounds onto the upper edge goes to the lower one
    fold = np.where(fold >= lo + length, np.maximum(fold - length, lo), fold)
    x[:, 0] = fold
    return x, Box(lo=box.lo, hi=box.hi, periodic=(False, *box.periodic[1:]))


def _initial_state(scene) -> State:
    p = scene.particles
    sph = next((o for o in scene.interactions if o.kind == "spam"), None)
    rho = p.density.copy() if sph is not None and sph.density == "continuity" else None
    e = p.energy.copy() if sph is not None else None
    return State(p.positions.copy(), p.velocities.copy(), rho, e)


class ReferenceEngine(Engine):
    name = "reference"
    max_ranks = 1

    def unsupported(self, scene) -> list[str]:
        if any(o.kind == "tlsph" for o in scene.interactions):
            return solid_reasons(scene)
        reasons = []
        missing = sorted({k for k in scene.kinds() if k not in TERMS and k not in ("kinetic_control",
                                                                                   "lateral_release")})
        if missing:
            reasons.append("no implementation of: " + ", ".join(missing))
        if scene.run.integrator not in STEPPERS:
            reasons.append(f"no integrator {scene.run.integrator!r}; accepted: {', '.join(STEPPERS)}")
        sph = [o for o in scene.interactions if o.kind == "spam"]
        if sph:
            s = sph[0]
            others = [k for k in scene.kinds() if k not in ("spam", "frozen_axes", "gravity", "mirror_wall",
                                                            "kinetic_control", "lateral_release")]
            if others:
                reasons.append("smooth particles are not combined with: " + ", ".join(others))
            p = scene.particles
            if p.energy is None or (s.density == "continuity" and p.density is None):
                reasons.append("smooth particles need an initial internal energy (and density, for the "
                               "continuity equation)")
            if s.surface_tension and s.kernel != "lucy":
                reasons.append("the surface energy kappa |grad rho|^2 is written for Lucy's weight (kernel = \"lucy\")")
            if s.xsph and scene.run.integrator != "rk4":
                reasons.append("Monaghan's trick (xsph) moves particles with a smoothed velocity: use integrator rk4")
            for kind in {s.kernel, s.density_kernel}:
                bad = check_kernel(kind, scene.dimension)
                if bad:
                    reasons.append(bad)
            if s.eos not in EOS:
                reasons.append(f"no equation of state {s.eos!r}; accepted: {', '.join(EOS)}")
            if s.heat_flux not in HEAT_FLUX:
                reasons.append(f"no heat flux {s.heat_flux!r}; accepted: {', '.join(HEAT_FLUX)}")
            elif s.heat_flux == "hoover" and not s.heat_capacity > 0:
                reasons.append(f"Hoover's heat flux needs a positive heat capacity (T = e/c), not {s.heat_capacity!r}")
        return reasons

    checkpoints = True

    def checkpoint_problem(self, scene, ranks: int = 1) -> str | None:
        if any(o.kind == "tlsph" for o in scene.interactions):
            return "checkpoints are not available for smooth-particle solids (their state is more than x, v)"
        return None

    def run(self, scene, folder: Path, ranks: int = 1, progress: bool = True, checkpoint_every: int = 0,
            resume: bool = False) -> RunResult:
        self.check(scene)
        if any(o.kind == "tlsph" for o in scene.interactions):
            if checkpoint_every or resume:
                raise EngineError("checkpoints are not available for smooth-particle solids")
            return solid_time_loop(scene, Path(folder), progress)
        return _time_loop(scene, Path(folder), progress, checkpoint_every, resume)

    def step_cost(self, scene, folder: Path, steps: int, ranks: int = 1) -> dict:
        """Seconds per step and per rate evaluation of the scene's integrator, without output."""
        self.check(scene)
        if any(o.kind == "tlsph" for o in scene.interactions):
            return solid_step_cost(scene, steps)
        system = System(scene)
        step = STEPPERS[scene.run.integrator]
        factor = _mass_factor(scene)
        s = _initial_state(scene)
        r = system.rates(s)
        evals0 = system.evaluations
        t0 = time.perf_counter()
        for _ in range(steps):
            s, r = step(s, r, scene.run.dt, system, factor)
        wall = time.perf_counter() - t0
        return {"seconds_per_step": wall / steps,
                "seconds_per_force_evaluation": wall / (system.evaluations - evals0)}


def _mass_factor(scene) -> np.ndarray:
    """What the stepper multiplies forces by: 1/m for RK4, (dt/2)/m for Verlet (LAMMPS's dtfm), (N, 1)."""
    m = scene.particles.masses[:, None]
    return 1.0 / m if scene.run.integrator == "rk4" else (0.5 * scene.run.dt) / m


def _time_loop(scene, stage: Path, progress: bool, checkpoint_every: int = 0, resume: bool = False) -> RunResult:
    p = scene.particles
    system = System(scene)
    step_fn = STEPPERS[scene.run.integrator]
    rk4 = scene.run.integrator == "rk4"
    factor = _mass_factor(scene)
    dt, steps = scene.run.dt, scene.run.steps
    t_every, d_every = scene.outputs.thermo_every, scene.outputs.dump_every
    lo3, hi3, per3 = scene.box.embedded()
    box = scene.box
    m = p.masses
    kin, release = scene.control("kinetic_control"), scene.control("lateral_release")

    def potential(s, r) -> float:
        """thermo's pe: the potential energy plus, for smooth particles, the internal energy sum m e."""
        return r.pe + float(np.sum(m * s.e)) if s.e is not None else r.pe

    t0 = time.perf_counter()
    status, message, step, first = "ok", "", 0, 1
    label = f"reference/{scene.run.integrator} {scene.name}" + (" (SPAM)" if system.smooth else "")
    bar = Progress(label, steps, progress)
    if resume:
        c = checkpoint.load(stage)
        first, s, r, w = c.step + 1, c.state, c.rates, c.watch
        e0, scale, work = w["e0"], w["scale"], w["work"]
        for name, size in (("thermo.csv", w["thermo_bytes"]), ("traj.dump", w["dump_bytes"])):
            with open(stage / name, "r+b") as fh:  # what was written after the checkpoint goes
                fh.truncate(int(size))
        if w["released"]:
            box = Box(lo=box.lo, hi=box.hi, periodic=(False, *box.periodic[1:]))
            lo3, hi3, per3 = box.embedded()
            system = System(scene, box)
        system.evaluations = int(w["evaluations"])
        for k, t in enumerate(system.terms):
            if hasattr(t, "calls"):
                t.calls, t.isolated_max = 1, int(w["isolated_max"])  # past the first call's checks
            if k in c.lists:
                checkpoint.restore_list(t.list, c.lists[k])
    hashes = PrefixHashes()  # of the outputs up to each checkpoint, fed with what was written since the last
    with open(stage / "thermo.csv", "a" if resume else "w") as th, \
            open(stage / "traj.dump", "a" if resume else "w") as dump:
        if not resume:
            th.write("step,time,ke,pe,etotal\n")

        def emit(step, s, ke, pe, force_out=False):
            last = step == steps
            if step % t_every == 0 or last or force_out:
                th.write(format_thermo_row(step, step * dt, ke, pe))
            if step % d_every == 0 or last or force_out:
                extra = {"rho": s.rho, "e": s.e} if system.smooth else None
                write_frame(dump, step, lo3, hi3, per3, p.ids, p.types, wrap(s.x, box.lo, box.lengths, box.periodic),
                            s.v, extra, shrink_open=True)  # open axes as LAMMPS's boundary s states them

        def save(step, s, r):
            th.flush()
            dump.flush()
            watch = {"e0": e0, "scale": scale, "work": work, "evaluations": system.evaluations,
                     "released": float(box.periodic != scene.box.periodic), "isolated_max": system.isolated_max,
                     "thermo_bytes": th.tell(), "dump_bytes": dump.tell()}
            lists = {k: checkpoint.list_state(t.list) for k, t in enumerate(system.terms) if hasattr(t, "list")}
            checkpoint.Checkpoint(step, s, r, watch, {k: v for k, v in lists.items() if v is not None}).save(
                stage, hashes)

        try:
            if not resume:
                s = _initial_state(scene)
                r = system.rates(s)
                if r.rho is not None:
                    s.rho = r.rho
                ke, pe = kinetic_energy(s.v, m), potential(s, r)
                emit(0, s, ke, pe)
                e0, scale = ke + pe, energy_scale(ke + pe, ke, pe)
                work = 0.0  # the kinetic energy the control has added: E - work is conserved while it acts
            for step in range(first, steps + 1):
                s, r = step_fn(s, r, dt, system, factor)
                ke = kinetic_energy(s.v, m)
                if kin is not None and step <= kin.until_step:  # end of step, as fix temp/rescale, temp/berendsen
                    ke_before = ke
                    s.v, ke = control_kinetic(s.v, ke, kin, p.n, dt)
                    work += ke - ke_before
                    if rk4 and system.velocity_dependent:
                        r = system.rates(s)
                pe = potential(s, r)
                bad = check_energy(step, ke + pe - work, e0, scale, dt)  # the step, before any release
                if release is not None and step == release.at_step < steps and not bad:  # as the deck's phases
                    s.x, box = release_lateral(s.x, box)
                    lo3, hi3, per3 = box.embedded()  # the dump header says x is open from here on
                    evaluations = system.evaluations
                    system = System(scene, box)
                    r = system.rates(s)
                    system.evaluations = evaluations  # the same positions: not a new evaluation of the dynamics
                    pe = potential(s, r)  # less the interactions across the released boundary
                    e0, scale = ke + pe - work, energy_scale(ke + pe, ke, pe)
                if kin is not None and step == kin.until_step:
                    e0, scale = ke + pe, energy_scale(ke + pe, ke, pe)  # the energy is conserved from here on
                    work = 0.0
                if bad or not np.all(np.isfinite(s.x)):
                    status = "unstable"
                    message = bad or f"non-finite positions at step {step}; try a smaller dt (now {dt:g})"
                    emit(step, s, ke, pe, force_out=True)
                    break
                emit(step, s, ke, pe)
                if checkpoint_every and step % checkpoint_every == 0 and step < steps:
                    save(step, s, r)
                if step % 16 == 0:
                    bar.update(step)
        except SpamStateError as err:
            status, message = "unstable", f"at step {step}: {err}; try a smaller dt or more particles"
            emit(step, s, kinetic_energy(s.v, m), float(np.sum(m * s.e)) if s.e is not None else 0.0, force_out=True)
        bar.update(steps if status == "ok" else step)
        bar.done()
    extra = {"energy_note": SMOOTH_NOTE, "isolated_particles_max": system.isolated_max} if system.smooth else {}
    extra["pair_kernels"] = system.kernels
    return RunResult(status, message, time.perf_counter() - t0, system.evaluations, extra=extra)
