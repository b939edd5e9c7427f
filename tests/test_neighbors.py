"""pairs_within (cell list) against an O(N^2) brute-force minimum-image search."""

import itertools

import numpy as np
import pytest

from twoview.neighbors import pairs_within


def brute_pairs(x, lo, hi, periodic, cutoff):
    """Every pair i < j checked directly; same dvec/r formulas as the cell list."""
    x = np.asarray(x, dtype=np.float64)
    n, d = x.shape
    box = np.asarray(hi, float) - np.asarray(lo, float)
    i, j = np.triu_indices(n, k=1)
    dvec = x[i] - x[j]
    for a in range(d):
        if periodic[a]:
            dvec[:, a] -= box[a] * np.round(dvec[:, a] / box[a])
    r = np.sqrt(np.sum(dvec * dvec, axis=1))
    near = r < cutoff
    return i[near], j[near], dvec[near], r[near]


def check(x, lo, hi, periodic, cutoff):
    """Assert identical pair lists and dvec, r agreeing to 1e-12; return M."""
    i, j, dvec, r = pairs_within(x, lo, hi, periodic, cutoff)
    bi, bj, bd, br = brute_pairs(x, lo, hi, periodic, cutoff)
    d = np.asarray(x).shape[1]
    assert i.dtype == np.int64 and j.dtype == np.int64
    assert dvec.dtype == np.float64 and r.dtype == np.float64
    assert dvec.shape == (i.size, d) and r.shape == i.shape == j.shape
    assert np.all(i < j)
    key = i * max(len(x), 1) + j
    assert np.all(np.diff(key) > 0), "pairs not sorted by (i, j) or duplicated"
    assert set(zip(i.tolist(), j.tolist())) == set(zip(bi.tolist(), bj.tolist()))
    np.testing.assert_array_equal(i, bi)
    np.testing.assert_array_equal(j, bj)
    np.testing.assert_allclose(dvec, bd, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r, br, rtol=0, atol=1e-12)
    return i.size


PERIODICITIES = {
    d: [p for p in itertools.product([True, False], repeat=d)] for d in (1, 2, 3)
}
CASES = [(d, p) for d in (1, 2, 3) for p in PERIODICITIES[d]]


def case_id(c):
    """e.g. '3d-PPO': 3D, periodic x and y, open z."""
    return f"{c[0]}d-" + "".join("P" if p else "O" for p in c[1])


@pytest.mark.parametrize("d,periodic", CASES, ids=[case_id(c) for c in CASES])
@pytest.mark.parametrize("n", [3, 50, 400])
def test_random(d, periodic, n):
    rng = np.random.default_rng(1000 * d + n + sum(periodic))
    lo = rng.uniform(-5, 5, d)
    hi = lo + rng.uniform(6.5, 12.0, d)
    x = lo + rng.random((n, d)) * (hi - lo)
    total = sum(check(x, lo, hi, periodic, c) for c in (0.7, 1.5, 3.0))
    if n == 400:
        assert total > 0


@pytest.mark.parametrize("d,periodic", CASES, ids=[case_id(c) for c in CASES])
@pytest.mark.parametrize("ncut", [2.0, 3.0, 4.0, 2.5, 3.5])
def test_small_boxes(d, periodic, ncut):
    """Boxes exactly 2, 3, 4 (and 2.5, 3.5) cutoffs long along every axis."""
    rng = np.random.default_rng(int(10 * ncut) + d)
    cutoff = 1.25
    lo = np.full(d, -0.5)
    hi = lo + ncut * cutoff
    x = lo + rng.random((150, d)) * (hi - lo)
    check(x, lo, hi, periodic, cutoff)


@pytest.mark.parametrize("d,periodic", CASES, ids=[case_id(c) for c in CASES])
@pytest.mark.parametrize("ncut", [2, 3, 4, 7])
def test_particles_on_cell_boundaries(d, periodic, ncut):
    """Lattices on multiples of the cutoff and of cutoff/2, and with spacing a
    hair below the cutoff, so particles sit on (and just off) cell faces."""
    cutoff = 1.0
    lo = np.zeros(d)
    hi = lo + ncut * cutoff
    for spacing in (cutoff, cutoff / 2, cutoff * (1 - 1e-12), cutoff / 3):
        k = np.arange(int(np.floor(ncut * cutoff / spacing + 1e-9)))
        if k.size**d > 4000:  # keep the brute force cheap
            continue
        grid = np.stack(np.meshgrid(*([k * spacing] * d), indexing="ij"), -1)
        x = grid.reshape(-1, d) + lo
        if not all(periodic):  # on open axes also put particles on the far face
            x = np.concatenate([x, hi[None, :].copy()])
        m = check(x, lo, hi, periodic, cutoff)
        if spacing < cutoff:
            assert m > 0


PCASES = [c for c in CASES if any(c[1])]


@pytest.mark.parametrize("d,periodic", PCASES, ids=[case_id(c) for c in PCASES])
def test_outside_box_on_periodic_axes(d, periodic):
    rng = np.random.default_rng(7 + d)
    lo, hi = np.full(d, 1.0), np.full(d, 9.0)
    x0 = lo + rng.random((300, d)) * (hi - lo)
    shift = rng.integers(-20, 21, (300, d)) * (hi - lo) * np.asarray(periodic)
    x = x0 + shift
    x[:5] = np.where(periodic, hi, x[:5])  # exactly on the upper face
    x[5:10] = np.where(periodic, lo - (hi - lo), x[5:10])
    check(x, lo, hi, periodic, 1.7)
    # Same pairs as the wrapped configuration.
    i, j, _, r = pairs_within(x, lo, hi, periodic, 1.7)
    wrapped = np.where(periodic, lo + np.mod(x - lo, hi - lo), x)
    wi, wj, _, wr = pairs_within(wrapped, lo, hi, periodic, 1.7)
    np.testing.assert_array_equal(i, wi)
    np.testing.assert_array_equal(j, wj)
    np.testing.assert_allclose(r, wr, rtol=0, atol=1e-12)


@pytest.mark.parametrize("d,periodic", CASES, ids=[case_id(c) for c in CASES])
def test_open_axes_anywhere(d, periodic):
    """On open axes particles may lie far outside [lo, hi), sparsely."""
    rng = np.random.default_rng(3 + d)
    lo, hi = np.zeros(d), np.full(d, 5.0)
    x = lo + rng.random((200, d)) * (hi - lo)
    x[:3] = np.where(periodic, x[:3], [[-1e4], [3e5], [2e5 + 0.5]])
    x[3] = np.where(periodic, x[3], x[2] + 0.25)  # a close pair far away
    m = check(x, lo, hi, periodic, 1.0)
    assert m > 0


@pytest.mark.parametrize("d,periodic", CASES, ids=[case_id(c) for c in CASES])
def test_tiny_n(d, periodic):
    lo, hi = np.zeros(d), np.full(d, 10.0)
    for n in (0, 1):
        i, j, dvec, r = pairs_within(np.zeros((n, d)) + 3.0, lo, hi, periodic, 2.0)
        assert i.shape == j.shape == r.shape == (0,) and dvec.shape == (0, d)
        assert i.dtype == np.int64
        check(np.zeros((n, d)) + 3.0, lo, hi, periodic, 2.0)
    near = np.array([np.full(d, 0.5), np.full(d, 9.5)])  # close via periodic image
    far = np.array([np.full(d, 2.0), np.full(d, 7.0)])
    for x in (near, far):
        check(x, lo, hi, periodic, 2.0)
    m = check(near, lo, hi, periodic, 2.0)
    assert m == (1 if all(periodic) else 0)


@pytest.mark.parametrize("d,periodic", CASES, ids=[case_id(c) for c in CASES])
def test_coincident(d, periodic):
    rng = np.random.default_rng(11 + d)
    lo, hi = np.zeros(d), np.full(d, 6.0)
    x = lo + rng.random((60, d)) * (hi - lo)
    x[10:20] = x[0]  # a stack of 11 identical positions
    x[30] = x[29]
    x[40] = np.where(periodic, x[41] + (hi - lo), x[41])  # coincident image
    i, j, dvec, r = pairs_within(x, lo, hi, periodic, 1.0)
    zero = set(zip(i[r == 0].tolist(), j[r == 0].tolist()))
    stack = [0] + list(range(10, 20))
    assert set(itertools.combinations(stack, 2)) <= zero
    assert (29, 30) in zero
    assert np.all(dvec[r == 0] == 0.0)
    check(x, lo, hi, periodic, 1.0)
    two = np.zeros((2, d)) + 1.0
    i, j, dvec, r = pairs_within(two, lo, hi, periodic, 1.0)
    assert i.tolist() == [0] and j.tolist() == [1] and r.tolist() == [0.0]


@pytest.mark.parametrize("d", [1, 2, 3])
def test_cutoff_too_large_for_periodic_box(d):
    lo, hi = np.zeros(d), np.full(d, 10.0)
    hi[-1] = 3.9
    x = np.random.default_rng(0).random((20, d)) * 3.0
    periodic = [True] * d
    with pytest.raises(ValueError, match="below half the box length"):
        pairs_within(x, lo, hi, periodic, 2.0)
    check(x, lo, hi, periodic, 1.95)  # just below half: fine
    check(x, lo, hi, [True] * (d - 1) + [False], 2.0)  # open axis: no limit
    with pytest.raises(ValueError):
        pairs_within(x, lo, hi, periodic, 0.0)


def test_deterministic():
    rng = np.random.default_rng(5)
    x = rng.random((500, 3)) * 8.0
    a = pairs_within(x, [0, 0, 0], [8, 8, 8], [True, False, True], 1.3)
    b = pairs_within(x.copy(), [0, 0, 0], [8, 8, 8], [True, False, True], 1.3)
    for u, v in zip(a, b):
        np.testing.assert_array_equal(u, v)


@pytest.mark.parametrize("periodic", [True, False])
def test_rounding_at_cell_faces(periodic):
    """Box an integer number of cutoffs long (to rounding), a particle within a
    few ulps of a cell face and a partner one ulp short of the cutoff away: a
    grid whose cells are exactly one cutoff wide can put them two cells apart."""
    rng = np.random.default_rng(0)
    found = 0
    for _ in range(3000):
        c = rng.uniform(0.05, 3)
        n = int(rng.integers(3, 8))
        L = c * n * (1 - rng.integers(0, 4) * 1.1e-16)
        lo = rng.uniform(-10, 10)
        a = lo + rng.integers(1, n) * L / n + rng.integers(-3, 4) * 1e-16 * abs(lo + L)
        b = np.nextafter(a + c, -np.inf)
        if np.floor(L / c) < n or not abs(b - a) < c:
            continue
        found += check(np.array([[a], [b]]), [lo], [lo + L], [periodic], c)
    assert found > 300
