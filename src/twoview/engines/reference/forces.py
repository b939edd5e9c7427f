"""Force functions built from a scene's interactions, for the steppers.

Each interaction kind maps to one term; the force function sums the terms the
scene holds and nothing else.  A kind without a term is refused by name.
"""

from __future__ import annotations

import numpy as np

from ...errors import EngineUnavailable
from ...physics.bonds import harmonic_bond_energy, harmonic_bond_fscalar
from ...physics.potentials import make_potential
from ...neighbors import pairs_within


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


class PairTerm:
    """A short-ranged pair potential over a Verlet neighbour list.

    The list holds pairs closer than cutoff + skin (cell-list search, O(N)) and
    is rebuilt when any particle has moved more than skin/2 since the last
    build, so no pair inside the cutoff is ever missed: forces are those of the
    full pair sum.  Each listed pair keeps the periodic image it had at the
    build (valid until the next build), and pairs are processed in blocks
    that fit in cache.  ``builds`` counts the rebuilds.
    """

    BLOCK = 16384

    def __init__(self, pair, box, skin: float | None = None):
        self.pot = make_potential(pair)
        self.rc = float(pair.cutoff)
        self.skin = 0.3 * self.rc if skin is None else float(skin)
        self.lo, self.hi = np.asarray(box.lo, float), np.asarray(box.hi, float)
        self.lengths, self.periodic = box.lengths, box.periodic
        for k, p in enumerate(self.periodic):
            if p and self.lengths[k] < 2.0 * (self.rc + self.skin):
                self.skin = max(0.0, 0.5 * self.lengths[k] - self.rc) * 0.999
        self.x_built = None
        self.builds = 0

    def _rebuild(self, x):
        i, j, _, _ = pairs_within(x, self.lo, self.hi, self.periodic, self.rc + self.skin)
        self.i, self.j = i, j
        d = x[i] - x[j]
        self.shift = [np.ascontiguousarray(self.lengths[a] * np.round(d[:, a] / self.lengths[a]))
                      if self.periodic[a] else None for a in range(x.shape[1])]
        self.x_built = x.copy()
        self.builds += 1

    def __call__(self, x: np.ndarray, f: np.ndarray) -> float:
        if self.x_built is None or self.x_built.shape != x.shape:
            self._rebuild(x)
        elif len(x) and np.max(np.sum((x - self.x_built) ** 2, axis=1)) > (0.5 * self.skin) ** 2:
            self._rebuild(x)
        n, dim, m = x.shape[0], x.shape[1], len(self.i)
        cols = [np.ascontiguousarray(x[:, a]) for a in range(dim)]
        fcomp = [np.empty(m) for _ in range(dim)]
        pe = 0.0
        for b in range(0, m, self.BLOCK):
            ib, jb = self.i[b:b + self.BLOCK], self.j[b:b + self.BLOCK]
            ds = []
            for a in range(dim):
                da = cols[a][ib]
                da -= cols[a][jb]
                if self.shift[a] is not None:
                    da -= self.shift[a][b:b + self.BLOCK]
                ds.append(da)
            r2 = ds[0] * ds[0]
            for da in ds[1:]:
                r2 += da * da
            fs, e = self.pot.evaluate_rsq(r2)
            pe += e
            for a in range(dim):
                np.multiply(fs, ds[a], out=fcomp[a][b:b + self.BLOCK])
        for a in range(dim):
            f[:, a] += np.bincount(self.i, fcomp[a], n) - np.bincount(self.j, fcomp[a], n)
        return pe


class GravityTerm:
    """Uniform gravity along -y: F_y = -m g, potential energy sum m g y."""

    def __init__(self, field, box, masses):
        self.g, self.m = field.g, masses

    def __call__(self, x, f):
        f[:, 1] -= self.m * self.g
        return float(np.sum(self.m * self.g * x[:, 1]))


class MirrorWallTerm:
    """Phi = c (y - y0)^p below y0; F_y = -p c (y - y0)^(p - 1) there."""

    def __init__(self, wall, box, masses):
        self.c, self.p, self.y0 = wall.coefficient, wall.exponent, wall.position

    def __call__(self, x, f):
        dy = np.minimum(x[:, 1] - self.y0, 0.0)
        f[:, 1] -= self.p * self.c * dy ** (self.p - 1)
        return float(np.sum(self.c * dy**self.p))


TERMS = {"harmonic_bonds": HarmonicBondTerm, "pair": PairTerm}
FIELD_TERMS = {"gravity": GravityTerm, "mirror_wall": MirrorWallTerm}


class ForceFunction:
    """``force(x) -> (F (N, d), pe)``; counts its evaluations in ``evaluations``."""

    def __init__(self, scene, box=None):
        """``box`` replaces the scene's box (after a lateral release)."""
        box = box or scene.box
        unsupported = [o.kind for o in (*scene.fields, *scene.walls) if o.kind not in FIELD_TERMS] + \
                      [o.kind for o in scene.interactions if o.kind not in TERMS]
        if unsupported:
            raise EngineUnavailable(f"the reference engine has no implementation of: {', '.join(unsupported)}")
        self.terms = [TERMS[o.kind](o, box) for o in scene.interactions]
        self.terms += [FIELD_TERMS[o.kind](o, box, scene.particles.masses) for o in (*scene.fields, *scene.walls)]
        self.evaluations = 0

    def __call__(self, x: np.ndarray):
        self.evaluations += 1
        f = np.zeros_like(x)
        pe = 0.0
        for term in self.terms:
            pe += term(x, f)
        return f, pe
