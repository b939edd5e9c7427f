"""Pair potentials by name, each a scalar function of r written once.

Every potential provides ``energy(r)``, ``fscalar(r)`` (= -phi'(r)/r, so the
force on i from j is fscalar * (x_i - x_j)), ``force(r)`` (= -phi'(r)),
``cutoff``, ``lepton()`` (the same formula as a LAMMPS lepton expression) and
``evaluate_rsq(r2)`` (fscalar and total energy from squared distances, the
reference engine's fast path).
The reference engine evaluates them; the LAMMPS engine writes them as lepton
expressions or tables.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kernels import lucy_fscalar, lucy_lepton, lucy_rsq, lucy_weight


@dataclass(frozen=True)
class Lucy:
    """phi(r < h) = w_Lucy(r; h), normalised in ``dim`` dimensions (Hoover 2007, section III)."""

    h: float
    dim: int = 2

    @property
    def cutoff(self) -> float:
        return self.h

    def energy(self, r):
        return lucy_weight(r, self.h, self.dim)

    def fscalar(self, r):
        return lucy_fscalar(r, self.h, self.dim)

    def force(self, r):
        return self.fscalar(r) * np.asarray(r)

    def lepton(self) -> str:
        return lucy_lepton(self.h, self.dim)

    def evaluate_rsq(self, r2: np.ndarray) -> tuple[np.ndarray, float]:
        """(fscalar (M,), total energy) for squared distances r2 (M,); pairs beyond h give 0."""
        return lucy_rsq(r2, self.h, self.dim)


@dataclass(frozen=True)
class Poly8:
    """phi(r < sqrt 2) = (2 - r^2)^8 - 2 (2 - r^2)^4 (Hoover 2007, section V).

    phi(0) = 224, minimum phi(1) = -1, and phi, phi' vanish at r = sqrt 2.
    F/r = 16 u^7 - 16 u^3 with u = 2 - r^2, a polynomial in r^2 (so it
    tabulates in r^2 almost exactly).
    """

    @property
    def cutoff(self) -> float:
        return float(np.sqrt(2.0))

    def energy(self, r):
        u = np.maximum(2.0 - np.asarray(r) ** 2, 0.0)
        u4 = u**4
        return u4 * u4 - 2.0 * u4

    def fscalar(self, r):
        u = np.maximum(2.0 - np.asarray(r) ** 2, 0.0)
        u3 = u**3
        return 16.0 * u3 * u**4 - 16.0 * u3

    def force(self, r):
        return self.fscalar(r) * np.asarray(r)

    def lepton(self) -> str:
        return "(2-r^2)^8-2*(2-r^2)^4"

    def evaluate_rsq(self, r2: np.ndarray) -> tuple[np.ndarray, float]:
        u = 2.0 - r2
        np.maximum(u, 0.0, out=u)
        u2 = u * u
        u3 = u2 * u
        u4 = u2 * u2
        energy = float((u4 * u4 - 2.0 * u4).sum())
        fs = u4 * u3
        fs -= u3
        fs *= 16.0
        return fs, energy


POTENTIALS = {"lucy": Lucy, "poly8": Poly8}


def make_potential(pair):
    """The physics object for a scene's PairPotential."""
    return POTENTIALS[pair.name](**pair.param_dict)
