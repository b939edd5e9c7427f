"""Exact discrete-time theory of RK4 and velocity Verlet on harmonic systems.

For a linear system  m x'' = -K x  decompose into normal modes of frequency
w_q.  Each mode's complex amplitude z = v + i w x obeys z' = i w z, and one
classic RK4 step multiplies it by the amplification factor

    R(i w dt) = 1 + z + z^2/2 + z^3/6 + z^4/24,   z = i w dt,

so after n steps the mode energy is exactly E_q |R|^(2n), with
|R|^2 = 1 - (w dt)^6/72 + (w dt)^8/576.  At fixed time t = n dt the relative
error is therefore ~ t w^6 dt^5 / 72: the fifth power of dt of Hoover's Fig. 4.

Velocity Verlet conserves exactly, per mode, the shadow energy
v^2/2 + (w^2/2)(1 - (w dt)^2/4) x^2; summed over modes

    E_shadow = K + Phi - (dt^2/8) sum_i |F_i|^2 / m_i,

so the Verlet energy error is bounded and second order in dt.
Stability on the imaginary axis: |R(i w dt)| <= 1 for w dt <= 2 sqrt(2);
Verlet is stable for w dt < 2.
"""

from __future__ import annotations

import numpy as np


def rk4_amplification(z):
    """Classic RK4 amplification factor R(z) for y' = lambda y, z = lambda dt (complex ok)."""
    z = np.asarray(z)
    return 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24


def normal_modes(stiffness: np.ndarray, masses: np.ndarray):
    """Frequencies (M,) and mass-weighted eigenvectors (N, M) of m x'' = -K x (K symmetric (N, N))."""
    s = 1.0 / np.sqrt(np.asarray(masses))
    w2, q = np.linalg.eigh(s[:, None] * stiffness * s[None, :])
    return np.sqrt(np.clip(w2, 0.0, None)), q


def modal_energies(u, v, stiffness, masses):
    """Energy (M,) in each normal mode for displacements u (N,) and velocities v (N,)."""
    w, q = normal_modes(stiffness, masses)
    sm = np.sqrt(np.asarray(masses))
    a = q.T @ (sm * np.asarray(u))
    b = q.T @ (sm * np.asarray(v))
    return 0.5 * (b**2 + (w * a) ** 2), w


def rk4_energy_loss(y):
    """1 - |R(i y)|^2 = y^6/72 - y^8/576 (y = w dt): the energy a mode loses per RK4 step, relative, without the
    cancellation of computing |R|^2 first."""
    y2 = np.asarray(y) ** 2
    return y2 * y2 * y2 * (1.0 / 72.0 - y2 / 576.0)


def rk4_energy_change(u, v, stiffness, masses, dt: float, steps):
    """Exact (E_n - E_0) / E_0 of classic RK4 after ``steps`` (int or array) steps of ``dt``.

    Per mode E_n/E_0 = (1 - c)^n with c = :func:`rk4_energy_loss`, summed as
    expm1(n log1p(-c)), so that a change of 1e-11 keeps its digits."""
    e, w = modal_energies(u, v, stiffness, masses)
    c = rk4_energy_loss(w * dt)
    steps = np.asarray(steps)
    change = np.expm1(np.multiply.outer(np.log1p(-c), steps))  # (modes, *steps.shape)
    return np.tensordot(e, change, axes=1) / e.sum()


def rk4_energy_ratio(u, v, stiffness, masses, dt: float, steps):
    """Exact E_n / E_0 of classic RK4 after ``steps`` (int or array) steps of ``dt``."""
    return 1.0 + rk4_energy_change(u, v, stiffness, masses, dt, steps)


def verlet_shadow_energy(kinetic, potential, forces, masses, dt: float):
    """Shadow energy K + Phi - (dt^2/8) sum |F|^2/m, exactly conserved by velocity Verlet on a harmonic system.

    ``forces`` (N, d) or (N,), ``masses`` (N,).
    """
    f = np.asarray(forces).reshape(len(masses), -1)
    return kinetic + potential - dt * dt / 8.0 * np.sum(f * f / np.asarray(masses)[:, None])


def rk4_stability_limit() -> float:
    """Largest w dt for which classic RK4 does not amplify an oscillation: 2 sqrt(2)."""
    return 2.0 * np.sqrt(2.0)


def verlet_stability_limit() -> float:
    """Largest w dt for velocity Verlet: 2."""
    return 2.0
