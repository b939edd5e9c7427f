"""Time steppers, generic over the state.  They see a rate function, the state and the masses, never a scene.

State (x, v[, rho, e]) and the rates at it (forces, x', rho', e').  Each step
returns the new state and the rates there, which the next step reuses:
velocity Verlet costs one evaluation a step, classic RK4 four.

* :func:`rk4_step` - classic fourth-order Runge-Kutta on x' = x-dot (v, or
  Monaghan's smoothed velocity), v' = F/m, e', and rho' when the density is
  integrated (Hoover's method, paper section II).
* :func:`verlet_step` - velocity Verlet in LAMMPS's operation order: for
  smooth particles exactly ``fix sph`` (half steps of e and rho around the
  force call, whose rates see the extrapolated velocity v + dt F/m); with
  neither rho nor e, and forces of x alone, it is ``fix nve``.
"""

from __future__ import annotations

import numpy as np

from .terms import Rates, State


def _xdot(r: Rates, s: State) -> np.ndarray:
    return s.v if r.xdot is None else r.xdot


def _integrated(s: State, r: Rates) -> bool:
    """Whether the density is a variable of its own (continuity equation) rather than a function of x."""
    return s.rho is not None and r.rhodot is not None


def rk4_step(s: State, k1: Rates, dt: float, system, inv_m: np.ndarray) -> tuple[State, Rates]:
    """One classic RK4 step from state ``s`` with rates ``k1`` there; ``inv_m`` (N, 1) inverse masses."""
    half = 0.5 * dt
    cont, has_e = _integrated(s, k1), s.e is not None
    x, v, rho, e = s.x, s.v, s.rho, s.e
    x1, a1 = _xdot(k1, s), k1.force * inv_m
    s2 = State(x + half * x1, v + half * a1, rho + half * k1.rhodot if cont else rho, e + half * k1.edot if has_e else None)
    k2 = system.rates(s2)
    x2, a2 = _xdot(k2, s2), k2.force * inv_m
    s3 = State(x + half * x2, v + half * a2, rho + half * k2.rhodot if cont else rho, e + half * k2.edot if has_e else None)
    k3 = system.rates(s3)
    x3, a3 = _xdot(k3, s3), k3.force * inv_m
    s4 = State(x + dt * x3, v + dt * a3, rho + dt * k3.rhodot if cont else rho, e + dt * k3.edot if has_e else None)
    k4 = system.rates(s4)
    x4, a4 = _xdot(k4, s4), k4.force * inv_m
    sixth = dt / 6.0
    new = State(x + sixth * (x1 + 2.0 * (x2 + x3) + x4), v + sixth * (a1 + 2.0 * (a2 + a3) + a4),
                rho + sixth * (k1.rhodot + 2.0 * (k2.rhodot + k3.rhodot) + k4.rhodot) if cont else rho,
                e + sixth * (k1.edot + 2.0 * (k2.edot + k3.edot) + k4.edot) if has_e else None)
    r = system.rates(new)
    if r.rho is not None:  # summation density: a function of the new positions
        new.rho = r.rho
    return new, r


def verlet_step(s: State, r: Rates, dt: float, system, dtfm: np.ndarray) -> tuple[State, Rates]:
    """One velocity-Verlet step in LAMMPS's order; ``r`` the rates at ``s``, ``dtfm`` (N, 1) = (dt/2) / m."""
    dtf = 0.5 * dt
    cont, has_e = _integrated(s, r), s.e is not None
    e = s.e + dtf * r.edot if has_e else None
    rho = s.rho + dtf * r.rhodot if cont else s.rho
    vest = s.v + 2.0 * dtfm * r.force if system.velocity_dependent else None
    v = s.v + dtfm * r.force
    x = s.x + dt * v
    r = system.rates(State(x, v if vest is None else vest, rho, e))
    v = v + dtfm * r.force
    if has_e:
        e = e + dtf * r.edot
    if cont:
        rho = rho + dtf * r.rhodot
    elif r.rho is not None:
        rho = r.rho
    return State(x, v, rho, e), r


STEPPERS = {"verlet": verlet_step, "rk4": rk4_step}
EVALS_PER_STEP = {"verlet": 1, "rk4": 4}


def kinetic_energy(v: np.ndarray, masses: np.ndarray) -> float:
    """Total kinetic energy sum m v^2 / 2."""
    return 0.5 * float(np.sum(masses[:, None] * v * v))
