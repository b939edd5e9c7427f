"""The chain builder and its physics (paper section II)."""

import numpy as np
import pytest

from twoview.errors import InputError
from twoview.scenes import load_scene
from twoview.physics import chain


def test_frequencies_of_the_eight_chain():
    # w_q = 2 sin(pi q / 8) for unit springs and masses: lowest 2 sin(pi/8) = 0.76537, highest 2.
    w = chain.frequencies(8, 1.0, 1.0)
    assert w[1] == pytest.approx(0.7653668647301796, rel=1e-15)
    assert w[4] == pytest.approx(2.0, rel=1e-15)


def test_default_scene_is_the_lowest_mode_at_rest():
    s = load_scene("chain")
    assert s.particles.n == 8 and s.dimension == 1
    assert np.all(s.particles.velocities == 0)
    u = s.particles.positions[:, 0] - (np.arange(8) + 0.5)
    assert np.allclose(u, 0.5 * np.cos(2 * np.pi * np.arange(8) / 8), atol=1e-15)
    assert s.run.steps == 10240 and s.run.integrator == "rk4"


def test_chain_forces_equal_hoover_equations():
    # Hoover: v_i' = x_{i-1} - 2 x_i + x_{i+1} (unit springs and masses) = -(K u)_i.
    rng = np.random.default_rng(0)
    u = rng.uniform(-0.3, 0.3, 8)
    x = (np.arange(8) + 0.5) + u
    f = chain.chain_forces(x, 8.0, 1.0, 1.0)
    assert np.allclose(f, np.roll(u, 1) - 2 * u + np.roll(u, -1), atol=1e-14)
    assert np.allclose(f, -chain.stiffness_matrix(8, 1.0) @ u, atol=1e-14)


def test_mode_all_superposes_every_mode():
    s = load_scene("chain", ["mode=all"])
    u = s.particles.positions[:, 0] - (np.arange(8) + 0.5)
    e, w = __import__("twoview.physics.linear_theory", fromlist=["x"]).modal_energies(
        u, np.zeros(8), chain.stiffness_matrix(8, 1.0), np.ones(8))
    excited = np.sort(np.round(w[e > 1e-12], 12))
    assert np.allclose(np.unique(excited), chain.frequencies(8, 1.0, 1.0)[1:5])
    assert np.max(np.abs(u)) == pytest.approx(0.5)


def test_crossing_amplitude_is_refused():
    with pytest.raises(InputError, match="too large"):
        load_scene("chain", ["mode=4", "amplitude=0.5"])
    with pytest.raises(InputError, match="1..4"):
        load_scene("chain", ["mode=5"])
