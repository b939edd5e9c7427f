"""Time steppers.  They see a force function ``force(x) -> (F, pe)`` and arrays, never a scene.

State: positions ``x`` (N, d), velocities ``v`` (N, d), forces ``f`` (N, d) at
``x``, and ``inv_m`` (N, 1) inverse masses.  Each step returns the new
``(x, v, f, pe)``, so the force at the new state is reused by the next step:
velocity Verlet costs one force evaluation a step, classic RK4 four.
"""

from __future__ import annotations

import numpy as np


def verlet_step(x, v, f, dt: float, inv_m, force):
    """Velocity Verlet in LAMMPS ``fix nve`` operation order (half kick, drift, force, half kick)."""
    dtfm = (0.5 * dt) * inv_m
    v = v + dtfm * f
    x = x + dt * v
    f, pe = force(x)
    v = v + dtfm * f
    return x, v, f, pe


def rk4_step(x, v, f, dt: float, inv_m, force):
    """Classic fourth-order Runge-Kutta on  x' = v, v' = F(x)/m  (Hoover's method, paper section II)."""
    half = 0.5 * dt
    a1 = f * inv_m
    x2 = x + half * v
    v2 = v + half * a1
    a2 = force(x2)[0] * inv_m
    x3 = x + half * v2
    v3 = v + half * a2
    a3 = force(x3)[0] * inv_m
    x4 = x + dt * v3
    v4 = v + dt * a3
    a4 = force(x4)[0] * inv_m
    sixth = dt / 6.0
    x = x + sixth * (v + 2.0 * (v2 + v3) + v4)
    v = v + sixth * (a1 + 2.0 * (a2 + a3) + a4)
    f, pe = force(x)
    return x, v, f, pe


STEPPERS = {"verlet": verlet_step, "rk4": rk4_step}
EVALS_PER_STEP = {"verlet": 1, "rk4": 4}


def kinetic_energy(v: np.ndarray, masses: np.ndarray) -> float:
    """Total kinetic energy sum m v^2 / 2."""
    return 0.5 * float(np.sum(masses[:, None] * v * v))
