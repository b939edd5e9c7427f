"""Sound waves of smooth particles on a lattice: why SPH at a fixed number of neighbours does not converge.

Linearise the smooth-particle equations LAMMPS's SPH package integrates
(summation density rho_i = m sum_j w(x_ij), self term included; the motion
equation with (P/rho^2)_i + (P/rho^2)_j; the symmetric energy equation, which
is isentropic to first order) about a uniform 1D lattice of spacing D.  A
displacement A exp(i(k x - omega t)) obeys (Monaghan 2005, Rep. Prog. Phys.
68, 1703, section 3.7; Morris 1996)

    omega^2 = (2 m P / rho^2) sum_{j != 0} (1 - cos k x_j) w''(x_j)
              + (m / rho)^2 (c^2 - 2 P / rho) [sum_j sin(k x_j) w'(x_j)]^2,

x_j = j D, c^2 = gamma P / rho.  The sums are quadratures of the continuum
integrals that make omega = c k; on a lattice with few points inside the
kernel they are not.  For long waves

    omega^2 / (c k)^2 = 1 + (2 / gamma) (S2 - 1) + (1 - 2 / gamma) (S1^2 - 1),
    S1 = (m/rho) sum_j x_j w'(x_j) -> -1,   S2 = (m/rho) sum_{j>0} x_j^2 w''(x_j) -> 1,

with m/rho = 1 / sum_j w(x_j) on the lattice.  For Lucy's kernel S2 is far from
1 at h/D of 3 or 4 (0.74 at h/D = 3, 0.85 at 4) and swings with h/D: the
effective sound speed of the discrete system is 0.89 c at h/D = 4 and 1.08 c at
h/D = 3.4.  With a fixed kernel range h, h/D = h rho / m varies with the
density, so an expansion fan, whose wave speed is u - c(rho), is drawn with the
wrong and non-monotonic speeds: shelves appear in the fan at the same place
at every resolution with the same h/D.  The error falls only as h/D grows,
S2 - 1 ~ (D/h)^2 (Zhu, Hernquist & Li 2015, ApJ 800, 6: SPH converges when
both h -> 0 and the neighbour number -> infinity).
"""

from __future__ import annotations

import math

import numpy as np

from .kernels import LUCY_NORMALISATION


def _lucy_1d(x: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lucy's 1D weight and its first two derivatives at x >= 0 (zero beyond h)."""
    c = LUCY_NORMALISATION[1] / h
    s = np.asarray(x, float) / h
    t = np.clip(1.0 - s, 0.0, None)
    w = c * (1.0 + 3.0 * s) * t**3
    w1 = -12.0 * c / h * s * t**2
    w2 = np.where(s < 1.0, -12.0 * c / (h * h) * t * (1.0 - 3.0 * s), 0.0)
    return w, w1, w2


def lattice_sums(h_over_spacing: float) -> tuple[float, float]:
    """(S1, S2) of Lucy's kernel on a 1D lattice with h / D = ``h_over_spacing`` (continuum: -1, 1)."""
    if not h_over_spacing > 0:
        raise ValueError(f"h / spacing must be positive, got {h_over_spacing}")
    d = 1.0 / h_over_spacing  # h = 1
    x = d * np.arange(1, int(math.ceil(h_over_spacing)) + 1)
    w, w1, w2 = _lucy_1d(x, 1.0)
    volume = 1.0 / (_lucy_1d(np.zeros(1), 1.0)[0][0] + 2.0 * w.sum())  # m / rho in units of h
    return float(2.0 * volume * np.sum(x * w1)), float(volume * np.sum(x * x * w2))


def sound_speed_factor(h_over_spacing: float, gamma: float = 1.4) -> float:
    """omega / (c k) for long waves of smooth particles on a 1D lattice (1 in the continuum)."""
    s1, s2 = lattice_sums(h_over_spacing)
    return math.sqrt(1.0 + (2.0 / gamma) * (s2 - 1.0) + (1.0 - 2.0 / gamma) * (s1 * s1 - 1.0))


def dispersion(k: float, spacing: float, h: float, rho: float, pressure: float, gamma: float = 1.4) -> float:
    """omega(k) of the 1D lattice of smooth particles (the formula of the module docstring), rho its lattice density."""
    x = spacing * np.arange(1, int(math.ceil(h / spacing)) + 1)
    w, w1, w2 = _lucy_1d(x, h)
    volume = 1.0 / (_lucy_1d(np.zeros(1), h)[0][0] + 2.0 * w.sum())  # m / rho
    c2 = gamma * pressure / rho
    first = 2.0 * (pressure / rho) * volume * 2.0 * np.sum((1.0 - np.cos(k * x)) * w2)
    second = (c2 - 2.0 * pressure / rho) * (volume * 2.0 * np.sum(np.sin(k * x) * w1)) ** 2
    return math.sqrt(first + second)
