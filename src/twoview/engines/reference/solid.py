"""The reference engine's time loop for smooth-particle solids (twoview.engines.reference.tlsph).

The state of a solid is more than (x, v): the stress in the unrotated frame, the plastic strain and the
internal energy of every particle are advanced inside each force call, as LAMMPS's pair smd/tlsph does,
so the solid runs its own loop: with ``integrator = "verlet"`` LAMMPS's integrator (fix smd/integrate_tlsph
for the solid, fix nve for the balls, :meth:`TlsphSystem.step`), with ``"rk4"`` classic RK4 on the ODE in the
full state (x, v, stress, plastic strain, esph; :meth:`TlsphSystem.rk4_step`).  Either writes the common
run-directory format: thermo.csv (pe = contact energy + internal energy sum esph, as the LAMMPS deck) and
traj.dump with ``ep sxx syy szz sxy seq``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ...monitor import Progress, check_energy, energy_scale
from ...rundir import format_thermo_row
from ...trajio import write_frame
from ..base import RunResult, solid_problems
from .tlsph import Contact, Material, SolidStateError, TlsphSystem

SOLID_NOTE = "pe is the contact energy plus the internal energy sum esph (smooth-particle solid)"
# verlet: LAMMPS's scheme (stress advanced once per force call); rk4: the ODE in the full state
SOLID_INTEGRATORS = ("verlet", "rk4")


def solid_reasons(scene) -> list[str]:
    """What of a solid scene the reference engine cannot run."""
    out = solid_problems(scene)
    if scene.run.integrator not in SOLID_INTEGRATORS:
        out.append(f"integrator {scene.run.integrator} for the solid; accepted: {', '.join(SOLID_INTEGRATORS)}")
    return out


def build_system(scene) -> TlsphSystem:
    solid = next(o for o in scene.interactions if o.kind == "tlsph")
    ball = next((o for o in scene.interactions if o.kind == "ball_contact"), None)
    p = scene.particles
    is_solid = p.types == solid.type
    volumes = np.where(is_solid, solid.volume, np.pi * (ball.radius ** 2 if ball else 1.0))
    radii = np.where(is_solid, solid.radius, ball.radius if ball else 0.0)
    material = Material(density=solid.density, youngs=solid.youngs, poisson=solid.poisson, q1=solid.q1,
                        q2=solid.q2, hourglass=solid.hourglass, heat_capacity=solid.heat_capacity,
                        yield_stress=solid.yield_stress, hardening=solid.hardening)
    contact = Contact(stiffness=ball.stiffness, cutoff=ball.cutoff) if ball is not None else None
    return TlsphSystem(p.positions, p.velocities, p.masses, volumes, radii, is_solid, material, scene.run.dt,
                       contact)


def solid_columns(system: TlsphSystem) -> dict:
    """ep and the Cauchy stress sxx syy szz sxy with its von Mises equivalent seq, per particle."""
    s = system.stress
    dev = s - np.trace(s, axis1=1, axis2=2)[:, None, None] / 3.0 * np.eye(3)
    seq = np.sqrt(1.5 * np.sum(dev * dev, axis=(1, 2)))
    return {"ep": system.plastic_strain, "sxx": s[:, 0, 0], "syy": s[:, 1, 1], "szz": s[:, 2, 2],
            "sxy": s[:, 0, 1], "seq": seq}


def solid_time_loop(scene, stage: Path, progress: bool = True) -> RunResult:
    p = scene.particles
    dt, steps = scene.run.dt, scene.run.steps
    t_every, d_every = scene.outputs.thermo_every, scene.outputs.dump_every
    lo3, hi3, per3 = scene.box.embedded()
    t0 = time.perf_counter()
    status, message, step = "ok", "", 0
    bar = Progress(f"reference/{scene.run.integrator} {scene.name} (solid)", steps, progress)
    system = build_system(scene)
    advance = system.rk4_step if scene.run.integrator == "rk4" else system.step

    def energies():
        return system.kinetic_energy, system.contact_energy + float(np.sum(system.energy))

    with open(stage / "thermo.csv", "w") as th, open(stage / "traj.dump", "w") as dump:
        th.write("step,time,ke,pe,etotal\n")

        def emit(step, ke, pe, force_out=False):
            last = step == steps
            if step % t_every == 0 or last or force_out:
                th.write(format_thermo_row(step, step * dt, ke, pe))
            if step % d_every == 0 or last or force_out:
                write_frame(dump, step, lo3, hi3, per3, p.ids, p.types, system.x, system.v, solid_columns(system),
                            shrink_open=True)  # open axes as LAMMPS's boundary s states them

        try:
            system.setup()
            ke, pe = energies()
            emit(0, ke, pe)
            e0, scale = ke + pe, energy_scale(ke + pe, ke, pe)
            for step in range(1, steps + 1):
                advance()
                ke, pe = energies()
                bad = check_energy(step, ke + pe, e0, scale, dt)
                if bad or not np.all(np.isfinite(system.x)):
                    status = "unstable"
                    message = bad or f"non-finite positions at step {step}; try a smaller dt (now {dt:g})"
                    emit(step, ke, pe, force_out=True)
                    break
                emit(step, ke, pe)
                if step % 16 == 0:
                    bar.update(step)
        except SolidStateError as err:
            status, message = "unstable", f"{err}; try a smaller dt or more viscosity (q1)"  # it names the step
            ke, pe = energies()
            emit(step, ke, pe, force_out=True)
        bar.update(steps if status == "ok" else step)
        bar.done()
    return RunResult(status, message, time.perf_counter() - t0, system.evaluations,
                     extra={"energy_note": SOLID_NOTE})


def solid_step_cost(scene, steps: int) -> dict:
    """Seconds per step and per force evaluation of a solid scene's integrator, without output."""
    system = build_system(scene)
    system.setup()
    advance = system.rk4_step if scene.run.integrator == "rk4" else system.step
    advance()  # the first step builds what later steps reuse
    evals0 = system.evaluations
    t0 = time.perf_counter()
    for _ in range(steps):
        advance()
    wall = time.perf_counter() - t0
    return {"seconds_per_step": wall / steps,
            "seconds_per_force_evaluation": wall / max(1, system.evaluations - evals0)}
