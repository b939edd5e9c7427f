"""The cold triangular lattice of Hoover's (2 - r^2)^8 potential: equation of state, sound speed, hydrostatics.

For a triangular lattice of nearest-neighbour distance a (density rho = 2/(sqrt 3 a^2)) only the six
nearest neighbours lie inside the range sqrt 2 when 0.82 < a < 1.41 (the next shell is at sqrt 3 a).  The
2D virial pressure at T = 0 is then P = -(rho/4) 6 a phi'(a) = -(3/2) rho a phi'(a), zero at a = 1, the
stress-free density sqrt(4/3).  The sound speed is c = sqrt(dP/drho) there (Hoover 2007, section V:
"c ~ 9").  A column of mass M per unit width in gravity g, supported below, has bottom pressure M g; with
dP = -rho g dy its height is H = (1/g) Int_{rho_s}^{rho_b} P'(rho)/rho d rho (P(rho_b) = M g).
"""

from __future__ import annotations

import math

from .potentials import Poly8

RHO_STRESS_FREE = 2.0 / math.sqrt(3.0)  # sqrt(4/3)


def spacing(rho: float) -> float:
    return math.sqrt(2.0 / (math.sqrt(3.0) * rho))


def lattice_pressure(rho: float) -> float:
    """Cold pressure of the triangular lattice at density rho (six neighbours)."""
    a = spacing(rho)
    dphi = -float(Poly8().force(a))  # phi'(a)
    return -1.5 * rho * a * dphi


def lattice_sound_speed(rho: float = RHO_STRESS_FREE, drho: float = 1e-5) -> float:
    """c = sqrt(dP/drho) by central difference (the EOS is smooth there)."""
    return math.sqrt((lattice_pressure(rho + drho) - lattice_pressure(rho - drho)) / (2 * drho))


def hydrostatic_height(mass_per_width: float, g: float) -> dict:
    """Height and bottom density of a cold lattice column carrying its own weight (top at rho_s, P = 0)."""
    from scipy.integrate import quad
    from scipy.optimize import brentq

    p_bottom = mass_per_width * g
    rho_b = brentq(lambda r: lattice_pressure(r) - p_bottom, RHO_STRESS_FREE, 2.5)
    dp = lambda r: (lattice_pressure(r + 1e-6) - lattice_pressure(r - 1e-6)) / 2e-6  # noqa: E731
    h = quad(lambda r: dp(r) / r, RHO_STRESS_FREE, rho_b)[0] / g
    return {"height": h, "bottom_density": rho_b, "bottom_pressure": p_bottom,
            "uncompressed_height": mass_per_width / RHO_STRESS_FREE}
