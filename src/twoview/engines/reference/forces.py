"""Force functions built from a scene's interactions, for the steppers.

Each interaction kind maps to one term; the force function sums the terms the
scene holds and nothing else.  A kind without a term is refused by name.
"""

from __future__ import annotations

import numpy as np

from ...errors import EngineUnavailable
from ...physics.bonds import harmonic_bond_energy, harmonic_bond_fscalar


def minimum_image(d: np.ndarray, lengths: np.ndarray, periodic) -> np.ndarray:
    """Separation vectors (M, d) reduced to the nearest image on periodic axes."""
    d = d.copy()
    for k, p in enumerate(periodic):
        if p:
            d[:, k] -= lengths[k] * np.round(d[:, k] / lengths[k])
    return d


class HarmonicBondTerm:
    """Springs (k/2)(r - r0)^2 over fixed pairs, minimum image on periodic axes."""

    def __init__(self, bonds, box):
        self.i = np.ascontiguousarray(bonds.pairs[:, 0])
        self.j = np.ascontiguousarray(bonds.pairs[:, 1])
        self.k, self.r0 = bonds.k, bonds.r0
        self.lengths, self.periodic = box.lengths, box.periodic

    def __call__(self, x: np.ndarray, f: np.ndarray) -> float:
        d = minimum_image(x[self.i] - x[self.j], self.lengths, self.periodic)
        r = np.sqrt(np.sum(d * d, axis=1))
        fvec = harmonic_bond_fscalar(r, self.k, self.r0)[:, None] * d
        n = x.shape[0]
        for a in range(x.shape[1]):
            f[:, a] += np.bincount(self.i, fvec[:, a], n) - np.bincount(self.j, fvec[:, a], n)
        return float(np.sum(harmonic_bond_energy(r, self.k, self.r0)))


TERMS = {"harmonic_bonds": HarmonicBondTerm}


class ForceFunction:
    """``force(x) -> (F (N, d), pe)``; counts its evaluations in ``evaluations``."""

    def __init__(self, scene):
        unsupported = [o.kind for o in (*scene.fields, *scene.walls)] + \
                      [o.kind for o in scene.interactions if o.kind not in TERMS]
        if unsupported:
            raise EngineUnavailable(f"the reference engine has no implementation of: {', '.join(unsupported)}")
        self.terms = [TERMS[o.kind](o, scene.box) for o in scene.interactions]
        self.evaluations = 0

    def __call__(self, x: np.ndarray):
        self.evaluations += 1
        f = np.zeros_like(x)
        pe = 0.0
        for term in self.terms:
            pe += term(x, f)
        return f, pe
