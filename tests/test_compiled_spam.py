"""The compiled smooth-particle pair sums (engines/reference/compiled_spam.py) against the NumPy path of SpamTerm.

Expected values come from the NumPy path (TWOVIEW_KERNELS=numpy), which other tests check against LAMMPS and
exact solutions; the compiled path must give the same rates to roundoff."""

from __future__ import annotations

import numpy as np
import pytest

from twoview.engines.reference.engine import _initial_state
from twoview.engines.reference.system import System
from twoview.scenes import load_scene

pytest.importorskip("numba")

# Each smooth-particle option the compiled path covers: summation and continuity density, ideal-gas, Tait and
# Hoover's EOS, viscosity on and off, both heat fluxes, the quartic density kernel, 2D and 3D.
CASES = {
    "sph-gas": ("sph-gas", ["n=256"]),
    "sph-gas-tait": ("sph-gas", ["n=256", "eos=tait"]),
    "sph-gas-conduction": ("sph-gas", ["n=256", "conductivity=0.5"]),
    "shock-tube": ("shock-tube", []),
    "heat-conduction-hoover": ("heat-conduction", ["form=hoover", "nx=12", "ny=12", "h=2.5", "conductivity=0.7"]),
    "heat-conduction-lammps": ("heat-conduction", ["nx=24"]),
    "spam-free-expansion": ("spam-free-expansion", ["n=256"]),
}


def _moved(scene, rng):
    """The scene's state with velocities noised, so that the viscosity and v_ij . r_ij terms all act."""
    s = _initial_state(scene)
    s.v = s.v + rng.normal(scale=0.3, size=s.v.shape)
    return s


@pytest.mark.parametrize("case", CASES)
def test_compiled_rates_equal_the_numpy_rates(case, monkeypatch):
    name, sets = CASES[case]
    scene = load_scene(name, sets)
    rng = np.random.default_rng(3)
    state = _moved(scene, rng)
    monkeypatch.setenv("TWOVIEW_KERNELS", "numpy")
    slow = System(scene)
    monkeypatch.delenv("TWOVIEW_KERNELS")
    fast = System(scene)
    spam = [t for t in fast.terms if hasattr(t, "fast")]
    if not spam[0].fast:
        pytest.skip(f"{case}: an option the compiled path leaves to NumPy")
    a, b = slow.rates(state), fast.rates(state)
    # The paths differ only in the rounding of the kernel's cube (module docstring): a few ulps of each pair
    # term, summed over ~30 partners; 1e-13 of the largest value is ~500 ulps, far below any wrong term (O(1)).
    for name_, x, y in (("force", a.force, b.force), ("edot", a.edot, b.edot), ("rho", a.rho, b.rho),
                        ("rhodot", a.rhodot, b.rhodot)):
        assert (x is None) == (y is None), name_
        if x is not None:
            scale = float(np.max(np.abs(x))) or 1.0
            assert float(np.max(np.abs(x - y))) <= 1e-13 * scale, name_
    assert a.pe == pytest.approx(b.pe, rel=1e-13, abs=1e-13)


@pytest.mark.parametrize("kernels", ["numba", "numpy"])
def test_a_lonely_particle_is_found_on_both_paths(kernels, monkeypatch):
    from twoview.errors import InputError

    if kernels == "numpy":
        monkeypatch.setenv("TWOVIEW_KERNELS", "numpy")

    # the gas fills one quarter of the periodic cell: the middle of the opposite quarter is empty
    scene = load_scene("spam-free-expansion", ["n=256"])
    system = System(scene)
    assert [t for t in system.terms if hasattr(t, "fast")][0].fast == (kernels == "numba")
    state = _initial_state(scene)
    state.x = state.x.copy()
    lo, hi = np.asarray(scene.box.lo, float), np.asarray(scene.box.hi, float)
    far = lo + 0.75 * (hi - lo)
    assert np.min(np.linalg.norm(state.x - far, axis=1)) > scene.interactions[0].h
    state.x[5] = far
    with pytest.raises(InputError, match="particle 6 has no neighbour"):
        system.rates(state)
