"""Lucy's weight function, used as a pair potential (Hoover 2007, section III) and as the smoothing kernel.

    w(r < h) = C_d / h^d [1 - 6 (r/h)^2 + 8 (r/h)^3 - 3 (r/h)^4]
             = C_d / h^d (1 + 3 r/h)(1 - r/h)^3,

normalised so that its integral over the plane (d = 2, C_2 = 5/pi) or space
(d = 3, C_3 = 105/(16 pi)) is 1.  It has two continuous derivatives, both
vanishing at r = h.  As a potential, phi = w; the pair force on i from j is
F_ij = fscalar(r) (x_i - x_j) with

    fscalar = -phi'(r)/r = 12 C_d / h^(d+2) (1 - r/h)^2,

finite at r = 0 (Lucy particles can pass through one another).
"""

from __future__ import annotations

import math

import numpy as np

NORMALISATION = {1: 5.0 / 4.0, 2: 5.0 / math.pi, 3: 105.0 / (16.0 * math.pi)}


def lucy_constant(h: float, dim: int = 2) -> float:
    """C_d / h^d: the value w(0)."""
    return NORMALISATION[dim] / h**dim


def lucy_weight(r, h: float, dim: int = 2):
    """w(r) for r >= 0 (array), zero beyond h."""
    s = np.asarray(r, float) / h
    return np.where(s < 1.0, lucy_constant(h, dim) * (1.0 + 3.0 * s) * (1.0 - s) ** 3, 0.0)


def lucy_dwdr(r, h: float, dim: int = 2):
    """dw/dr = -12 C_d/h^(d+1) (r/h)(1 - r/h)^2, zero beyond h."""
    s = np.asarray(r, float) / h
    return np.where(s < 1.0, -12.0 * lucy_constant(h, dim) / h * s * (1.0 - s) ** 2, 0.0)


def lucy_fscalar(r, h: float, dim: int = 2):
    """-phi'(r)/r = 12 C_d/h^(d+2) (1 - r/h)^2 for r < h, else 0."""
    s = np.asarray(r, float) / h
    return np.where(s < 1.0, 12.0 * lucy_constant(h, dim) / (h * h) * (1.0 - s) ** 2, 0.0)


def lucy_lepton(h: float, dim: int = 2) -> str:
    """Lucy's phi(r) as a LAMMPS lepton expression, numbers written out (lepton reads 'pi' as 0)."""
    c = repr(float(lucy_constant(h, dim)))
    hh = repr(float(h))
    return f"{c}*(1+3*r/{hh})*(1-r/{hh})^3"
