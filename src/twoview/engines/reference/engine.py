"""Run a scene with the NumPy reference engine into a run directory."""

from __future__ import annotations

import time

import numpy as np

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


def run(scene, out_dir, progress: bool = True) -> dict:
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
            for step in range(1, steps + 1):
                x, v, f, pe = step_fn(x, v, f, dt, inv_m, force)
                ke = kinetic_energy(v, p.masses)
                bad = check_energy(step, ke + pe, e0, scale, dt)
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
