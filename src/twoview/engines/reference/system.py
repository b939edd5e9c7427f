"""The reference engine's rate function: the sum of the terms a scene holds (and nothing else).

``System(scene)`` maps each interaction, field and wall of the scene to its
term (twoview.engines.reference.terms); ``system.rates(state)`` evaluates them
all at a state and counts the evaluation.  The steppers see only this
function, the state and the masses.
"""

from __future__ import annotations

import numpy as np

from .compiled import CompiledVerletList
from .terms import TERMS, Rates, SpamTerm, State


class System:
    """``rates(state) -> Rates`` for a scene (or its box replaced, after a lateral release)."""

    def __init__(self, scene, box=None):
        box = box or scene.box
        masses = scene.particles.masses
        objects = (*scene.interactions, *scene.fields, *scene.walls)
        terms = [TERMS[o.kind](o, box, masses) for o in objects]
        # constraints on the forces (frozen axes) act on the sum of all the others
        self.terms = sorted(terms, key=lambda t: getattr(t, "constraint", False))
        self.velocity_dependent = any(t.velocity_dependent for t in self.terms)
        self.smooth = any(isinstance(t, SpamTerm) for t in self.terms)
        self.evaluations = 0

    def rates(self, s: State) -> Rates:
        self.evaluations += 1
        acc = Rates(force=np.zeros_like(s.x))
        for term in self.terms:
            term.add(s, acc)
        return acc

    def summation_density(self, x: np.ndarray) -> np.ndarray | None:
        """The summation density at x, if the smooth particles sum their density (else None)."""
        for t in self.terms:
            if isinstance(t, SpamTerm) and t.sph.density == "summation":
                return t.summation_density(x)
        return None

    @property
    def kernels(self) -> str:
        """Which kernels sum the pairs: "numba" (twoview.engines.reference.compiled) where a pair or smooth-particle
        term uses them, else "numpy"."""
        return "numba" if any(isinstance(getattr(t, "list", None), CompiledVerletList) for t in self.terms) else "numpy"

    @property
    def isolated_max(self) -> int:
        return max((t.isolated_max for t in self.terms if isinstance(t, SpamTerm)), default=0)
