"""Hoover's surface energy for smooth particles (Hoover 2007, section VI): kappa sum_i |grad_i rho_i|^2.

With G_i = grad_i rho_i = sum_j m_j w'(r_ij) e_ij (e_ij = x_ij / r_ij, x_ij = x_i - x_j, Lucy's weight w of range h),
the energy Phi_s = kappa sum_i G_i . G_i penalises density gradients, so that the free surface of a SPAM fluid
with P = rho^3 - rho^2 stays smooth instead of breaking into strings.  Its forces are its exact gradient.  The
derivative of one pair's contribution m w'(r) e with respect to x_i is m H(x_ij), with the symmetric matrix

    H(x) = (w'(r) / r) I + (w''(r) - w'(r) / r) e e^T      (finite at r = 0, where w'' = w'/r),

and dG_j/dx_i = -m_i H(x_ij) for each neighbour j, so that

    F_i = -dPhi_s/dx_i = -2 kappa sum_j H(x_ij) (m_j G_i - m_i G_j),

a sum over pairs: the pair (i, j) gives -2 kappa H(x_ij) (m_j G_i - m_i G_j) to i and its opposite to j, so
linear momentum is conserved pair by pair.  Written for unordered pairs (i < j) as the engines list them.
"""

from __future__ import annotations

import numpy as np

from .kernels import lucy_d2wdr2, lucy_dwdr


def density_gradients(i, j, d, r2, masses, h: float, dim: int) -> np.ndarray:
    """G (N, dim): grad_i rho_i = sum_j m_j w'(r_ij) x_ij / r_ij over unordered pairs (i, j), d = x_i - x_j (M, dim)."""
    n = len(masses)
    r = np.sqrt(r2)
    g = np.where(r > 0, lucy_dwdr(r, h, dim) / np.where(r > 0, r, 1.0), 0.0)  # w'/r
    out = np.zeros((n, dim))
    for a in range(dim):
        out[:, a] = np.bincount(i, masses[j] * g * d[:, a], n) - np.bincount(j, masses[i] * g * d[:, a], n)
    return out


def surface_energy_and_forces(i, j, d, r2, masses, h: float, kappa: float, dim: int) -> tuple[float, np.ndarray]:
    """(Phi_s, forces (N, dim)) of kappa sum_i |grad_i rho_i|^2 for unordered pairs i < j closer than h."""
    masses = np.asarray(masses, float)
    grad = density_gradients(i, j, d, r2, masses, h, dim)
    energy = kappa * float(np.sum(grad * grad))
    r = np.sqrt(r2)
    safe = np.where(r > 0, r, 1.0)
    w1r = np.where(r > 0, lucy_dwdr(r, h, dim) / safe, lucy_d2wdr2(np.zeros_like(r), h, dim))  # w'/r, -> w''(0)
    diff = lucy_d2wdr2(r, h, dim) - w1r  # w'' - w'/r, 0 at r = 0
    e = d / safe[:, None]
    # H (m_j G_i - m_i G_j) for every pair, and its mirror for j: H (m_i G_j - m_j G_i) = -that
    v = masses[j][:, None] * grad[i] - masses[i][:, None] * grad[j]
    hv = w1r[:, None] * v + (diff * np.sum(e * v, axis=1))[:, None] * e
    n = len(masses)
    forces = np.zeros((n, dim))
    for a in range(dim):
        forces[:, a] = -2.0 * kappa * (np.bincount(i, hv[:, a], n) - np.bincount(j, hv[:, a], n))
    return energy, forces
