"""The exact discrete-time theory of RK4 and Verlet (twoview.physics.linear_theory) against direct stepping."""

import numpy as np
import pytest

from twoview.engines.reference.steppers import rk4_step, verlet_step
from twoview.engines.reference.terms import Rates, State
from twoview.physics import linear_theory as lt


class Oscillator:
    """A rate function for the steppers: unit mass on a spring of frequency w."""

    velocity_dependent = False

    def __init__(self, w):
        self.w = w

    def rates(self, s):
        return Rates(force=-self.w * self.w * s.x, pe=0.5 * self.w * self.w * float(np.sum(s.x * s.x)))


def oscillator(w):
    return Oscillator(w)


def test_rk4_amplification_series():
    # |R(i y)|^2 = 1 - y^6/72 + y^8/576 (expand R = 1 - y^2/2 + y^4/24 + i (y - y^3/6)).
    y = np.linspace(0.0, 3.0, 31)
    assert np.allclose(np.abs(lt.rk4_amplification(1j * y)) ** 2, 1 - y**6 / 72 + y**8 / 576, rtol=0, atol=1e-13)


def test_rk4_stability_limit_is_2_sqrt2():
    # On the imaginary axis |R| = 1 exactly at y = 2 sqrt 2 (root of y^8/576 = y^6/72).
    y = lt.rk4_stability_limit()
    assert y == pytest.approx(2.0 * np.sqrt(2.0), rel=1e-15)
    assert abs(lt.rk4_amplification(1j * y)) == pytest.approx(1.0, abs=1e-14)
    assert abs(lt.rk4_amplification(1j * (y - 1e-3))) < 1.0 < abs(lt.rk4_amplification(1j * (y + 1e-3)))


@pytest.mark.parametrize("w,dt,steps", [(1.0, 0.1, 200), (0.7653668647301796, 0.32, 320), (2.0, 0.5, 50)])
def test_rk4_energy_ratio_matches_stepping(w, dt, steps):
    # Direct RK4 on one oscillator against E_n/E_0 = |R(i w dt)|^(2n); agreement to rounding.
    system = oscillator(w)
    s = State(np.array([[1.0]]), np.array([[0.3]]))
    e0 = 0.5 * (s.v[0, 0] ** 2 + w * w * s.x[0, 0] ** 2)
    r = system.rates(s)
    for _ in range(steps):
        s, r = rk4_step(s, r, dt, system, np.ones((1, 1)))
    measured = (0.5 * s.v[0, 0] ** 2 + r.pe) / e0
    expected = lt.rk4_energy_ratio([1.0], [0.3], np.array([[w * w]]), np.ones(1), dt, steps)
    assert measured == pytest.approx(float(expected), rel=1e-13)


@pytest.mark.parametrize("w,dt", [(1.0, 0.1), (2.0, 0.9), (0.5, 1.5)])
def test_verlet_conserves_shadow_energy(w, dt):
    # Velocity Verlet conserves K + Phi - dt^2/8 |F|^2/m exactly (to rounding) on a harmonic oscillator.
    system = oscillator(w)
    st = State(np.array([[1.0]]), np.array([[0.0]]))
    r = system.rates(st)
    shadow0 = lt.verlet_shadow_energy(0.0, r.pe, r.force, np.ones(1), dt)
    worst = 0.0
    for _ in range(500):
        st, r = verlet_step(st, r, dt, system, np.full((1, 1), 0.5 * dt))
        s = lt.verlet_shadow_energy(0.5 * st.v[0, 0] ** 2, r.pe, r.force, np.ones(1), dt)
        worst = max(worst, abs(s - shadow0) / shadow0)
    assert worst < 1e-13


def test_verlet_unstable_beyond_w_dt_2():
    # Linear stability of velocity Verlet: bounded for w dt < 2, exponential growth beyond.
    for dt, bounded in ((1.99, True), (2.01, False)):
        system = oscillator(1.0)
        st = State(np.array([[1.0]]), np.array([[0.0]]))
        r = system.rates(st)
        for _ in range(300):
            st, r = verlet_step(st, r, dt, system, np.full((1, 1), 0.5 * dt))
        assert (abs(st.x[0, 0]) < 100) == bounded


def test_modal_energies_sum_to_total():
    # Normal-mode energies of a random state of the 8-chain add up to K + Phi.
    from twoview.physics.chain import stiffness_matrix

    rng = np.random.default_rng(1)
    k = stiffness_matrix(8, 1.3)
    m = rng.uniform(0.5, 2.0, 8)
    u, v = rng.normal(size=8), rng.normal(size=8)
    e, _ = lt.modal_energies(u, v, k, m)
    assert e.sum() == pytest.approx(0.5 * np.sum(m * v * v) + 0.5 * u @ k @ u, rel=1e-13)
