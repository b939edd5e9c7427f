"""Run a scene with the NumPy reference engine into a run directory."""

from __future__ import annotations

import time

import numpy as np

from ...errors import EngineUnavailable, InputError
from ...monitor import Progress, check_energy, energy_scale
from ...rundir import format_thermo_row, staged
from ...trajio import write_frame
from ..common import finish_run
from .forces import ForceFunction
from .steppers import STEPPERS, kinetic_energy


def wrap(x: np.ndarray, lo, lengths, periodic) -> np.ndarray:
    """Positions folded into the box on periodic axes (for output only)."""
    x = x.copy()
    for k, p in enumerate(periodic):
        if p:
            x[:, k] = lo[k] + np.mod(x[:, k] - lo[k], lengths[k])
    return x


def time_steps(scene, steps: int) -> tuple[float, float]:
    """(seconds per step, seconds per force evaluation) of the scene's integrator, without output."""
    force = ForceFunction(scene)
    step_fn = STEPPERS[scene.run.integrator]
    inv_m = (1.0 / scene.particles.masses)[:, None]
    x, v = scene.particles.positions.copy(), scene.particles.velocities.copy()
    f, _ = force(x)
    evals0 = force.evaluations
    t0 = time.perf_counter()
    for _ in range(steps):
        x, v, f, _ = step_fn(x, v, f, scene.run.dt, inv_m, force)
    wall = time.perf_counter() - t0
    return wall / steps, wall / (force.evaluations - evals0)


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
    from ...scene.model import Box

    x = x.copy()
    x[:, 0] = box.lo[0] + np.mod(x[:, 0] - box.lo[0], box.lengths[0])
    return x, Box(lo=box.lo, hi=box.hi, periodic=(False, *box.periodic[1:]))


def run(scene, out_dir, progress: bool = True) -> dict:
    if any(o.kind == "spam" for o in scene.interactions):
        return run_spam(scene, out_dir, progress)
    force = ForceFunction(scene)
    step_fn = STEPPERS[scene.run.integrator]
    p = scene.particles
    dt, steps = scene.run.dt, scene.run.steps
    t_every, d_every = scene.outputs.thermo_every, scene.outputs.dump_every
    inv_m = (1.0 / p.masses)[:, None]
    lo3, hi3, per3 = scene.box.embedded()
    lo, lengths, periodic = np.asarray(scene.box.lo), scene.box.lengths, scene.box.periodic

    with staged(out_dir) as stage:
        t0 = time.perf_counter()
        x, v = p.positions.copy(), p.velocities.copy()
        f, pe = force(x)
        ke = kinetic_energy(v, p.masses)
        e0, scale = ke + pe, energy_scale(ke + pe, ke, pe)
        status, message = "ok", ""
        bar = Progress(f"reference/{scene.run.integrator} {scene.name}", steps, progress)
        with open(stage / "thermo.csv", "w") as th, open(stage / "traj.dump", "w") as dump:
            th.write("step,time,ke,pe,etotal\n")

            def emit(step, x, v, ke, pe, force_out=False):
                last = step == steps
                if step % t_every == 0 or last or force_out:
                    th.write(format_thermo_row(step, step * dt, ke, pe))
                if step % d_every == 0 or last or force_out:
                    write_frame(dump, step, lo3, hi3, per3, p.ids, p.types, wrap(x, lo, lengths, periodic), v)

            emit(0, x, v, ke, pe)
            kin, release = scene.control("kinetic_control"), scene.control("lateral_release")
            for step in range(1, steps + 1):
                x, v, f, pe = step_fn(x, v, f, dt, inv_m, force)
                ke = kinetic_energy(v, p.masses)
                controlled = kin is not None and step <= kin.until_step
                if controlled:  # end of step, as LAMMPS's fix temp/rescale and temp/berendsen
                    v, ke = control_kinetic(v, ke, kin, p.n, dt)
                if release is not None and step == release.at_step:
                    x, box = release_lateral(x, scene.box)
                    lo, lengths, periodic = np.asarray(box.lo), box.lengths, box.periodic
                    force_evals = force.evaluations
                    force = ForceFunction(scene, box)
                    force.evaluations = force_evals
                    f, pe = force(x)
                    force.evaluations -= 1  # the same positions: not a new evaluation of the dynamics
                bad = None if (kin is not None and step <= kin.until_step) else check_energy(
                    step, ke + pe, e0, scale, dt)
                if bad is None and not np.isfinite(ke + pe):
                    bad = f"the total energy became non-finite at step {step}; try a smaller dt (now {dt:g})"
                if kin is not None and step == kin.until_step:
                    e0, scale = ke + pe, energy_scale(ke + pe, ke, pe)  # the energy is conserved from here on
                if bad or not np.all(np.isfinite(x)):
                    status = "unstable"
                    message = bad or f"non-finite positions at step {step}; try a smaller dt (now {dt:g})"
                    emit(step, x, v, ke, pe, force_out=True)
                    break
                emit(step, x, v, ke, pe)
                if step % 64 == 0:
                    bar.update(step)
            bar.update(steps if status == "ok" else step)
            bar.done()
        wall = time.perf_counter() - t0
        summary = finish_run(scene, stage, engine="reference", wall_seconds=wall,
                             force_evaluations=force.evaluations, status=status, message=message)
    return summary


def run_spam(scene, out_dir, progress: bool = True) -> dict:
    """Smooth particles: state {x, v, rho, e}; thermo's pe column is the internal energy sum m e."""
    from .spam import SpamRates, SpamStateError, rk4_step, sph_verlet_step

    sph = next(o for o in scene.interactions if o.kind == "spam")
    others = [o.kind for o in (*scene.interactions, *scene.fields, *scene.walls) if o.kind != "spam"]
    if others:
        raise EngineUnavailable(f"the reference engine does not combine smooth particles with: {', '.join(others)}")
    p = scene.particles
    if p.energy is None or (sph.density == "continuity" and p.density is None):
        raise InputError("smooth particles need an initial internal energy (and density, for the continuity equation)")
    if sph.xsph and scene.run.integrator != "rk4":
        raise InputError("Monaghan's trick (xsph) moves particles with a smoothed velocity: use integrator rk4")
    rates = SpamRates(sph, scene.box, p.masses)
    continuity = sph.density == "continuity"
    dt, steps = scene.run.dt, scene.run.steps
    t_every, d_every = scene.outputs.thermo_every, scene.outputs.dump_every
    lo3, hi3, per3 = scene.box.embedded()
    lo, lengths, periodic = np.asarray(scene.box.lo), scene.box.lengths, scene.box.periodic
    m = p.masses
    with staged(out_dir) as stage:
        t0 = time.perf_counter()
        x, v, e = p.positions.copy(), p.velocities.copy(), p.energy.copy()
        rho = p.density.copy() if continuity else rates.summation_density(x)
        status, message = "ok", ""
        bar = Progress(f"reference/{scene.run.integrator} {scene.name} (SPAM)", steps, progress)
        with open(stage / "thermo.csv", "w") as th, open(stage / "traj.dump", "w") as dump:
            th.write("step,time,ke,pe,etotal\n")

            def emit(step, force_out=False):
                ke, internal = kinetic_energy(v, m), float(np.sum(m * e))
                if step % t_every == 0 or step == steps or force_out:
                    th.write(format_thermo_row(step, step * dt, ke, internal))
                if step % d_every == 0 or step == steps or force_out:
                    write_frame(dump, step, lo3, hi3, per3, p.ids, p.types, wrap(x, lo, lengths, periodic), v,
                                {"rho": rho, "e": e})
                return ke + internal

            step = 0
            try:
                r = rates(x, v, rho, e)
                rho = r.rho
                e0 = emit(0)
                scale = max(abs(e0), 1e-300)
                for step in range(1, steps + 1):
                    if scene.run.integrator == "rk4":
                        x, v, rho, e = rk4_step(x, v, rho, e, dt, rates, continuity)
                        if not continuity:
                            rho = rates.summation_density(x)
                    else:
                        x, v, rho, e, r = sph_verlet_step(x, v, rho, e, r, dt, rates, continuity)
                    etot = kinetic_energy(v, m) + float(np.sum(m * e))
                    bad = check_energy(step, etot, e0, scale, dt)
                    if bad:
                        status, message = "unstable", bad
                        emit(step, force_out=True)
                        break
                    emit(step)
                    if step % 16 == 0:
                        bar.update(step)
            except SpamStateError as err:
                status, message = "unstable", f"at step {step}: {err}; try a smaller dt or more particles"
                emit(step, force_out=True)
            bar.update(steps if status == "ok" else step)
            bar.done()
        wall = time.perf_counter() - t0
        summary = finish_run(scene, stage, engine="reference", wall_seconds=wall,
                             force_evaluations=rates.evaluations, status=status, message=message,
                             extra={"energy_note": "pe is the internal energy sum m e (smooth particles)",
                                    "isolated_particles_max": getattr(rates, "isolated_max", 0)})
    return summary
