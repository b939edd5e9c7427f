"""The periodic harmonic chain (Hoover 2007, section II): normal modes, forces and the integrators' exact errors.

n masses m joined by springs of stiffness k on a periodic line.  Mode q
(q = 0..n-1) has frequency w_q = 2 sqrt(k/m) |sin(pi q / n)|; a chain started
at rest in mode q has displacements u_i = A cos(2 pi q i / n).  ``mode = "all"``
superposes every mode q = 1..n/2 with weights w_1/w_q (so that each carries the
same energy scale), scaled so that the largest displacement is A.

The motion is Hoover's  x_i'' = (k/m)(x_{i-1} - 2 x_i + x_{i+1})  as long as
neighbours do not cross, because in one dimension r = x_{i+1} - x_i and the
spring force is linear in the displacements.  Its energy error under RK4 and
velocity Verlet is known exactly (:mod:`twoview.physics.linear_theory`).
"""

from __future__ import annotations

import numpy as np

from .bonds import harmonic_bond_fscalar
from .linear_theory import rk4_energy_change, rk4_stability_limit, verlet_stability_limit


def frequencies(n: int, spring: float, mass: float) -> np.ndarray:
    """w_q = 2 sqrt(k/m) |sin(pi q/n)|, q = 0..n-1."""
    return 2.0 * np.sqrt(spring / mass) * np.abs(np.sin(np.pi * np.arange(n) / n))


def excited_modes(n: int, mode: str) -> list[int]:
    """The modes started: 1..n/2 for ``mode = "all"``, else the one given."""
    return list(range(1, n // 2 + 1)) if mode == "all" else [int(mode)]


def displacements(n: int, mode: str, amplitude: float) -> np.ndarray:
    """Initial displacements u_i (n,) of the selected mode(s), largest |u_i| = amplitude.

    Mode q enters with the weight w_1/w_q = sin(pi/n)/sin(pi q/n) (k/m cancels), so that every mode carries the
    same energy scale."""
    i = np.arange(n)
    u = np.zeros(n)
    for q in excited_modes(n, mode):
        u += (np.sin(np.pi / n) / np.sin(np.pi * q / n)) * np.cos(2.0 * np.pi * q * i / n)
    return amplitude * u / np.max(np.abs(u))


def stiffness_matrix(n: int, spring: float) -> np.ndarray:
    """Periodic chain stiffness (n, n): K_ii = 2k, K_{i,i+-1} = -k."""
    kmat = 2.0 * spring * np.eye(n)
    for i in range(n):
        kmat[i, (i + 1) % n] -= spring
        kmat[i, (i - 1) % n] -= spring
    return kmat


def chain_forces(x: np.ndarray, length: float, k: float, r0: float) -> np.ndarray:
    """Spring forces (n,) on a periodic 1D chain at positions ``x`` (n,), by minimum image."""
    d = x - np.roll(x, -1)  # x_i - x_{i+1}
    d -= length * np.round(d / length)
    fb = harmonic_bond_fscalar(np.abs(d), k, r0) * d  # force on i from bond (i, i+1)
    return fb - np.roll(fb, 1)


def rk4_final_rel_error(n: int, mode: str, amplitude: float, spring: float, mass: float, dt: float,
                        steps: int) -> float:
    """Exact (E_n - E_0)/E_0 of classic RK4 after ``steps`` steps from rest: each mode's energy is
    multiplied by |R(i w dt)|^2 per step."""
    u0 = displacements(n, mode, amplitude)
    return float(rk4_energy_change(u0, np.zeros(n), stiffness_matrix(n, spring), np.full(n, mass), dt, steps))


def verlet_max_rel_error(n: int, mode: str, spring: float, mass: float, dt: float, steps: int) -> tuple[float, float]:
    """(expected, its sampling allowance) for the largest relative energy error of velocity Verlet
    from rest in a single mode.

    From the shadow energy, E(t)/E(0) - 1 = -(w dt)^2/4 (1 - x^2/A^2), largest in magnitude at x = 0:
    (w dt)^2/4.  Sampled at whole steps, x = 0 can be missed by half a step, a relative shortfall of at
    most (w dt/2)^2; rounding adds 1e-15 a step.
    """
    if mode == "all":
        raise ValueError("the (w dt)^2/4 bound holds for a single mode only")
    w = float(frequencies(n, spring, mass)[int(mode)])
    expected = (w * dt) ** 2 / 4.0
    return expected, expected * (w * dt / 2.0) ** 2 + 1e-15 * steps


def stability_limit(n: int, mode: str, spring: float, mass: float, integrator: str) -> float:
    """Largest stable dt from linear stability: w_max dt <= 2 sqrt 2 (RK4) or < 2 (Verlet)."""
    w_max = float(frequencies(n, spring, mass)[excited_modes(n, mode)].max())
    return float((rk4_stability_limit() if integrator == "rk4" else verlet_stability_limit()) / w_max)
