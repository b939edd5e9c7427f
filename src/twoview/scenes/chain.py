"""Hoover's periodic harmonic chain (paper section II, Figs. 3 and 4).

n unit masses joined by springs of stiffness k and rest length ``spacing`` on a
periodic line, started at rest in one standing normal mode,
u_i = A cos(2 pi q i / n), frequency w_q = 2 sqrt(k/m) sin(pi q / n);
``mode = "1"`` is the lowest-frequency oscillation of Fig. 3.  ``mode = "all"``
superposes every mode q = 1..n/2 with weights w_1/w_q (so that each carries
the same energy scale), scaled so that the largest displacement is A; the highest mode (w = 2 sqrt(k/m) for even n) then sets
the stability limit of the integrators.

The motion is exactly Hoover's  x_i'' = x_{i-1} - 2 x_i + x_{i+1}  as long as
neighbours do not cross (checked at build time), because in one dimension
r = x_{i+1} - x_i and the spring force is linear in the displacements.
"""

from __future__ import annotations

import numpy as np

from ..physics.bonds import harmonic_bond_fscalar
from ..physics.linear_theory import rk4_energy_ratio, verlet_shadow_energy
from ..scene.model import Box, HarmonicBonds, Particles
from ..scene.params import Param

DESCRIPTION = "periodic harmonic chain started in a normal mode (Hoover 2007, section II, Figs. 3-4)"


def _mode_error(text: str) -> str | None:
    if text == "all":
        return None
    try:
        q = int(text)
    except ValueError:
        return f"must be 'all' or a mode number 1..n/2, got {text!r}"
    return None if q >= 1 else f"must be 'all' or a mode number 1..n/2, got {text!r}"


PARAMETERS = {
    "n": Param(int, "number of particles", ge=3),
    "mode": Param(str, "normal mode started: 1..n/2, or 'all'", check=_mode_error),
    "amplitude": Param(float, "displacement amplitude A of the (lowest) mode", gt=0),
    "spacing": Param(float, "lattice spacing = spring rest length", gt=0),
    "spring": Param(float, "spring stiffness k", gt=0),
    "mass": Param(float, "particle mass m", gt=0),
}

OBSERVABLES = {
    "omega_min": "lowest excited mode frequency, 2 sqrt(k/m) sin(pi q/n)",
    "omega_max": "highest excited mode frequency",
    "predicted_final_rel_error": "exact final (E - E0)/E0 of the integrator used: RK4 amplification "
                                  "factor |R(i w dt)|^(2n) per mode, or Verlet's shadow energy",
    "final_rel_error_minus_predicted": "measured final relative energy error minus the prediction",
}


STABILITY_STEPS = 5000


def stability_theory(params: dict, integrator: str) -> float:
    """Largest stable dt from linear stability: w_max dt <= 2 sqrt 2 (RK4) or < 2 (Verlet)."""
    from ..physics.linear_theory import rk4_stability_limit, verlet_stability_limit

    w_max = float(frequencies(params["n"], params["spring"], params["mass"])[excited_modes(params)].max())
    return float((rk4_stability_limit() if integrator == "rk4" else verlet_stability_limit()) / w_max)


def frequencies(n: int, spring: float, mass: float) -> np.ndarray:
    """w_q = 2 sqrt(k/m) |sin(pi q/n)|, q = 0..n-1."""
    return 2.0 * np.sqrt(spring / mass) * np.abs(np.sin(np.pi * np.arange(n) / n))


def excited_modes(params: dict) -> list[int]:
    n = params["n"]
    return list(range(1, n // 2 + 1)) if params["mode"] == "all" else [int(params["mode"])]


def displacements(params: dict) -> np.ndarray:
    """Initial displacements u_i (n,) of the selected mode(s)."""
    n, amp = params["n"], params["amplitude"]
    w = frequencies(n, params["spring"], params["mass"])
    i = np.arange(n)
    u = np.zeros(n)
    for q in excited_modes(params):
        u += (w[1] / w[q]) * np.cos(2.0 * np.pi * q * i / n)
    return amp * u / np.max(np.abs(u))


def stiffness_matrix(n: int, spring: float) -> np.ndarray:
    """Periodic chain stiffness (n, n): K_ii = 2k, K_{i,i+-1} = -k."""
    kmat = 2.0 * spring * np.eye(n)
    for i in range(n):
        kmat[i, (i + 1) % n] -= spring
        kmat[i, (i - 1) % n] -= spring
    return kmat


def build(params: dict) -> dict:
    from ..errors import InputError

    n, a = params["n"], params["spacing"]
    modes = excited_modes(params)
    if max(modes) > n // 2:
        raise InputError(f"mode: must be 'all' or a mode number 1..{n // 2} for n = {n}, got {params['mode']!r}")
    u = displacements(params)
    gaps = a + np.roll(u, -1) - u
    if gaps.min() <= 0.05 * a:
        raise InputError(f"amplitude = {params['amplitude']:g} is too large: neighbours would come within "
                         f"{gaps.min():.3g} of each other (spacing {a:g}); use an amplitude below "
                         f"{params['amplitude'] * 0.95 * a / (a - gaps.min()):.3g}")
    x = (np.arange(n) + 0.5) * a + u
    pairs = np.stack([np.arange(n), (np.arange(n) + 1) % n], axis=1)
    return {
        "box": Box(lo=(0.0,), hi=(n * a,), periodic=(True,)),
        "particles": Particles.create(x[:, None], np.zeros((n, 1)), params["mass"]),
        "interactions": [HarmonicBonds(k=params["spring"], r0=a, pairs=pairs)],
    }


def observables(scene, x: np.ndarray, v: np.ndarray, thermo: dict) -> dict:
    """Scene results from the final state ``x``, ``v`` (N, 3, wrapped) and ``thermo`` columns."""
    p = scene.parameters
    n, k, m, a = p["n"], p["spring"], p["mass"], p["spacing"]
    w = frequencies(n, k, m)[excited_modes(p)]
    e = thermo["etotal"]
    measured = (e[-1] - e[0]) / e[0]
    dt, steps = scene.run.dt, int(thermo["step"][-1])
    if scene.run.integrator == "rk4":
        u0 = displacements(p)
        predicted = float(rk4_energy_ratio(u0, np.zeros(n), stiffness_matrix(n, k), np.full(n, m), dt, steps)) - 1.0
    else:
        f0 = chain_forces(scene.particles.positions[:, 0], n * a, k, a)
        f1 = chain_forces(x[:, 0], n * a, k, a)
        masses = np.full(n, m)
        shadow0 = verlet_shadow_energy(thermo["ke"][0], thermo["pe"][0], f0, masses, dt)
        e_pred = shadow0 + dt * dt / 8.0 * np.sum(f1 * f1 / masses)
        predicted = (e_pred - e[0]) / e[0]
    return {
        "omega_min": float(w.min()),
        "omega_max": float(w.max()),
        "predicted_final_rel_error": float(predicted),
        "final_rel_error_minus_predicted": float(measured - predicted),
    }


def chain_forces(x: np.ndarray, length: float, k: float, r0: float) -> np.ndarray:
    """Spring forces (n,) on a periodic 1D chain at positions ``x`` (n,), by minimum image."""
    d = x - np.roll(x, -1)  # x_i - x_{i+1}
    d -= length * np.round(d / length)
    fb = harmonic_bond_fscalar(np.abs(d), k, r0) * d  # force on i from bond (i, i+1)
    return fb - np.roll(fb, 1)
