"""One or two particles: head-on collisions and the extremes of the pair potentials.

Two particles on the x axis of a periodic square box approach each other at
relative speed ``speed`` from separation ``separation`` (``separation = 0``
puts them on top of one another); with ``n = 1`` a single particle moves at
``speed``.  The potential is Lucy's (range ``h``; particles pass through one
another, phi(0) = 5/(pi h^2)) or Hoover's (2 - r^2)^8 - 2 (2 - r^2)^4
(``poly8``; phi(0) = 224, finite).  An elastic encounter returns the
particles to their initial relative speed once they are out of range again.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..physics.potentials import Lucy, Poly8
from ..scene.builder import Built, SceneBuilder
from ..scene.model import Box, PairPotential, Particles
from ..scene.params import Param
from ..space import minimum_image

PARAMETERS = {
    "n": Param(int, "number of particles, 1 or 2", ge=1, le=2),
    "potential": Param(str, "pair potential", choices=("lucy", "poly8")),
    "h": Param(float, "range of Lucy's potential", ge=1e-3),
    "separation": Param(float, "initial distance between the two particles", ge=0),
    "speed": Param(float, "initial relative speed (approaching)", ge=0),
    "box": Param(float, "side of the periodic square box", gt=0),
}

OBSERVABLES = {
    "final_separation": "distance between the particles at the end (minimum image)",
    "final_relative_speed": "|v_1 - v_2| at the end (equals the initial speed after an elastic encounter)",
    "momentum_change": "|P_end - P_0|, zero for pair forces",
}


def _potential(params):
    return Lucy(params["h"], 2) if params["potential"] == "lucy" else Poly8()


class CollisionBuilder(SceneBuilder):
    name = "collision"
    description = "one or two particles colliding head-on through Lucy's or the (2 - r^2)^8 potential"
    parameters = PARAMETERS
    observables_doc = OBSERVABLES

    def build(self, params: dict) -> Built:
        pot = _potential(params)
        side = params["box"]
        if side <= 2.0 * (pot.cutoff + 0.3 * pot.cutoff) or params["separation"] > side / 2:
            raise InputError(f"box = {side:g} is too small: it must exceed 2.6 x the potential's range "
                             f"({2.6 * pot.cutoff:.3g}) and twice the separation")
        c, half = side / 2.0, params["separation"] / 2.0
        if params["n"] == 1:
            x, v = [[c, c]], [[params["speed"], 0.0]]
        else:
            x = [[c - half, c], [c + half, c]]
            v = [[0.5 * params["speed"], 0.0], [-0.5 * params["speed"], 0.0]]
        law = (("h", params["h"]), ("dim", 2)) if params["potential"] == "lucy" else ()
        return Built(box=Box(lo=(0.0, 0.0), hi=(side, side), periodic=(True, True)),
                     particles=Particles.create(np.array(x), np.array(v), 1.0),
                     interactions=(PairPotential(name=params["potential"], params=law, cutoff=pot.cutoff),))

    def observables(self, scene, final, thermo: dict) -> dict:
        x, v = final.x, final.v
        p0 = scene.particles.velocities.sum(axis=0)
        out = {"momentum_change": float(np.linalg.norm(v[:, :2].sum(axis=0) - p0))}
        if scene.particles.n == 2:
            d = minimum_image((x[0, :2] - x[1, :2])[None, :], scene.box.lengths, scene.box.periodic)[0]
            out["final_separation"] = float(np.linalg.norm(d))
            out["final_relative_speed"] = float(np.linalg.norm(v[0, :2] - v[1, :2]))
        return out


BUILDER = CollisionBuilder()
