"""The scene model: plain frozen data that knows nothing of engines.

A scene carries only what it needs.  An engine that meets an interaction,
field or wall it cannot express refuses the scene by name; it never ignores
one.  Arrays are float64 and are never modified after construction.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


def _frozen(a, dtype) -> np.ndarray:
    arr = np.array(a, dtype=dtype, copy=True)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class Box:
    """Orthogonal box, ``lo``/``hi`` of length ``dimension``; ``periodic`` per axis."""

    lo: tuple[float, ...]
    hi: tuple[float, ...]
    periodic: tuple[bool, ...]

    @property
    def dimension(self) -> int:
        return len(self.lo)

    @property
    def lengths(self) -> np.ndarray:
        return np.asarray(self.hi, float) - np.asarray(self.lo, float)

    def embedded(self) -> tuple[np.ndarray, np.ndarray, tuple[bool, bool, bool]]:
        """The box in three dimensions, as LAMMPS and the dump format see it.

        Axes the scene does not have get the extent ``[-w/2, w/2]`` (``w`` the
        largest present length) and are periodic, so that a 1D scene becomes a
        line in a 2D LAMMPS box and every dump header is the same for both engines.
        """
        w = float(np.max(self.lengths))
        lo = np.full(3, -0.5 * w)
        hi = np.full(3, 0.5 * w)
        per = [True, True, True]
        for k in range(self.dimension):
            lo[k], hi[k], per[k] = self.lo[k], self.hi[k], self.periodic[k]
        return lo, hi, (per[0], per[1], per[2])


@dataclass(frozen=True)
class Particles:
    """``positions`` and ``velocities`` (N, d); ``masses`` (N,); ``types`` (N,) from 1; ``ids`` (N,) from 1."""

    positions: np.ndarray
    velocities: np.ndarray
    masses: np.ndarray
    types: np.ndarray
    ids: np.ndarray
    density: np.ndarray | None = None  # smooth particles: rho (N,)
    energy: np.ndarray | None = None  # smooth particles: internal energy per unit mass e (N,)

    @classmethod
    def create(cls, positions, velocities, masses, types=None, density=None, energy=None) -> "Particles":
        x = np.atleast_2d(np.asarray(positions, float))
        n = x.shape[0]
        v = np.asarray(velocities, float).reshape(x.shape)
        m = np.broadcast_to(np.asarray(masses, float), (n,))
        t = np.ones(n, int) if types is None else np.asarray(types, int).reshape(n)
        opt = [None if a is None else _frozen(np.broadcast_to(np.asarray(a, float), (n,)), float)
               for a in (density, energy)]
        return cls(_frozen(x, float), _frozen(v, float), _frozen(m, float), _frozen(t, int),
                   _frozen(np.arange(1, n + 1), int), *opt)

    @property
    def n(self) -> int:
        return self.positions.shape[0]


@dataclass(frozen=True)
class HarmonicBonds:
    """Springs ``phi = (k/2) (r - r0)^2`` between particle pairs ``pairs`` (M, 2), 0-based indices."""

    k: float
    r0: float
    pairs: np.ndarray
    kind: str = field(default="harmonic_bonds", init=False)


@dataclass(frozen=True)
class PairPotential:
    """A pair potential ``name`` (see physics.potentials) with parameters and its cutoff: physics only.

    How an engine represents it (LAMMPS: exact expression or table) is in
    :class:`LammpsOptions`, kept apart from the physics.
    """

    name: str
    params: tuple  # ((key, value), ...) so that the dataclass stays hashable and frozen
    cutoff: float
    kind: str = field(default="pair", init=False)

    @property
    def param_dict(self) -> dict:
        return dict(self.params)


@dataclass(frozen=True)
class EmbeddedAtom:
    """A many-body energy sum_k F(rho_k), rho_k = sum_{j != k} f(r_kj): the exact MD form of SPAM with
    P = rho^3 - rho^2 (see physics.spam_eam); LAMMPS writes it as pair_style eam/alloy."""

    name: str  # "spam-cubic"
    h: float
    mass: float
    rho_max: float  # the table covers rho from 0 to rho_max
    surface_tension: float = 0.0  # kappa of kappa sum_i |grad_i rho_i|^2 (physics.surface_tension)
    kind: str = field(default="eam", init=False)


@dataclass(frozen=True)
class SmoothParticles:
    """Smooth Particle Applied Mechanics (paper section IV): the particles are a continuum.

    ``kernel`` lucy|quartic with range ``h``; ``eos`` hoover-ideal (P = rho^2/2),
    cubic (rho^3 - rho^2), ideal-gas (0.4 rho e, LAMMPS's gamma = 1.4) or tait
    (``eos_params`` c0, rho0); ``density`` summation|continuity (summation uses
    ``density_kernel``); ``viscosity`` Monaghan's alpha; ``conductivity`` the
    heat-flux coefficient of the ``heat_flux`` form: "lammps" (LAMMPS's
    sph/heatconduction, ``conductivity`` the diffusivity D of e) or "hoover"
    (paper IV.D, Q = -kappa grad T with kappa = ``conductivity`` and T = e /
    ``heat_capacity``, c per unit mass); ``xsph`` the coefficient of
    Monaghan's trick with an ``xsph_mean`` arithmetic|geometric pair density; ``surface_tension`` the kappa of
    Hoover's surface energy kappa sum_i |grad_i rho_i|^2 (section VI; physics.surface_tension, Lucy's weight).
    """

    kernel: str
    h: float
    eos: str
    density: str
    eos_params: tuple = ()
    density_kernel: str = "lucy"
    viscosity: float = 0.0
    conductivity: float = 0.0
    heat_flux: str = "lammps"
    heat_capacity: float = 1.0
    xsph: float = 0.0
    xsph_mean: str = "arithmetic"
    surface_tension: float = 0.0
    kind: str = field(default="spam", init=False)

    @property
    def eos_dict(self) -> dict:
        return dict(self.eos_params)


@dataclass(frozen=True)
class ElasticPlasticSolid:
    """A smooth-particle elastic-perfectly-plastic solid in plane strain (Hoover 2007, section VII).

    The particles of type ``type`` form one body, each of reference volume (area) ``volume`` and kernel radius
    ``radius`` (a pair interacts within h = 2 ``radius`` of the reference configuration).  Linear elasticity
    (``youngs``, ``poisson``) as a hypoelastic stress rate, von Mises yield at ``yield_stress`` (+ ``hardening``
    times the plastic strain), artificial viscosity ``q1``, ``q2`` and hourglass control ``hourglass``, as
    LAMMPS's pair smd/tlsph integrates them (the equations: twoview.engines.reference.tlsph).  ``density`` is
    the reference density; ``heat_capacity`` enters nothing here but is part of LAMMPS's material card.
    """

    density: float
    youngs: float
    poisson: float
    yield_stress: float
    volume: float
    radius: float
    hardening: float = 0.0
    q1: float = 0.06
    q2: float = 0.0
    hourglass: float = 10.0
    heat_capacity: float = 1.0
    type: int = 1
    kind: str = field(default="tlsph", init=False)


@dataclass(frozen=True)
class BallContact:
    """Rigid balls (each one particle of type ``type``, moved by velocity Verlet) pressing on a solid through the
    purely repulsive phi(r) = (k / 2.5)(rc - r)^2.5 for r < rc, r the distance from the ball's centre to a solid
    particle (``stiffness`` k, ``cutoff`` rc = ball radius + the particles' contact radius); ``radius`` is the
    ball's radius."""

    stiffness: float
    cutoff: float
    radius: float
    type: int = 2
    kind: str = field(default="ball_contact", init=False)


@dataclass(frozen=True)
class Gravity:
    """Uniform field g along -y: potential energy m g y."""

    g: float
    kind: str = field(default="gravity", init=False)


@dataclass(frozen=True)
class MirrorWall:
    """Phi = coefficient * (y - position)^exponent for y < position (Hoover 2007, section V: 50 dy^4 at 0)."""

    coefficient: float = 50.0
    exponent: int = 4
    position: float = 0.0
    kind: str = field(default="mirror_wall", init=False)


@dataclass(frozen=True)
class FrozenAxes:
    """The force components along ``axes`` (0-based) are held at zero, after every other force: a quasi-1D tube
    whose particles stay in their rows (LAMMPS: fix setforce NULL 0.0 0.0)."""

    axes: tuple[int, ...]
    kind: str = field(default="frozen_axes", init=False)


@dataclass(frozen=True)
class KineticControl:
    """Hold the kinetic energy at N kT (2D) until step ``until_step``: ``mode`` "rescale" (velocities rescaled at
    the end of every step) or "relax" (Berendsen: K relaxes towards N kT with time constant tau)."""

    kT: float
    mode: str
    tau: float
    until_step: int
    kind: str = field(default="kinetic_control", init=False)


@dataclass(frozen=True)
class LateralRelease:
    """After step ``at_step`` the x boundary stops being periodic and the column is free to spread."""

    at_step: int
    kind: str = field(default="lateral_release", init=False)


@dataclass(frozen=True)
class RunControl:
    integrator: str  # "rk4" | "verlet"
    dt: float
    steps: int

    @property
    def time(self) -> float:
        return self.dt * self.steps


@dataclass(frozen=True)
class Outputs:
    thermo_every: int = 1
    dump_every: int = 10


@dataclass(frozen=True)
class LammpsOptions:
    """How the LAMMPS engine represents the scene's interactions (the ``[lammps]`` table of a scene file).

    ``potential``: "exact" (pair potentials as ``pair_style lepton`` expressions,
    bonds as ``bond_style harmonic``) or "table" (``pair_style table`` /
    ``bond_style table`` written from the physics layer, ``table_points``
    points, ``table_style`` linear|spline, pair tables uniform in ``r`` or
    ``rsq`` (``table_spacing``) from the inner cutoff ``table_inner``; bond
    tables are uniform in r).  The physics is the same either way; the
    representation sets the force error and the cost.  ``neighbor_skin``
    (0: 0.3 of the cutoff) and ``atom_sort`` (LAMMPS's spatial sort of the
    atoms, off by default) change only the order of LAMMPS's sums.
    ``surface_route``: how LAMMPS adds Hoover's surface energy of smooth particles: "meam-spline" (pair_style
    meam/spline beside eam/alloy, the deck's route, any number of ranks), "external" (fix external with a
    NumPy callback, in-process on one rank, ~3x faster) or "auto" (external in-process, meam/spline under
    mpiexec); decks for bare lmp always carry meam/spline.
    ``threads``: OpenMP threads per MPI rank (``package omp N`` and ``suffix omp`` in the deck); the sums are
    split among threads, so results differ from one thread's at roundoff.
    """

    potential: str = "exact"
    table_points: int = 20000
    table_style: str = "spline"
    table_spacing: str = "rsq"
    table_inner: float = 1e-6
    neighbor_skin: float = 0.0
    atom_sort: bool = False
    surface_route: str = "auto"
    threads: int = 1


REPR_PARAMETERS = 8  # parameters a scene's repr shows


@dataclass(frozen=True)
class Scene:
    """A complete, resolved simulation description.

    ``interactions`` holds bonds and pair potentials, ``fields`` external
    fields (gravity), ``walls`` walls; each is a tuple of frozen objects with a
    ``kind`` attribute.  ``parameters`` is the resolved parameter table the
    builder used, kept for the record (summary.json, scene.toml).
    """

    name: str
    title: str
    builder: str
    dimension: int
    box: Box
    particles: Particles
    run: RunControl
    outputs: Outputs
    parameters: dict[str, Any]
    interactions: tuple = ()
    fields: tuple = ()
    walls: tuple = ()
    controls: tuple = ()
    lammps: LammpsOptions = LammpsOptions()

    def kinds(self) -> list[str]:
        return [o.kind for o in (*self.interactions, *self.fields, *self.walls, *self.controls)]

    def __repr__(self) -> str:
        """Short (a notebook cell shows it): name, particles, box, run settings, what acts and the first scalar
        parameters; ``twoview.show(scene)`` gives everything, as scene.toml."""
        box = " x ".join(f"[{a:g}, {b:g}]{'' if p else ' open'}"
                         for a, b, p in zip(self.box.lo, self.box.hi, self.box.periodic))
        scalars = [f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in self.parameters.items()
                   if isinstance(v, (bool, int, float)) or (isinstance(v, str) and len(v) <= 20)]
        shown = scalars[:REPR_PARAMETERS] + ([f"... {len(scalars) - REPR_PARAMETERS} more"]
                                             if len(scalars) > REPR_PARAMETERS else [])
        return (f"Scene({self.name!r}: {self.particles.n} particles, {self.dimension}D, box {box}; "
                f"{self.run.integrator}, dt = {self.run.dt:g}, {self.run.steps} steps (t = {self.run.time:g}); "
                f"{', '.join(self.kinds()) or 'no interactions'}; {', '.join(shown) or 'no parameters'})")

    def control(self, kind: str):
        return next((c for c in self.controls if c.kind == kind), None)
