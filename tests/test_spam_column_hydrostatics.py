"""The exact hydrostatic profile of a SPAM column with P = rho^3 - rho^2 (Hoover 2007, section VI)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from twoview.physics.spam_column import (bottom_pressure, column_depth, density_at_depth, hydrostatic_profile,
                                         mass_above)


@pytest.mark.parametrize("g", [0.01, 0.1, 0.5])
def test_profile_solves_the_hydrostatic_equation(g):
    # integrate dP/dz = -rho g with P = rho^3 - rho^2, i.e. d rho/ds = g rho / (3 rho^2 - 2 rho) = g / (3 rho - 2)
    # downwards from the free surface (rho = 1, where P = 0) numerically, and compare
    s = np.linspace(0.0, 30.0, 31)
    sol = solve_ivp(lambda _, r: g / (3.0 * r - 2.0), (0.0, 30.0), [1.0], t_eval=s, rtol=1e-12, atol=1e-14)
    assert np.allclose(density_at_depth(s, g), sol.y[0], rtol=1e-10, atol=0)
    assert density_at_depth(0.0, g) == 1.0  # the stress-free density at the surface


@pytest.mark.parametrize("mass, g", [(40.0, 0.1), (160.0, 0.02), (5.0, 0.5)])
def test_depth_carries_the_mass_and_the_floor_carries_the_weight(mass, g):
    d = column_depth(mass, g)
    # the mass above the floor, by quadrature of the profile
    assert quad(lambda s: float(density_at_depth(s, g)), 0.0, d, epsabs=0, epsrel=1e-13)[0] == \
        pytest.approx(mass, rel=1e-11)
    assert mass_above(d, g) == pytest.approx(mass, rel=1e-13)
    # the floor carries the weight: P(bottom) = M g (the integral of dP = -rho g dz)
    assert bottom_pressure(mass, g) == pytest.approx(mass * g, rel=1e-11)
    # the column is shorter than at rho = 1 everywhere, and denser at the bottom
    assert d < mass and density_at_depth(d, g) > 1.0


def test_profile_on_a_floor_and_above_the_surface():
    z = np.array([-1.0, 0.0, 10.0, 1e3])
    rho = hydrostatic_profile(z, 40.0, 0.1, floor=0.0)
    d = column_depth(40.0, 0.1)
    assert rho[0] == 0.0 and rho[3] == 0.0
    assert rho[1] == pytest.approx(float(density_at_depth(d, 0.1)), rel=1e-14)
    assert rho[2] == pytest.approx(float(density_at_depth(d - 10.0, 0.1)), rel=1e-14)


def test_bad_input():
    with pytest.raises(ValueError, match="must be positive"):
        column_depth(-1.0, 0.1)
    with pytest.raises(ValueError, match="must be positive"):
        column_depth(1.0, 0.0)
    with pytest.raises(ValueError, match="depth below the free surface"):
        density_at_depth(-0.5, 0.1)
