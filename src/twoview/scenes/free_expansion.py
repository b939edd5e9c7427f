"""Free expansion of the Lucy fluid (Hoover 2007, section III, Figs. 5-7).

A 2D gas of Lucy particles (pair potential phi = Lucy's weight, range h = 3,
unit mass) fills one square of a periodic 2 x 2 cell at density rho0 = 4 and
expands into the other three.  Particles start on a square lattice of spacing
1/sqrt(rho0) (n must be a perfect square), quiescent: random velocities with
zero total momentum, scaled so that E/N equals ``energy_per_particle`` (2,
the paper's value) exactly for the configuration actually built.  The
compensating K/N is reported.

Mean-field (paper): P = rho^2/2, Phi/N = rho/2, so rho 4 -> 1 takes
K/N 0 -> 3/2 and Phi/N 2 -> 1/2.  The default duration is two sound-traversal
times of the box, L/c with the mean-field adiabatic sound speed
c^2 = dP/drho|_S = rho + 2T at the final state (rho = rho0/4, T = E/N - rho/2):
c = 2 and t = 128 for the paper's n = 16384.
"""

from __future__ import annotations

import math

import numpy as np

from ..neighbors import pairs_within
from ..errors import InputError
from ..physics.potentials import Lucy
from ..scene.model import Box, PairPotential, Particles
from ..scene.params import Param

DESCRIPTION = "2D Lucy fluid expanding from one square of a 2x2 periodic cell (Hoover 2007, section III, Figs. 5-7)"


def _square(n: int) -> str | None:
    m = math.isqrt(n)
    return None if m * m == n else f"must be a perfect square (the gas fills a square lattice), got {n}; " \
                                   f"nearest: {m * m} or {(m + 1) ** 2}"


PARAMETERS = {
    "n": Param(int, "number of particles (a perfect square; the paper: 16384)", ge=4, check=_square),
    "h": Param(float, "range of Lucy's potential", gt=0),
    "rho0": Param(float, "initial density of the filled square", gt=0),
    "energy_per_particle": Param(float, "E/N of the initial state", gt=0),
    "seed": Param(int, "random seed of the compensating velocities", ge=0),
    "potential": Param(str, "LAMMPS representation of Lucy's potential", choices=("exact", "table")),
    "table_points": Param(int, "points of the LAMMPS table", ge=10),
    "table_style": Param(str, "LAMMPS table interpolation", choices=("linear", "spline")),
    "table_spacing": Param(str, "table points uniform in r or in r^2", choices=("r", "rsq")),
}

OBSERVABLES = {
    "compensating_ke_per_particle": "K/N at t = 0, the kinetic energy that brings E/N to its target",
    "initial_pe_per_particle": "Phi/N at t = 0 of the lattice actually built",
    "ke_per_particle_plateau": "mean K/N over the last quarter of the run",
    "pe_per_particle_plateau": "mean Phi/N over the last quarter of the run",
    "ke_per_particle_plateau_std": "standard deviation of K/N over the last quarter",
    "sound_traversal_time": "L/c, the box side over the mean-field sound speed at the final state",
}


STABILITY_STEPS = 400


def suggested_horizon(params: dict) -> float:
    """Horizon for trajectory errors: the Lucy fluid separates at a Lyapunov rate of about 0.3-0.35 per unit
    time (measured by validate free-expansion), so by t = 10 a difference has grown only ~30-fold."""
    return 10.0


def geometry(params: dict) -> tuple[int, float, float]:
    """(lattice points per side m, lattice spacing a, box side L = 2 m a)."""
    m = math.isqrt(params["n"])
    a = 1.0 / math.sqrt(params["rho0"])
    return m, a, 2.0 * m * a


def sound_speed(params: dict) -> float:
    """Mean-field adiabatic sound speed of the expanded state: c^2 = rho + 2T, rho = rho0/4, T = E/N - rho/2."""
    rho = params["rho0"] / 4.0
    temp = params["energy_per_particle"] - rho / 2.0
    return math.sqrt(rho + 2.0 * temp)


def default_time(params: dict) -> float:
    """Two sound-traversal times of the box."""
    return 2.0 * geometry(params)[2] / sound_speed(params)


def lattice_energy(x: np.ndarray, box_side: float, potential: Lucy) -> float:
    """Total potential energy of positions x (N, 2) in the periodic square box."""
    _, _, _, r = pairs_within(x, (0.0, 0.0), (box_side, box_side), (True, True), potential.cutoff)
    return float(np.sum(potential.energy(r)))


def build(params: dict) -> dict:
    m, a, side = geometry(params)
    h = params["h"]
    if side < 4.0 * h:
        raise InputError(f"n = {params['n']} gives a box of side {side:g}, less than 4 h = {4 * h:g}: "
                         "use more particles or a smaller h")
    i, j = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
    x = np.column_stack([(i.ravel() + 0.5) * a, (j.ravel() + 0.5) * a])
    pot = Lucy(h=h, dim=2)
    n = len(x)
    phi = lattice_energy(x, side, pot)
    ke = params["energy_per_particle"] * n - phi
    if ke <= 0:
        raise InputError(f"energy_per_particle = {params['energy_per_particle']:g} is below the lattice's own "
                         f"Phi/N = {phi / n:.6g}: no kinetic energy can make up the difference")
    rng = np.random.default_rng(params["seed"])
    v = rng.normal(size=(n, 2))
    v -= v.mean(axis=0)
    v *= math.sqrt(ke / (0.5 * np.sum(v * v)))
    pair = PairPotential(name="lucy", params=(("h", h), ("dim", 2)), cutoff=h,
                         representation=params["potential"], table_points=params["table_points"],
                         table_style=params["table_style"], table_spacing=params["table_spacing"])
    return {
        "box": Box(lo=(0.0, 0.0), hi=(side, side), periodic=(True, True)),
        "particles": Particles.create(x, v, 1.0),
        "interactions": [pair],
    }


def observables(scene, x: np.ndarray, v: np.ndarray, thermo: dict) -> dict:
    n = scene.particles.n
    ke, pe, t = thermo["ke"] / n, thermo["pe"] / n, thermo["time"]
    tail = t >= t[0] + 0.75 * (t[-1] - t[0])
    side = geometry(scene.parameters)[2]
    return {
        "compensating_ke_per_particle": float(ke[0]),
        "initial_pe_per_particle": float(pe[0]),
        "ke_per_particle_plateau": float(np.mean(ke[tail])),
        "pe_per_particle_plateau": float(np.mean(pe[tail])),
        "ke_per_particle_plateau_std": float(np.std(ke[tail])),
        "sound_traversal_time": side / sound_speed(scene.parameters),
    }
