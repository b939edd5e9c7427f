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

from .lucy import lucy_constant, lucy_fscalar, lucy_lepton, lucy_weight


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
        return self.fscalar(r) * np.asarray(r, float)

    def lepton(self) -> str:
        return lucy_lepton(self.h, self.dim)

    def evaluate_rsq(self, r2: np.ndarray) -> tuple[np.ndarray, float]:
        """(fscalar (M,), total energy) for squared distances r2 (M,); pairs beyond h give 0.

        The same formula as ``fscalar``/``energy``, arranged for speed:
        s = r/h, t = max(1 - s, 0), fscalar = 12 C/h^2 t^2, phi = C (1 + 3 s) t^3.
        """
        c = lucy_constant(self.h, self.dim)
        s = np.sqrt(r2)
        s *= 1.0 / self.h
        t = 1.0 - s
        np.maximum(t, 0.0, out=t)
        fs = t * t
        s *= 3.0
        s += 1.0
        s *= t
        s *= fs  # (1 + 3s) t^3; np.dot would call multithreaded BLAS
        energy = c * float(s.sum())
        fs *= 12.0 * c / (self.h * self.h)
        return fs, energy


POTENTIALS = {"lucy": Lucy}


def make_potential(pair) -> Lucy:
    """The physics object for a scene's PairPotential."""
    return POTENTIALS[pair.name](**pair.param_dict)
