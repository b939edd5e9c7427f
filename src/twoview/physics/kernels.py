"""Smoothing kernels, written once: Lucy's weight (Hoover 2007, section III) and the quartic of LAMMPS's sph/rhosum.

Lucy's weight, normalised so that its integral over the line (d = 1), plane
(d = 2) or space (d = 3) is 1:

    w(r < h) = C_d / h^d [1 - 6 (r/h)^2 + 8 (r/h)^3 - 3 (r/h)^4]
             = C_d / h^d (1 + 3 r/h)(1 - r/h)^3,     C_1 = 5/4, C_2 = 5/pi, C_3 = 105/(16 pi).

It has two continuous derivatives, both vanishing at r = h:

    dw/dr = -12 C_d / h^(d+1) (r/h)(1 - r/h)^2,
    -(1/r) dw/dr = 12 C_d / h^(d+2) (1 - r/h)^2      (finite at r = 0).

The same function is the pair potential of the Lucy fluid (phi = w; the force
on i from j is ``fscalar (x_i - x_j)`` with ``fscalar = -(1/r) dphi/dr``) and
the smooth-particle kernel (``wfd = (1/r) dw/dr = -fscalar``).

The quartic kernel of LAMMPS's ``sph/rhosum`` is w(r < h) = Q_d / h^d (1 - r^2/h^2)^4 with
Q_2 = 5/pi and Q_3 = 2.1541870227086614782 (LAMMPS's literal constants).

Functions of ``r2`` (squared distances) are the engines' fast paths;
:func:`lucy_wfd_lammps` is Lucy's ``wfd`` in the operation order and with the
literal constants of LAMMPS's SPH pair styles, so that the reference engine
rounds as LAMMPS does.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError

LUCY_NORMALISATION = {1: 5.0 / 4.0, 2: 5.0 / math.pi, 3: 105.0 / (16.0 * math.pi)}
# The quartic's constants as sph/rhosum writes them (src/SPH/pair_sph_rhosum.cpp): 5/pi to 20 digits, whose double
# lies one unit in the last place below 5.0 / math.pi, and its 3D constant.
QUARTIC_NORMALISATION = {2: 1.5915494309189533576, 3: 2.1541870227086614782}
# LAMMPS's literal constants for Lucy's (1/r) dw/dr h^(d+4) (src/SPH/pair_sph_idealgas.cpp): 60/pi in 2D, 315/(4 pi) in 3D.
LUCY_WFD_LAMMPS = {2: 19.098593171027440292, 3: 25.066903536973515383}
KERNELS = ("lucy", "quartic")


def lucy_constant(h: float, dim: int = 2) -> float:
    """C_d / h^d: the value w(0)."""
    return LUCY_NORMALISATION[dim] / h**dim


def _inside(r, h: float):
    """(s = r/h, t = max(1 - s, 0)): t vanishes at and beyond h."""
    s = np.asarray(r) / h
    return s, np.maximum(1.0 - s, 0.0)


def lucy_weight(r, h: float, dim: int = 2):
    """w(r) for r >= 0 (array), zero beyond h."""
    s, t = _inside(r, h)
    return lucy_constant(h, dim) * (1.0 + 3.0 * s) * t**3


def lucy_dwdr(r, h: float, dim: int = 2):
    """dw/dr = -12 C_d/h^(d+1) (r/h)(1 - r/h)^2, zero beyond h."""
    s, t = _inside(r, h)
    return -12.0 * lucy_constant(h, dim) / h * s * t**2


def lucy_d2wdr2(r, h: float, dim: int = 2):
    """d2w/dr2 = -12 C_d/h^(d+2) (1 - r/h)(1 - 3 r/h), zero beyond h."""
    s, t = _inside(r, h)
    return -12.0 * lucy_constant(h, dim) / (h * h) * t * (1.0 - 3.0 * s)


def lucy_fscalar(r, h: float, dim: int = 2):
    """-(1/r) dw/dr = 12 C_d/h^(d+2) (1 - r/h)^2 for r < h, else 0."""
    _, t = _inside(r, h)
    return 12.0 * lucy_constant(h, dim) / (h * h) * t**2


def lucy_rsq(r2: np.ndarray, h: float, dim: int = 2) -> tuple[np.ndarray, float]:
    """(fscalar (M,), sum of w) for squared distances r2 (M,); pairs beyond h give 0.

    The formulas of :func:`lucy_fscalar` and :func:`lucy_weight`, arranged for speed
    (in place, no temporaries beyond two arrays): s = r/h, t = max(1 - s, 0),
    fscalar = 12 C/h^2 t^2, w = C (1 + 3 s) t^3.
    """
    c = lucy_constant(h, dim)
    s = np.sqrt(r2)
    s *= 1.0 / h
    t = 1.0 - s
    np.maximum(t, 0.0, out=t)
    fs = t * t
    s *= 3.0
    s += 1.0
    s *= t
    s *= fs  # (1 + 3s) t^3; np.dot would call multithreaded BLAS
    total = c * float(s.sum())
    fs *= 12.0 * c / (h * h)
    return fs, total


def lucy_wfd_lammps(r2: np.ndarray, h: float, dim: int) -> np.ndarray:
    """Lucy's (1/r) dw/dr = -12 C_d (h - r)^2 / h^(d+4), in LAMMPS's operation order for d = 2, 3."""
    w = np.clip(h - np.sqrt(r2), 0.0, None)
    ihsq = 1.0 / (h * h)
    if dim == 2:
        return -LUCY_WFD_LAMMPS[2] * w * w * ihsq * ihsq * ihsq
    if dim == 3:
        return -LUCY_WFD_LAMMPS[3] * w * w * ihsq * ihsq * ihsq * (1.0 / h)
    return -12.0 * LUCY_NORMALISATION[dim] * w * w / h ** (dim + 4)


def lucy_lepton(h: float, dim: int = 2) -> str:
    """Lucy's w(r) as a LAMMPS lepton expression, numbers written out (lepton reads 'pi' as 0)."""
    c = repr(float(lucy_constant(h, dim)))
    hh = repr(float(h))
    return f"{c}*(1+3*r/{hh})*(1-r/{hh})^3"


def quartic_weight_rsq(r2, h: float, dim: int = 2) -> np.ndarray:
    """The quartic kernel Q_d/h^d (1 - r^2/h^2)^4 for squared distances r2, zero beyond h.

    In the operation order of LAMMPS's sph/rhosum (t = 1 - r2 ihsq, squared twice), so that both engines round
    alike."""
    ihsq = 1.0 / (h * h)
    t = np.clip(1.0 - np.asarray(r2, float) * ihsq, 0.0, None)
    t = t * t
    t = t * t
    if dim == 3:
        return QUARTIC_NORMALISATION[3] * t * ihsq * (1.0 / h)
    return QUARTIC_NORMALISATION[dim] * t * ihsq


def quartic_wfd_rsq(r2, h: float, dim: int = 2) -> np.ndarray:
    """(1/r) dw/dr of the quartic kernel: -8 Q_d/h^(d+2) (1 - r^2/h^2)^3."""
    t = np.clip(1.0 - np.asarray(r2) / (h * h), 0.0, None)
    return -8.0 * QUARTIC_NORMALISATION[dim] / h ** (dim + 2) * t**3


def check_kernel(kind: str, dim: int) -> str | None:
    """Why ``kind`` cannot be used in ``dim`` dimensions, or None."""
    table = {"lucy": LUCY_NORMALISATION, "quartic": QUARTIC_NORMALISATION}.get(kind)
    if table is None:
        return f"unknown kernel {kind!r}; accepted: {', '.join(KERNELS)}"
    if dim not in table:
        return f"the {kind} kernel is defined here in {', '.join(f'{d}D' for d in table)} only, not {dim}D"
    return None


def kernel_w(kind: str, r2, h: float, dim: int) -> np.ndarray:
    """Kernel values for squared distances r2 (zero beyond h)."""
    bad = check_kernel(kind, dim)
    if bad:
        raise InputError(bad)
    if kind == "lucy":
        return lucy_weight(np.sqrt(np.asarray(r2)), h, dim)
    return quartic_weight_rsq(r2, h, dim)


def kernel_wfd(kind: str, r2, h: float, dim: int) -> np.ndarray:
    """(1/r) dw/dr for squared distances r2, finite at r = 0 and zero beyond h (Lucy: LAMMPS's rounding)."""
    bad = check_kernel(kind, dim)
    if bad:
        raise InputError(bad)
    if kind == "lucy":
        return lucy_wfd_lammps(np.asarray(r2), h, dim)
    return quartic_wfd_rsq(r2, h, dim)


def kernel_self(kind: str, h: float, dim: int) -> float:
    """w(0), the self term of a density sum."""
    return float(kernel_w(kind, np.array([0.0]), h, dim)[0])
