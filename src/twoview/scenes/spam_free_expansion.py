"""The free expansion as a continuum: SPAM with Hoover's 2D ideal gas P = rho^2/2 (paper IV, Fig. 8).

The initial state is the free-expansion scene's lattice and ids, at rest
(``start = "rest"``, a quiescent continuum as in Fig. 8) or with that scene's
compensating random velocities (``start = "md"``, for the isomorphism).  With P/rho^2 = 1/2 the SPAM motion equation is exactly Lucy-potential
molecular dynamics (paper IV.B): the trajectories are the same.  The internal
energy starts on the adiabat (de = P d rho / rho^2): e = rho/2, so that
E = K + sum m e; it does not feed back into the motion.  ``eos = "cubic"``
(P = rho^3 - rho^2, e = (rho - 1)^2/2) is the tensile fluid of section VI.  ``xsph`` > 0 switches on Monaghan's trick.  Particles of
the first and third quadrants of the filled square are type 2 (Fig. 8's
shading), the others type 1.
"""

from __future__ import annotations

import numpy as np

from ..scene.model import Particles, SmoothParticles
from ..scene.params import Param
from . import free_expansion as fe

DESCRIPTION = "SPAM free expansion, P = rho^2/2, with or without Monaghan's trick (Hoover 2007, IV, Fig. 8)"

PARAMETERS = {k: fe.PARAMETERS[k] for k in ("n", "h", "rho0", "energy_per_particle", "seed")}
PARAMETERS.update({
    "xsph": Param(float, "coefficient of Monaghan's trick (0: off; 1: Hoover's form; Monaghan often uses 0.5)", ge=0, le=1),
    "xsph_mean": Param(str, "mean pair density of Monaghan's trick", choices=("arithmetic", "geometric")),
    "density": Param(str, "density by kernel summation or by the continuity equation",
                     choices=("summation", "continuity")),
    "eos": Param(str, "equation of state: hoover-ideal (P = rho^2/2) or cubic (P = rho^3 - rho^2, section VI)",
                 choices=("hoover-ideal", "cubic")),
    "start": Param(str, "initial velocities: 'rest' (a quiescent continuum) or 'md' (the free-expansion scene's "
                   "compensating random velocities, for the isomorphism with MD)", choices=("rest", "md")),
})

OBSERVABLES = {
    "interpenetration_final": "mass-weighted mixing entropy of the two labels on a grid of cells h wide, divided "
                              "by ln 2: 0 unmixed, 1 fully mixed (see twoview.analysis.mixing)",
    "momentum_change": "|P_end - P_0| (linear momentum, conserved by the pair form)",
}

STABILITY_STEPS = 400


def default_time(params: dict) -> float:
    return fe.default_time(params)


def adiabat_energy(eos: str, rho: np.ndarray) -> np.ndarray:
    """Internal energy per unit mass along the adiabat through e(0) = 0: de = P d rho / rho^2.

    hoover-ideal: e = rho/2; cubic: e = (rho - 1)^2 / 2 (zero at the stress-free density 1).
    """
    return 0.5 * rho if eos == "hoover-ideal" else 0.5 * (rho - 1.0) ** 2


def labels(x: np.ndarray, side: float) -> np.ndarray:
    """Type 2 for the first (upper right) and third (lower left) quadrants of the filled square."""
    c = side / 2.0
    upper, right = x[:, 1] >= c, x[:, 0] >= c
    return np.where(upper == right, 2, 1)


def build(params: dict) -> dict:
    base = fe.build({**params, "potential": "exact", "table_points": 10, "table_style": "spline",
                     "table_spacing": "rsq"})
    m, a, side = fe.geometry(params)
    x, v = base["particles"].positions, base["particles"].velocities
    if params["start"] == "rest":
        v = np.zeros_like(v)
    sph = SmoothParticles(kernel="lucy", h=params["h"], eos=params["eos"], density=params["density"],
                          xsph=params["xsph"], xsph_mean=params["xsph_mean"])
    from ..engines.reference.spam import SpamRates

    rho = SpamRates(sph, base["box"], np.ones(len(x))).summation_density(x)
    return {"box": base["box"],
            "particles": Particles.create(x, v, 1.0, types=labels(x, m * a), density=rho,
                                          energy=adiabat_energy(params["eos"], rho)),
            "interactions": [sph]}


def observables(scene, x: np.ndarray, v: np.ndarray, thermo: dict) -> dict:
    from ..analysis.mixing import interpenetration

    p = scene.particles
    return {"interpenetration_final": interpenetration(x[:, :2], p.types, scene.box.lo, scene.box.hi,
                                                       scene.parameters["h"]),
            "momentum_change": float(np.linalg.norm((v[:, :2] * p.masses[:, None]).sum(axis=0)
                                                    - (p.velocities * p.masses[:, None]).sum(axis=0)))}
