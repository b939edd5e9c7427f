"""Harmonic springs, phi(r) = (k/2) (r - r0)^2.

LAMMPS's ``bond_style harmonic`` writes E = K (r - r0)^2, so its coefficient is
K = k/2 (:func:`lammps_bond_coeff`).  The force is written in LAMMPS's own
operation order (``fbond = -2 K (r - r0) / r``) so that both engines round the
same way.
"""

from __future__ import annotations

import numpy as np


def harmonic_bond_energy(r, k: float, r0: float):
    """Energy of springs of length ``r`` (array), stiffness ``k``, rest length ``r0``."""
    dr = np.asarray(r) - r0
    return 0.5 * k * dr * dr


def harmonic_bond_fscalar(r, k: float, r0: float):
    """``F/r`` for springs of length ``r``: the force on i from j is ``fscalar * (x_i - x_j)``."""
    r = np.asarray(r, dtype=float)
    out = np.zeros_like(r)
    np.divide(-2.0 * (lammps_bond_coeff(k) * (r - r0)), r, out=out, where=r > 0.0)  # 0 at r = 0: no direction
    return out


def lammps_bond_coeff(k: float) -> float:
    """LAMMPS ``bond_coeff`` K for a spring of stiffness k (E = K (r - r0)^2)."""
    return 0.5 * k


class HarmonicSpring:
    """A harmonic bond as a scalar function of r, for tables: energy, force = -dphi/dr, fscalar = force/r."""

    def __init__(self, k: float, r0: float):
        self.k, self.r0 = k, r0

    def energy(self, r):
        return harmonic_bond_energy(r, self.k, self.r0)

    def force(self, r):
        return -self.k * (np.asarray(r) - self.r0)

    def table_range(self) -> tuple[float, float]:
        """Bond lengths a table must cover: 0.05 r0 to 3 r0."""
        return 0.05 * self.r0, 3.0 * self.r0
