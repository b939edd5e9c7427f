"""Field homogeneity against fully mixed states (twoview.analysis.homogeneity; Hoover 2007, Fig. 6)."""

import numpy as np
import pytest

from twoview.analysis.homogeneity import field_homogeneity, relative_variance


def test_relative_variance_of_a_two_valued_field():
    # a field 4 on a quarter of the grid and 0 elsewhere: mean 1, mean square 4, so var/mean^2 = 4 - 1 = 3
    f = np.zeros((8, 8))
    f[:4, :4] = 4.0
    assert relative_variance(f) == pytest.approx(3.0, rel=1e-15)
    assert np.isnan(relative_variance(np.array([1.0, np.nan])))


def test_a_mixed_state_is_particle_noise():
    # a uniform random gas is itself a fully mixed state: its ratio is 1 up to the mixed states' spread
    rng = np.random.default_rng(7)
    n, side = 4096, 64.0
    x, v = rng.uniform(0, side, (n, 2)), rng.normal(size=(n, 2))
    out = field_homogeneity(x, v, 1.0, (0, 0), (side, side), 3.0, grid=32, realisations=8, seed=1)
    for k in ("rho", "ke"):
        r = out[k]
        assert r["ratio_sigma"] < 0.2  # the spread of a variance over M independent areas is ~sqrt(2 / M); M ~ 100-400
        assert abs(r["ratio"] - 1.0) < 4 * r["ratio_sigma"]


def test_a_filled_quarter_is_structure_and_a_crystal_is_quieter_than_noise():
    m, a = 32, 0.5  # the free expansion's start: a 32 x 32 lattice of spacing 1/2 in one quarter of a 32 x 32 box
    i, j = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
    quarter = np.column_stack([(i.ravel() + 0.5) * a, (j.ravel() + 0.5) * a])
    v = np.random.default_rng(0).normal(size=quarter.shape)
    out = field_homogeneity(quarter, v, 1.0, (0, 0), (32.0, 32.0), 3.0, grid=32, realisations=4)
    # var/mean^2 = 3 for a density 4 on a quarter and 0 elsewhere, lowered by the smoothing across the edges
    # (the Lucy kernel spreads each edge over ~h = 3, a tenth of the side): between 2.4 and 3
    assert 2.4 < out["rho"]["value"] < 3.0 and out["rho"]["ratio"] > 10
    # the same lattice over the whole box (spacing 1): the density is flat to the lattice-sum ripple
    i, j = np.meshgrid(np.arange(32), np.arange(32), indexing="ij")
    crystal = np.column_stack([i.ravel() + 0.5, j.ravel() + 0.5])
    out = field_homogeneity(crystal, v, 1.0, (0, 0), (32.0, 32.0), 3.0, grid=32, realisations=4)
    assert out["rho"]["ratio"] < 0.1
