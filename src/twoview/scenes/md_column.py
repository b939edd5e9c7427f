"""Gravitational equilibration and collapse of a molecular-dynamics fluid column (Hoover 2007, section V, Fig. 9).

Particles interact through phi(r < sqrt 2) = (2 - r^2)^8 - 2 (2 - r^2)^4, stand on a mirror
Phi = 50 dy^4 (y < 0) in gravity g (0.5) along -y, and start on a square lattice of spacing 1,
``width`` wide (periodic in x) and n/width rows high (the paper: 5000 particles, 50 x 100).  During the
equilibration (190 time units) the kinetic energy is held at <m v^2> = 2 kT = 1: by rescaling the
velocities at the end of every step (``control = "rescale"``, the default: it is what section V's text
describes), or by relaxing it with time constant ``tau`` (``control = "relax"``, the Fig. 9 caption's
"viscous relaxation time tau = 10", as LAMMPS's fix temp/berendsen).  Then the periodic boundary in x is
released and the column collapses and spreads for ``collapse`` time units (the paper: 10).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..physics.potentials import Poly8
from ..scene.model import Box, Gravity, KineticControl, LateralRelease, MirrorWall, PairPotential, Particles
from ..scene.params import Param

DESCRIPTION = "gravitational equilibration and collapse of a (2 - r^2)^8 fluid column (Hoover 2007, section V, Fig. 9)"

PARAMETERS = {
    "n": Param(int, "number of particles (a multiple of width)", ge=4),
    "width": Param(int, "column width = particles per row (the periodic width during equilibration)", ge=2),
    "g": Param(float, "gravity along -y", ge=0),
    "kT": Param(float, "temperature held during equilibration: <m v^2> = 2 kT", gt=0),
    "control": Param(str, "kinetic-energy control: rescale (every step) or relax (time constant tau)",
                     choices=("rescale", "relax")),
    "tau": Param(float, "relaxation time of control = relax", gt=0),
    "equilibration": Param(float, "time with the kinetic-energy control and periodic x", gt=0),
    "collapse": Param(float, "time after the lateral release", ge=0),
    "potential": Param(str, "LAMMPS representation of the pair potential", choices=("exact", "table")),
    "table_points": Param(int, "points of the LAMMPS table", ge=10),
    "seed": Param(int, "random seed of the initial velocities", ge=0),
}

OBSERVABLES = {
    "equilibrated_height": "height of the column at the release: where the laterally averaged density falls "
                           "to half its bulk value (twoview.analysis.column)",
    "lattice_sound_speed": "sqrt(dP/drho) of the cold triangular lattice at the stress-free density sqrt(4/3)",
    "front_speed": "speed of the lateral expansion front after the release (fit of the half-width against time)",
    "void_count_final": "internal voids at the end (regions of the Lucy-averaged density below half the bulk, "
                        "enclosed by the column)",
    "evaporated_count_final": "particles detached from the largest cluster (bond length 1.5) at the end",
}


def _rows(params):
    if params["n"] % params["width"]:
        raise InputError(f"n = {params['n']} is not a multiple of width = {params['width']}")
    return params["n"] // params["width"]


def default_time(params: dict) -> float:
    return params["equilibration"] + params["collapse"]


def controls(params: dict, dt: float) -> list:
    until = round(params["equilibration"] / dt)
    return [KineticControl(kT=params["kT"], mode="rescale" if params["control"] == "rescale" else "relax",
                           tau=params["tau"], until_step=until), LateralRelease(at_step=until)]


def build(params: dict) -> dict:
    rows, w = _rows(params), params["width"]
    i, j = np.meshgrid(np.arange(w), np.arange(rows), indexing="ij")
    x = np.column_stack([i.ravel() + 0.5, j.ravel() + 0.5])
    rng = np.random.default_rng(params["seed"])
    v = rng.normal(size=x.shape)
    v -= v.mean(axis=0)
    v *= math.sqrt(params["kT"] * len(x) / (0.5 * np.sum(v * v)))  # K = N kT exactly (2D)
    pair = PairPotential(name="poly8", params=(), cutoff=Poly8().cutoff, representation=params["potential"],
                         table_points=params["table_points"], table_spacing="rsq", table_style="spline")
    top = rows + 0.5 * rows + 10.0  # room above for the hottest particles; y is open
    return {"box": Box(lo=(0.0, -1.0), hi=(float(w), top), periodic=(True, False)),
            "particles": Particles.create(x, v, 1.0),
            "interactions": [pair], "fields": [Gravity(params["g"])], "walls": [MirrorWall(50.0, 4, 0.0)]}


def observables(scene, x: np.ndarray, v: np.ndarray, thermo: dict, run_dir=None) -> dict:
    from ..analysis.column import column_observables

    return column_observables(scene, run_dir)
