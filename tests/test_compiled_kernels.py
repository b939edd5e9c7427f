"""The compiled pair kernels (twoview.engines.reference.compiled) against the NumPy path they replace.

Expected values come from the NumPy path (twoview.neighbors.pairs_within, terms.PairTerm with
TWOVIEW_KERNELS=numpy) or from exact arithmetic, never from the compiled code.
"""

import itertools

import numpy as np
import pytest

from twoview.engines.reference import checkpoint, compiled
from twoview.engines.reference.terms import PairTerm, Rates, State
from twoview.neighbors import VerletList, pairs_within
from twoview.scene.model import Box, PairPotential
from twoview.space import image_shift

PERIODICITIES = [(d, p) for d in (1, 2, 3) for p in itertools.product([True, False], repeat=d)]


def case_id(c):
    return f"{c[0]}d-" + "".join("P" if p else "O" for p in c[1])


def test_active_follows_the_environment(monkeypatch):
    monkeypatch.setenv("TWOVIEW_KERNELS", "numpy")
    assert compiled.active() == "numpy"
    assert type(compiled.verlet_list((0, 0), (10, 10), (True, True), 1.0)) is VerletList
    monkeypatch.delenv("TWOVIEW_KERNELS")
    assert compiled.active() == ("numba" if compiled.available() else "numpy")


def test_without_numba_everything_takes_the_numpy_path(monkeypatch):
    monkeypatch.delenv("TWOVIEW_KERNELS", raising=False)
    monkeypatch.setattr(compiled, "numba", None)
    assert compiled.active() == "numpy" and not compiled.available()
    assert type(compiled.verlet_list((0, 0), (10, 10), (True, True), 1.0, kernels="numba")) is VerletList
    pair = PairPotential("lucy", (("h", 3.0), ("dim", 2)), 3.0)
    term = PairTerm(pair, Box((0.0, 0.0), (20.0, 20.0), (True, True)), np.ones(10))
    assert term.kernels == "numpy" and type(term.list) is VerletList


def test_a_python_without_numba_runs_the_pair_sums(tmp_path):
    """numba made unimportable in a fresh interpreter: the module loads, the NumPy path runs, and the forces of
    two particles are Lucy's (the exact formula, as in test_lucy_forces_of_a_pair_by_hand)."""
    import subprocess
    import sys

    code = (
        "import sys; sys.modules['numba'] = None\n"
        "import numpy as np\n"
        "from twoview.engines.reference import compiled\n"
        "from twoview.engines.reference.terms import PairTerm, Rates, State\n"
        "from twoview.scene.model import Box, PairPotential\n"
        "assert compiled.active() == 'numpy' and not compiled.available()\n"
        "t = PairTerm(PairPotential('lucy', (('h', 3.0), ('dim', 2)), 3.0), Box((0.0, 0.0), (20.0, 20.0), "
        "(True, True)), np.ones(2))\n"
        "x = np.array([[0.5, 7.0], [19.0, 7.0]])\n"
        "acc = Rates(force=np.zeros_like(x)); t.add(State(x, np.zeros_like(x)), acc)\n"
        "print(t.kernels, repr(float(acc.force[0, 0])))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    kernels, f0 = out.stdout.split()
    assert kernels == "numpy"
    assert float(f0) == pytest.approx(12 * 5 / np.pi / 3.0**4 * 0.5**2 * 1.5, rel=1e-14)


def test_a_signal_taken_inside_a_kernel_call_stops_the_run_as_itself():
    """A Ctrl-C (or the SIGTERM handler's exception) raised while numba runs its own Python helpers reaches
    the caller as a SystemError chained to it: the kernels' callers raise the interrupt itself."""

    class Terminated(KeyboardInterrupt):
        pass

    def kernel():
        try:
            raise Terminated()
        except KeyboardInterrupt as err:
            raise SystemError("returned a result with an exception set") from err

    with pytest.raises(Terminated):
        compiled._call(kernel)

    def broken():
        raise SystemError("not an interrupt")

    with pytest.raises(SystemError, match="not an interrupt"):
        compiled._call(broken)


def configuration(rng, d, periodic, n, cutoff=1.5):
    """Random positions in a box of 6.5 to 12 lengths, with particles displaced by whole periods (outside the
    box) along the periodic axes, one coincident pair and one pair exactly a cutoff apart along axis 0."""
    lo = rng.uniform(-5, 5, d)
    hi = lo + rng.uniform(6.5, 12.0, d)
    x = lo + rng.random((n, d)) * (hi - lo)
    out = rng.integers(-3, 4, (n // 5, d)) * np.asarray(periodic)
    x[: n // 5] += out * (hi - lo)
    if n >= 10:
        x[n // 2] = x[n // 3]  # r = 0
        x[n // 2 + 1] = x[n // 3 + 1]
        x[n // 2 + 1, 0] += cutoff  # r = cutoff exactly (not a pair: pairs are strictly closer)
    return x, lo, hi


def compiled_pairs(x, lo, hi, periodic, cutoff):
    offsets, partners, images = compiled.pair_rows(x, lo, hi, periodic, cutoff)
    i, j = compiled.rows_to_pairs(offsets, partners)
    return i, j, np.asarray(images, float)


@pytest.mark.parametrize("d,periodic", PERIODICITIES, ids=[case_id(c) for c in PERIODICITIES])
@pytest.mark.parametrize("n", [2, 60, 500])
def test_compiled_build_gives_the_pairs_of_pairs_within(d, periodic, n):
    pytest.importorskip("numba")
    rng = np.random.default_rng(100 * d + n + 7 * sum(periodic))
    for cutoff in (0.7, 1.5, 3.0):
        x, lo, hi = configuration(rng, d, periodic, n, cutoff)
        bi, bj, bd, _ = pairs_within(x, lo, hi, periodic, cutoff)
        i, j, q = compiled_pairs(x, lo, hi, periodic, cutoff)
        np.testing.assert_array_equal(i, bi)
        np.testing.assert_array_equal(j, bj)
        # the image each pair is listed with is the shift of twoview.space.image_shift (VerletList's), exactly
        lengths = hi - lo
        np.testing.assert_array_equal(q * lengths, image_shift(x[bi] - x[bj], lengths, periodic))
        if n == 500:
            assert len(i) > 0


@pytest.mark.parametrize("d,periodic", PERIODICITIES, ids=[case_id(c) for c in PERIODICITIES])
@pytest.mark.parametrize("ncut", [2.0, 2.5, 3.0, 4.0, 5.0])
def test_compiled_build_in_small_boxes(d, periodic, ncut):
    """Boxes exactly 2 to 5 list ranges long along every axis: periodic axes of 1 to 10 cells."""
    pytest.importorskip("numba")
    rng = np.random.default_rng(int(10 * ncut) + d)
    cutoff = 1.25
    lo = np.full(d, -0.5)
    hi = lo + ncut * cutoff
    x = lo + rng.random((150, d)) * (hi - lo)
    bi, bj, _, _ = pairs_within(x, lo, hi, periodic, cutoff)
    i, j, _ = compiled_pairs(x, lo, hi, periodic, cutoff)
    np.testing.assert_array_equal(i, bi)
    np.testing.assert_array_equal(j, bj)


@pytest.mark.parametrize("d,periodic", [(1, (True,)), (2, (True, False)), (3, (True, True, True)), (3, (False, True, False))],
                         ids=["1d-P", "2d-PO", "3d-PPP", "3d-OPO"])
@pytest.mark.parametrize("split", [1, 2, 3])
def test_every_cell_split_gives_the_pairs_of_pairs_within(monkeypatch, d, periodic, split):
    """Cells one, a half and a third of the range wide (with the stencil's far corners left out at a third)."""
    pytest.importorskip("numba")
    monkeypatch.setattr(compiled._Geometry, "split", lambda self, x: split)
    rng = np.random.default_rng(20 + split)
    for cutoff in (0.8, 1.9):
        x, lo, hi = configuration(rng, d, periodic, 800, cutoff)
        bi, bj, bd, _ = pairs_within(x, lo, hi, periodic, cutoff)
        i, j, q = compiled_pairs(x, lo, hi, periodic, cutoff)
        np.testing.assert_array_equal(i, bi)
        np.testing.assert_array_equal(j, bj)
        np.testing.assert_array_equal(q * (hi - lo), image_shift(x[bi] - x[bj], hi - lo, periodic))


def test_the_squared_range_bound_is_exact():
    """kept_below(reach) is the largest double r2 with sqrt(r2) < reach: checked with correctly rounded roots."""
    import math

    rng = np.random.default_rng(9)
    for reach in [1.0, 3.9, float(np.sqrt(2.0)) * 1.3, 2.0**0.5, *rng.uniform(0.01, 100.0, 200)]:
        r2 = compiled.kept_below(reach)
        assert math.sqrt(r2) < reach <= math.sqrt(math.nextafter(r2, math.inf))


def test_pairs_hundreds_of_periods_apart_keep_their_images():
    """Image numbers beyond the int8 range are held as floats, still those of image_shift."""
    pytest.importorskip("numba")
    rng = np.random.default_rng(3)
    lo, hi, per = np.zeros(2), np.full(2, 10.0), (True, True)
    x = rng.random((300, 2)) * 10.0
    x[::7] += 10.0 * rng.integers(-500, 500, (len(x[::7]), 2))
    bi, bj, _, _ = pairs_within(x, lo, hi, per, 1.5)
    i, j, q = compiled_pairs(x, lo, hi, per, 1.5)
    np.testing.assert_array_equal(i, bi)
    np.testing.assert_array_equal(j, bj)
    assert np.max(np.abs(q)) > 127
    np.testing.assert_array_equal(q * 10.0, image_shift(x[bi] - x[bj], hi - lo, per))


def test_compiled_build_refuses_what_pairs_within_refuses():
    pytest.importorskip("numba")
    x = np.zeros((4, 2))
    with pytest.raises(ValueError, match="half the box"):
        compiled.pair_rows(x, (0, 0), (3, 3), (True, True), 2.0)
    with pytest.raises(ValueError, match="finite"):
        compiled.pair_rows(np.full((4, 2), np.nan), (0, 0), (10, 10), (True, True), 1.0)


def random_walk(rng, x, steps, scale):
    for _ in range(steps):
        x = x + rng.normal(scale=scale, size=x.shape)
        yield x


@pytest.mark.parametrize("periodic", [(True, True), (True, False), (False, False)])
def test_compiled_verlet_list_rebuilds_when_the_numpy_one_does(periodic):
    """Same rebuild rule and same pairs within the cutoff, step after step (the NumPy list is the reference)."""
    pytest.importorskip("numba")
    rng = np.random.default_rng(11)
    lo, hi = (0.0, 0.0), (20.0, 20.0)
    a = VerletList(lo, hi, periodic, 2.0)
    b = compiled.CompiledVerletList(lo, hi, periodic, 2.0)
    x0 = rng.random((400, 2)) * 20.0
    for x in random_walk(rng, x0, 30, 0.08):
        ia, ja, da, ra = a.within_cutoff(x)
        ib, jb, db, rb = b.within_cutoff(x)
        assert a.builds == b.builds
        np.testing.assert_array_equal(ia, ib)
        np.testing.assert_array_equal(ja, jb)
        np.testing.assert_array_equal(da, db)  # the same operations on the same numbers
        np.testing.assert_array_equal(ra, rb)
        np.testing.assert_array_equal(a.i, b.i)
        np.testing.assert_array_equal(a.shift, b.shift)
    assert a.builds > 2


# Lucy in 2D and 3D, Poly8 in 2D; lattices of spacing 0.5 (Lucy, h = 3: ~110 neighbours in 2D) and 0.8 (Poly8)
POTENTIALS = {
    "lucy-2d": (PairPotential("lucy", (("h", 3.0), ("dim", 2)), 3.0), 2, 0.5),
    "lucy-3d": (PairPotential("lucy", (("h", 2.0), ("dim", 3)), 2.0), 3, 0.6),
    "poly8-2d": (PairPotential("poly8", (), float(np.sqrt(2.0))), 2, 0.8),
}


def lattice_box(d, spacing, periodic, cells=16):
    side = cells * spacing
    g = np.arange(cells) * spacing
    x = np.stack(np.meshgrid(*[g] * d, indexing="ij"), axis=-1).reshape(-1, d)
    hi = 2.0 * side if d == 2 else side + 4.0  # a 2D gas in a quarter of its box, as the free expansion
    return x, Box(tuple([0.0] * d), tuple([hi] * d), periodic)


def forces(term, x):
    acc = Rates(force=np.zeros_like(x))
    term.add(State(x, np.zeros_like(x)), acc)
    return acc.force, acc.pe


@pytest.mark.parametrize("name", POTENTIALS)
@pytest.mark.parametrize("config", ["lattice", "disordered"])
@pytest.mark.parametrize("periodic", ["periodic", "mixed"])
def test_compiled_forces_equal_the_numpy_pair_term(monkeypatch, name, config, periodic):
    pytest.importorskip("numba")
    pair, d, spacing = POTENTIALS[name]
    per = (True,) * d if periodic == "periodic" else (True,) + (False,) * (d - 1)
    x, box = lattice_box(d, spacing, per, cells=16 if d == 2 else 9)
    if config == "disordered":
        x = x + np.random.default_rng(4).normal(scale=0.3 * spacing, size=x.shape)
        x[0, 0] -= box.hi[0]  # a particle a period away, outside the box
    monkeypatch.setenv("TWOVIEW_KERNELS", "numpy")
    ref = PairTerm(pair, box, np.ones(len(x)))
    monkeypatch.setenv("TWOVIEW_KERNELS", "numba")
    fast = PairTerm(pair, box, np.ones(len(x)))
    assert ref.kernels == "numpy" and fast.kernels == "numba"
    f_ref, e_ref = forces(ref, x)
    f_fast, e_fast = forces(fast, x)
    assert np.max(np.abs(f_ref)) > 0 and len(fast.list.partners) > 3 * len(x)
    # the same terms summed in another order: roundoff, ~1e-15 of the largest force
    assert np.max(np.abs(f_fast - f_ref)) <= 1e-12 * np.max(np.abs(f_ref))
    assert e_fast == pytest.approx(e_ref, rel=1e-12)
    # after the particles move (within the skin: no rebuild) and again after a rebuild
    rng = np.random.default_rng(5)
    for scale in (0.01, 0.5):
        y = x + rng.normal(scale=scale * spacing, size=x.shape)
        f_ref, e_ref = forces(ref, y)
        f_fast, e_fast = forces(fast, y)
        assert ref.list.builds == fast.list.builds
        assert np.max(np.abs(f_fast - f_ref)) <= 1e-12 * np.max(np.abs(f_ref))
        assert e_fast == pytest.approx(e_ref, rel=1e-12)
    assert fast.list.builds == 2


def test_lucy_forces_of_a_pair_by_hand(monkeypatch):
    """Two particles 1.5 apart across a periodic edge, h = 3: F = 12 C/h^4 (1 - r/h)^2 r, C = 5/pi (2D)."""
    pytest.importorskip("numba")
    monkeypatch.setenv("TWOVIEW_KERNELS", "numba")
    pair = PairPotential("lucy", (("h", 3.0), ("dim", 2)), 3.0)
    box = Box((0.0, 0.0), (20.0, 20.0), (True, True))
    x = np.array([[0.5, 7.0], [19.0, 7.0], [10.0, 15.0]])
    term = PairTerm(pair, box, np.ones(3))
    assert term.kernels == "numba"
    f, pe = forces(term, x)
    mag = 12 * 5 / np.pi / 3.0**4 * (1 - 0.5) ** 2 * 1.5  # the exact formula
    np.testing.assert_allclose(f, [[mag, 0.0], [-mag, 0.0], [0.0, 0.0]], rtol=1e-14, atol=1e-16)
    assert pe == pytest.approx(5 / (9 * np.pi) * (1 + 1.5) * 0.5**3, rel=1e-14)  # C/h^2 (1 + 3s)(1 - s)^3


def test_a_checkpointed_list_is_restored_exactly(monkeypatch):
    """list_state / restore_list give back the rows the build made, so the next sums are bit for bit the same;
    a NumPy list restored from the compiled one's state holds the pairs pairs_within finds."""
    pytest.importorskip("numba")
    monkeypatch.setenv("TWOVIEW_KERNELS", "numba")
    pair, d, spacing = POTENTIALS["lucy-2d"]
    x, box = lattice_box(d, spacing, (True, False))
    x = x + np.random.default_rng(8).normal(scale=0.2, size=x.shape)
    term = PairTerm(pair, box, np.ones(len(x)))
    f1, e1 = forces(term, x)
    rec = checkpoint.list_state(term.list)
    again = PairTerm(pair, box, np.ones(len(x)))
    checkpoint.restore_list(again.list, rec)
    for name in ("perm", "kk", "offsets", "partners", "images", "shifted"):
        np.testing.assert_array_equal(getattr(again.list, name), getattr(term.list, name))
    y = x + 0.01
    f2, e2 = forces(term, y)
    f3, e3 = forces(again, y)
    assert term.list.builds == again.list.builds == 1
    np.testing.assert_array_equal(f2, f3)
    assert e2 == e3
    plain = VerletList(box.lo, box.hi, box.periodic, pair.cutoff)
    checkpoint.restore_list(plain, rec)
    bi, bj, _, _ = pairs_within(x, box.lo, box.hi, box.periodic, plain.cutoff + plain.skin)
    np.testing.assert_array_equal(plain.i, bi)
    np.testing.assert_array_equal(plain.j, bj)


def test_free_expansion_runs_alike_on_both_kernels(monkeypatch, tmp_path):
    """A reference run of the 256-particle free expansion, with TWOVIEW_KERNELS=numpy and with numba."""
    pytest.importorskip("numba")
    from twoview.scenes import load_scene
    from twoview.workflows.run import run_scene

    runs = {}
    for kernels in ("numpy", "numba"):
        monkeypatch.setenv("TWOVIEW_KERNELS", kernels)
        scene = load_scene("free-expansion", ["n=256", "integrator=verlet", "steps=60"])
        summary = run_scene(scene, tmp_path / kernels, "reference", progress=False, analyses=False)
        assert summary["status"] == "ok" and summary["pair_kernels"] == kernels
        runs[kernels] = np.genfromtxt(tmp_path / kernels / "thermo.csv", delimiter=",", names=True)
    a, b = runs["numpy"], runs["numba"]
    np.testing.assert_array_equal(a["step"], b["step"])
    # The forces agree to ~1e-15 of their size (the same terms, summed in another order); over t = 3 (60 steps)
    # the fluid's Lyapunov growth (~0.3 per unit time, tests/test_resume.py) amplifies that by ~2.5, and ke and
    # pe are sums of 256 and ~14000 terms of one sign: measured 3e-16 (ke) and 2e-15 (pe).  A relative bound
    # of 1e-12 is far above that roundoff and far below any error of the physics (E drifts by ~1e-4 of |E|
    # over this run, the Verlet integrator's error).
    for col in ("ke", "pe", "etotal"):
        np.testing.assert_allclose(b[col], a[col], rtol=1e-12, atol=0)
