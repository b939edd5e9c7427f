"""The exact solutions of the elastic-plastic solid (twoview.physics.solid_theory) and the ball-plate contact energy
(twoview.physics.solid_contact): hand values in both branches of uniaxial strain, in tension and in compression,
the limits of the inputs, and the contact energy of two balls.  Every expected number is derived in a comment from
the module docstrings' formulas (3D isotropic moduli, uniaxial strain of a hypoelastic perfectly plastic von Mises
material, the Hertz law phi = (k / 2.5)(rc - r)^2.5), never taken from the code's output.

(tests/test_penetration_analysis.py covers E = 1, nu = 1/4, the yield point and the plastic branch in compression;
tests/test_penetration_scene.py the contact force and the one-ball energy.)"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from twoview.physics.solid_contact import contact_energy
from twoview.physics.solid_theory import elastic_constants, uniaxial_strain_stress, wave_speeds
from twoview.scene.model import Particles
from twoview.scenes import load_scene

# E = 1, nu = 1/4: G = E / (2 (1 + nu)) = 0.4, K = E / (3 (1 - 2 nu)) = 2/3, lambda = E nu / ((1 + nu)(1 - 2 nu))
# = 0.4, M = K + 4G/3 = 1.2; Y = 0.01: eps_y = Y / (2G) = 0.0125
E, NU, Y = 1.0, 0.25, 0.01
G, K, LAM, M = 0.4, 2.0 / 3.0, 0.4, 1.2
EPS_Y = 0.0125


# ------------------------------------------------------------------------------------------------- moduli

def test_moduli_of_an_auxetic_material():
    # nu = -1/2 (allowed: -1 < nu < 1/2), E = 1: G = 1 / (2 * 0.5) = 1, K = 1 / (3 * 2) = 1/6,
    # lambda = -0.5 / (0.5 * 2) = -0.5, M = K + 4G/3 = 1/6 + 4/3 = 1.5 = lambda + 2G
    c = elastic_constants(1.0, -0.5)
    assert c["shear"] == pytest.approx(1.0, rel=1e-15) and c["bulk"] == pytest.approx(1 / 6, rel=1e-15)
    assert c["lame_lambda"] == pytest.approx(-0.5, rel=1e-15) and c["m_modulus"] == pytest.approx(1.5, rel=1e-15)
    # rho = 1.5: c_p = sqrt(1.5 / 1.5) = 1, c_s = sqrt(1 / 1.5)
    cp, cs = wave_speeds(1.0, -0.5, 1.5)
    assert cp == pytest.approx(1.0, rel=1e-15) and cs == pytest.approx(math.sqrt(2 / 3), rel=1e-15)


@pytest.mark.parametrize("youngs,poisson", [(0.0, 0.25), (-1.0, 0.25), (1.0, -1.0), (1.0, -1.5), (1.0, 0.5)])
def test_moduli_outside_the_physical_range_are_refused(youngs, poisson):
    # E > 0 and -1 < nu < 1/2 (nu = -1: G infinite; nu = 1/2: K infinite)
    with pytest.raises(ValueError, match=r"need youngs > 0 and -1 < poisson < 1/2"):
        elastic_constants(youngs, poisson)


@pytest.mark.parametrize("density", [0.0, -1.0])
def test_wave_speeds_need_a_positive_density(density):
    with pytest.raises(ValueError, match="density must be positive"):
        wave_speeds(E, NU, density)


# ------------------------------------------------------------------------------------------- uniaxial strain

def at_strain(eps, rate):
    """The time at which v_x = rate X reaches the log strain eps: 1 + rate t = exp(eps)."""
    return math.expm1(eps) / rate


def test_uniaxial_strain_in_tension_both_branches():
    rate = 1.0  # any non-zero rate: only the strain ln(1 + rate t) matters
    # elastic, eps = 0.01 < eps_y: sxx = M eps = 0.012, syy = szz = lambda eps = 0.004,
    # seq = 2 G |eps| = 0.008, ep = 0
    s = uniaxial_strain_stress(np.array([at_strain(0.01, rate)]), rate, E, NU, Y)
    assert s["strain"][0] == pytest.approx(0.01, rel=1e-13)
    assert s["sxx"][0] == pytest.approx(0.012, rel=1e-12) and s["syy"][0] == pytest.approx(0.004, rel=1e-12)
    assert s["szz"][0] == pytest.approx(0.004, rel=1e-12) and s["seq"][0] == pytest.approx(0.008, rel=1e-12)
    assert s["ep"][0] == 0.0
    assert s["strain_yield"] == pytest.approx(EPS_Y, rel=1e-15)  # Y / (2G)
    # plastic, eps = 0.03 > eps_y: sxx = K eps + (2/3) Y = 0.02 + 0.0066667, syy = szz = K eps - Y/3 = 0.02 - 0.0033333,
    # seq = Y on the surface, ep = (2/3)(|eps| - eps_y) = (2/3)(0.0175)
    p = uniaxial_strain_stress(np.array([at_strain(0.03, rate)]), rate, E, NU, Y)
    assert p["sxx"][0] == pytest.approx(0.02 + 0.02 / 3, rel=1e-12)
    assert p["syy"][0] == pytest.approx(0.02 - 0.01 / 3, rel=1e-12) and p["szz"][0] == p["syy"][0]
    assert p["seq"][0] == pytest.approx(Y, rel=1e-12) and p["ep"][0] == pytest.approx(2 / 3 * 0.0175, rel=1e-12)


def test_uniaxial_strain_in_compression_elastic_branch_and_the_start():
    rate = -0.01
    # t = 0: no strain, no stress
    s = uniaxial_strain_stress(np.array([0.0, at_strain(-0.01, rate)]), rate, E, NU, Y)
    assert s["strain"][0] == 0.0 and s["sxx"][0] == 0.0 and s["seq"][0] == 0.0 and s["ep"][0] == 0.0
    # eps = -0.01: sxx = M eps = -0.012, syy = lambda eps = -0.004, seq = 2 G |eps| = 0.008 (positive), ep = 0
    assert s["sxx"][1] == pytest.approx(-0.012, rel=1e-12) and s["syy"][1] == pytest.approx(-0.004, rel=1e-12)
    assert s["seq"][1] == pytest.approx(0.008, rel=1e-12) and s["ep"][1] == 0.0


def test_uniaxial_strain_refuses_negative_times_and_collapse():
    with pytest.raises(ValueError, match="times must be >= 0"):
        uniaxial_strain_stress(np.array([0.0, -1.0]), 0.01, E, NU, Y)  # 1 + rate t = 0.99 > 0: the time is the fault
    # rate = -0.5, t = 2: 1 + rate t = 0 exactly, total collapse (ln 0)
    with pytest.raises(ValueError, match="the material has collapsed"):
        uniaxial_strain_stress(np.array([2.0]), -0.5, E, NU, Y)


@pytest.mark.parametrize("rate", [0.0, math.inf, -math.inf, math.nan])
def test_uniaxial_strain_needs_a_finite_non_zero_rate(rate):
    with pytest.raises(ValueError, match="rate must be finite and non-zero"):
        uniaxial_strain_stress(np.array([0.0]), rate, E, NU, Y)


@pytest.mark.parametrize("yield_stress", [0.0, -0.01])
def test_uniaxial_strain_needs_a_positive_yield_stress(yield_stress):
    with pytest.raises(ValueError, match="yield_stress must be positive"):
        uniaxial_strain_stress(np.array([0.0]), 0.01, E, NU, yield_stress)


# ----------------------------------------------------------------------------------------------- contact energy

SMALL = ["half_width=10", "thickness=2", "spacing=1", "ball_radius=2", "gap=0.05"]


def phi(r, k, rc):
    """The Hertz law of the module docstring, by hand: (k / 2.5)(rc - r)^2.5 for r < rc."""
    return (k / 2.5) * (rc - r) ** 2.5 if r < rc else 0.0


def test_contact_energy_of_two_balls_is_the_sum_of_their_energies():
    # The small plate: cells of side 1 tiling [-10, 10] x [-2, 0] (particles at (i + 1/2, -1/2), (i + 1/2, -3/2)),
    # ball radius 2, rc = R + s/2 = 2.5, k = 10 E / sqrt(s) = 250.  Ball 1 at (0, 1.5): the particles
    # (+-0.5, -0.5) at r = sqrt(0.25 + 4) are inside rc; (+-1.5, -0.5) at sqrt(2.25 + 4) = 2.5 = rc are not.
    # Ball 2 at (6, 1): (5.5, -0.5), (6.5, -0.5) at sqrt(0.25 + 2.25) = sqrt(2.5); (4.5, -0.5), (7.5, -0.5) at
    # sqrt(2.25 + 2.25) = sqrt(4.5) = 2.121; (3.5, -0.5) at sqrt(6.25 + 2.25) = 2.92 and (5.5, -1.5) at
    # sqrt(0.25 + 6.25) = 2.55 are beyond rc.  The balls do not act on each other.
    scene = load_scene("penetration", SMALL)
    ball = next(o for o in scene.interactions if o.kind == "ball_contact")
    k, rc = ball.stiffness, ball.cutoff
    assert (k, rc) == (250.0, 2.5)
    p = scene.particles
    x = np.vstack([p.positions[:-1], [[0.0, 1.5], [6.0, 1.0]]])
    v = np.zeros_like(x)
    m = np.r_[p.masses, p.masses[-1]]
    types = np.r_[p.types, ball.type]
    two = dataclasses.replace(scene, particles=Particles.create(x, v, m, types=types))
    one = 2 * phi(math.sqrt(4.25), k, rc)
    other = 2 * phi(math.sqrt(2.5), k, rc) + 2 * phi(math.sqrt(4.5), k, rc)
    assert contact_energy(two) == pytest.approx(one + other, rel=1e-13)


def test_contact_energy_without_a_ball_or_without_a_solid_is_zero():
    # solid-block: the solid, no ball; chain: neither (harmonic bonds only)
    assert contact_energy(load_scene("solid-block", ["case=uniaxial", "size=24", "width=3", "spacing=1"])) == 0.0
    assert contact_energy(load_scene("chain")) == 0.0
