"""Hydrostatics of Hoover's SPAM column (2007, section VI): P = rho^3 - rho^2 in gravity g, free surface on top.

Equilibrium dP/dz = -rho g with dP = (3 rho^2 - 2 rho) d rho gives (3 rho - 2) d rho = -g dz, so

    (3/2) rho^2 - 2 rho = (3/2) rho_s^2 - 2 rho_s + g (z_top - z),

rho_s the density at the free surface z_top, where P = 0: rho_s = 1 (the stress-free density; rho = 0 is the
other root, the vacuum above).  Hence, at depth s = z_top - z,

    rho(s) = [2 + sqrt(1 + 6 g s)] / 3,         P(s) = rho^3 - rho^2,

which starts at 1 and grows like sqrt(s); the fluid is mechanically stable (dP/drho > 0) for rho > 2/3, so the
whole column is.  A column of mass M per unit width (2D: per unit length along x) resting on a floor at z = 0 has
depth D = z_top with M = Int_0^D rho ds = (2/3) D + [(1 + 6 g D)^(3/2) - 1] / (27 g).
"""

from __future__ import annotations

import numpy as np


def density_at_depth(depth, g: float) -> np.ndarray:
    """rho at depth s >= 0 below the free surface (array), for gravity g > 0."""
    s = np.asarray(depth, float)
    if np.any(s < 0):
        raise ValueError("depth below the free surface must be >= 0")
    return (2.0 + np.sqrt(1.0 + 6.0 * g * s)) / 3.0


def mass_above(depth: float, g: float) -> float:
    """Mass per unit width above depth D: Int_0^D rho ds."""
    return (2.0 / 3.0) * depth + ((1.0 + 6.0 * g * depth) ** 1.5 - 1.0) / (27.0 * g)


def column_depth(mass_per_width: float, g: float) -> float:
    """The depth D of a column of mass M per unit width: the root of mass_above(D) = M (increasing in D)."""
    if not (mass_per_width > 0 and g > 0):
        raise ValueError(f"mass per width and g must be positive, got {mass_per_width!r}, {g!r}")
    lo, hi = 0.0, 1.5 * mass_per_width  # rho >= 1 everywhere, so D <= M: the root is bracketed
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if mass_above(mid, g) < mass_per_width else (lo, mid)
        if hi - lo <= 1e-15 * hi:
            break
    return 0.5 * (lo + hi)


def hydrostatic_profile(z, mass_per_width: float, g: float, floor: float = 0.0) -> np.ndarray:
    """rho(z) of the equilibrated column on a floor at z = ``floor``; 0 above the free surface."""
    z = np.asarray(z, float)
    top = floor + column_depth(mass_per_width, g)
    rho = np.zeros_like(z)
    inside = (z >= floor) & (z <= top)
    rho[inside] = density_at_depth(top - z[inside], g)
    return rho


def bottom_pressure(mass_per_width: float, g: float) -> float:
    """P at the floor, which carries the column's weight: M g (and rho^3 - rho^2 of the bottom density)."""
    rho = float(density_at_depth(column_depth(mass_per_width, g), g))
    return rho**3 - rho**2
