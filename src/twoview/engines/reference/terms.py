"""The terms of the reference engine's rate function, one per interaction kind of a scene.

Each term adds its contribution for a state (:class:`State`: positions x,
velocities v and, for smooth particles, density rho and internal energy per
unit mass e) into a :class:`Rates` accumulator: forces (N, d), potential
energy, and for smooth particles the density and energy rates, the summation
density and Monaghan's smoothed velocity.  A scene's system sums the terms it
holds and nothing else.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import InputError
from ...physics.bonds import harmonic_bond_energy, harmonic_bond_fscalar
from ...physics.kernels import kernel_self, kernel_w, kernel_wfd
from ...physics.potentials import make_potential
from ...physics.spam import density_sum, hoover_heat_rate, lammps_heat_rate, pressure, sound_speed
from ...physics.surface_tension import surface_energy_and_forces
from ...space import minimum_image
from . import compiled


class SpamStateError(Exception):
    """A state the continuum equations cannot continue from (the message says which particle and why)."""


@dataclass(slots=True)
class State:
    """x, v (N, d); rho, e (N,) for smooth particles (None otherwise)."""

    x: np.ndarray
    v: np.ndarray
    rho: np.ndarray | None = None
    e: np.ndarray | None = None


@dataclass(slots=True)
class Rates:
    """What the terms add up: ``force`` (N, d) and ``pe``; ``xdot`` (None: x' = v), ``rhodot`` (continuity),
    ``rho`` (summation density), ``edot`` for smooth particles."""

    force: np.ndarray
    pe: float = 0.0
    xdot: np.ndarray | None = None
    rhodot: np.ndarray | None = None
    rho: np.ndarray | None = None
    edot: np.ndarray | None = None


class HarmonicBondTerm:
    """Springs (k/2)(r - r0)^2 over fixed pairs, minimum image on periodic axes."""

    velocity_dependent = False

    def __init__(self, bonds, box, masses):
        self.i = np.ascontiguousarray(bonds.pairs[:, 0])
        self.j = np.ascontiguousarray(bonds.pairs[:, 1])
        self.k, self.r0 = bonds.k, bonds.r0
        self.lengths, self.periodic = box.lengths, box.periodic

    def add(self, s: State, acc: Rates) -> None:
        x, f = s.x, acc.force
        d = x[self.i] - x[self.j]
        minimum_image(d, self.lengths, self.periodic, out=d)
        r = np.sqrt(np.sum(d * d, axis=1))
        fvec = harmonic_bond_fscalar(r, self.k, self.r0)[:, None] * d
        n = x.shape[0]
        for a in range(x.shape[1]):
            f[:, a] += np.bincount(self.i, fvec[:, a], n) - np.bincount(self.j, fvec[:, a], n)
        acc.pe += float(np.sum(harmonic_bond_energy(r, self.k, self.r0)))


class PairTerm:
    """A short-ranged pair potential over a Verlet list, pairs processed in cache-sized blocks.

    With the compiled kernels (twoview.engines.reference.compiled) Lucy and Poly8 are summed in one compiled
    pass over the same pairs, in another order (the two paths agree to roundoff); ``kernels`` says which path
    runs ("numba" or "numpy")."""

    velocity_dependent = False
    BLOCK = 16384

    def __init__(self, pair, box, masses):
        self.pot = make_potential(pair)
        self.compiled = compiled.pair_kernel(self.pot) if compiled.active() == "numba" else None
        self.kernels = "numpy" if self.compiled is None else "numba"
        self.list = compiled.verlet_list(box.lo, box.hi, box.periodic, pair.cutoff, kernels=self.kernels)

    def add(self, s: State, acc: Rates) -> None:
        if self.compiled is not None:
            kind, params = self.compiled
            acc.pe += self.list.pair_forces(s.x, acc.force, kind, params)
            return
        x, f, nl = s.x, acc.force, self.list
        nl.update(x)
        n, dim, m = x.shape[0], x.shape[1], len(nl.i)
        cols = [np.ascontiguousarray(x[:, a]) for a in range(dim)]
        fcomp = [np.empty(m) for _ in range(dim)]
        pe = 0.0
        for b in range(0, m, self.BLOCK):
            ib, jb = nl.i[b:b + self.BLOCK], nl.j[b:b + self.BLOCK]
            ds = []
            for a in range(dim):
                da = cols[a][ib]
                da -= cols[a][jb]
                if nl.shift_columns[a] is not None:
                    da -= nl.shift_columns[a][b:b + self.BLOCK]
                ds.append(da)
            r2 = ds[0] * ds[0]
            for da in ds[1:]:
                r2 += da * da
            fs, e = self.pot.evaluate_rsq(r2)
            pe += e
            for a in range(dim):
                np.multiply(fs, ds[a], out=fcomp[a][b:b + self.BLOCK])
        for a in range(dim):
            f[:, a] += np.bincount(nl.i, fcomp[a], n) - np.bincount(nl.j, fcomp[a], n)
        acc.pe += pe


class GravityTerm:
    """Uniform gravity along -y: F_y = -m g, potential energy sum m g y."""

    velocity_dependent = False

    def __init__(self, field, box, masses):
        self.g, self.m = field.g, masses

    def add(self, s: State, acc: Rates) -> None:
        acc.force[:, 1] -= self.m * self.g
        acc.pe += float(np.sum(self.m * self.g * s.x[:, 1]))


class MirrorWallTerm:
    """Phi = c (y - y0)^p below y0; F_y = -p c (y - y0)^(p - 1) there."""

    velocity_dependent = False

    def __init__(self, wall, box, masses):
        self.c, self.p, self.y0 = wall.coefficient, wall.exponent, wall.position

    def add(self, s: State, acc: Rates) -> None:
        dy = np.minimum(s.x[:, 1] - self.y0, 0.0)
        acc.force[:, 1] -= self.p * self.c * dy ** (self.p - 1)
        acc.pe += float(np.sum(self.c * dy**self.p))


class FrozenAxesTerm:
    """Sets the force components along the frozen axes to zero (LAMMPS's fix setforce NULL 0.0 0.0): a constraint,
    applied after every force term."""

    velocity_dependent = False
    constraint = True

    def __init__(self, frozen, box, masses):
        self.axes = [a for a in frozen.axes if a < box.dimension]

    def add(self, s: State, acc: Rates) -> None:
        acc.force[:, self.axes] = 0.0


class SpamTerm:
    """The smooth-particle equations of twoview.physics.spam over a Verlet list of range h.

    Forces are in LAMMPS's sign and order (force on i from the pair is
    ``fpair * (x_i - x_j)``), so that with LAMMPS's equations the two engines
    round alike.  ``isolated_max`` is the largest number of particles found
    without a neighbour within h at one evaluation.
    """

    velocity_dependent = True

    def __init__(self, sph, box, masses):
        self.sph, self.h = sph, float(sph.h)
        self.m = np.asarray(masses, float)
        self.dim = box.dimension
        self.list = compiled.verlet_list(box.lo, box.hi, box.periodic, self.h)
        self.w0 = kernel_self(sph.density_kernel, self.h, self.dim)
        self.calls = 0
        self.isolated_max = 0
        # The compiled pair sums cover the density, forces, energy and density rates; XSPH and the surface energy
        # keep the NumPy path.
        self.fast = (compiled.active() == "numba" and not sph.xsph and not sph.surface_tension)
        if self.fast:
            from . import compiled_spam as cs

            self.cs = cs
            self.code = cs.KERNEL_CODES[sph.kernel]
            self.dcode = cs.KERNEL_CODES[sph.density_kernel]
            self.kc = cs.kernel_constants(sph.kernel, self.h, self.dim)
            self.dkc = cs.kernel_constants(sph.density_kernel, self.h, self.dim)
            self.hpow = self.h ** (self.dim + 4)

    def summation_density(self, x: np.ndarray) -> np.ndarray:
        i, j, _, r2 = self.list.within_cutoff(x)
        return density_sum(i, j, kernel_w(self.sph.density_kernel, r2, self.h, self.dim), self.m, self.w0)

    def add(self, s: State, acc: Rates) -> None:
        if self.fast:
            return self._add_compiled(s, acc)
        sph, h, m = self.sph, self.h, self.m
        x, v, e = s.x, s.v, s.e
        n = len(x)
        self.calls += 1
        i, j, d, r2 = self.list.within_cutoff(x)
        self._lonely(np.bincount(i, minlength=n) + np.bincount(j, minlength=n))
        if sph.density == "summation":
            rho = density_sum(i, j, kernel_w(sph.density_kernel, r2, h, self.dim), m, self.w0)
            acc.rho = rho
        else:
            rho = s.rho
        pr2 = self._pressure_over_rho2(rho, e)
        wfd = kernel_wfd(sph.kernel, r2, h, self.dim)
        dv = v[i] - v[j]
        dvdr = np.sum(d * dv, axis=1)
        coef = pr2[i] + pr2[j]
        if sph.viscosity:
            c = sound_speed(sph.eos, rho, e, sph.eos_dict)
            mu = h * dvdr / (r2 + 0.01 * h * h)
            coef = coef + np.where(dvdr < 0.0, -sph.viscosity * (c[i] + c[j]) * mu / (rho[i] + rho[j]), 0.0)
        fpair = -m[i] * m[j] * coef * wfd
        f = acc.force
        if sph.surface_tension:
            es, fs = surface_energy_and_forces(i, j, d, r2, m, h, sph.surface_tension, self.dim)
            f += fs
            acc.pe += es
        for a in range(self.dim):
            fa = fpair * d[:, a]
            f[:, a] += np.bincount(i, fa, n) - np.bincount(j, fa, n)
        de_pair = -0.5 * fpair * dvdr  # per particle, to both i and j
        edot = (np.bincount(i, de_pair, n) + np.bincount(j, de_pair, n)) / m
        if sph.conductivity and sph.heat_flux == "hoover":
            edot = edot + hoover_heat_rate(i, j, d, wfd, m, rho, e, sph.conductivity, sph.heat_capacity)
        elif sph.conductivity:
            edot = edot + lammps_heat_rate(i, j, wfd, m, rho, e, sph.conductivity)
        acc.edot = edot
        if sph.density == "continuity":
            acc.rhodot = np.bincount(i, m[j] * dvdr * wfd, n) + np.bincount(j, m[i] * dvdr * wfd, n)
        if sph.xsph:
            w = kernel_w(sph.kernel, r2, h, self.dim)
            rij = 0.5 * (rho[i] + rho[j]) if sph.xsph_mean == "arithmetic" else np.sqrt(rho[i] * rho[j])
            g = w / rij
            corr = np.zeros_like(x)
            for a in range(self.dim):
                corr[:, a] = np.bincount(i, -m[j] * dv[:, a] * g, n) + np.bincount(j, m[i] * dv[:, a] * g, n)
            acc.xdot = v + sph.xsph * corr


    def _lonely(self, counts) -> None:
        """Particles with no partner in range: an error in the initial state, counted (isolated_max) later."""
        lonely = np.flatnonzero(counts == 0)
        if lonely.size and self.calls == 1:
            raise InputError(f"particle {int(lonely[0]) + 1} has no neighbour within h = {self.h:g} in the initial "
                             "state: a smooth particle must overlap others (move it, or raise h)")
        self.isolated_max = max(self.isolated_max, int(lonely.size))

    def _pressure_over_rho2(self, rho, e):
        """P / rho^2 per particle; a density that is not positive, or a state the EOS refuses, is a SpamStateError."""
        sph = self.sph
        if np.any(~(rho > 0)):
            k = int(np.argmin(np.where(np.isfinite(rho), rho, -np.inf)))
            raise SpamStateError(f"particle {k + 1} has density {float(rho[k]):.3g}: densities must be positive")
        try:
            return pressure(sph.eos, rho, e, sph.eos_dict) / (rho * rho)
        except InputError as err:
            raise SpamStateError(str(err)) from None

    def _add_compiled(self, s: State, acc: Rates) -> None:
        """The equations of :meth:`add` with the pair sums in one compiled loop (compiled_spam); same checks."""
        sph, h, m, cs = self.sph, self.h, self.m, self.cs
        x, v, e = s.x, s.v, s.e
        n = len(x)
        self.calls += 1
        i, j, d, r2 = self.list.within_cutoff(x)
        counts = np.empty(n, dtype=np.int64)
        compiled._call(cs.partner_counts, i, j, counts)
        self._lonely(counts)
        if sph.density == "summation":
            cw, _, ihsq = self.dkc
            rho = np.empty(n)
            compiled._call(cs.summation_density, i, j, r2, m, self.dcode, h, self.dim, cw, ihsq, self.w0, rho)
            acc.rho = rho
        else:
            rho = s.rho
        pr2 = self._pressure_over_rho2(rho, e)
        c = sound_speed(sph.eos, rho, e, sph.eos_dict) if sph.viscosity else rho
        _, cg, ihsq = self.kc
        continuity = sph.density == "continuity"
        wfd = np.empty(len(i) if sph.conductivity else 0)
        edot = np.empty(n)
        rhodot = np.empty(n if continuity else 0)
        compiled._call(cs.pair_rates, i, j, np.ascontiguousarray(d), r2, np.ascontiguousarray(v), m, pr2, c, rho, h,
                      float(sph.viscosity or 0.0), 0.01 * h * h, self.code, self.dim, cg, ihsq, self.hpow,
                      continuity, bool(sph.conductivity), acc.force, edot, rhodot, wfd)
        if sph.conductivity and sph.heat_flux == "hoover":
            edot = edot + hoover_heat_rate(i, j, d, wfd, m, rho, e, sph.conductivity, sph.heat_capacity)
        elif sph.conductivity:
            edot = edot + lammps_heat_rate(i, j, wfd, m, rho, e, sph.conductivity)
        acc.edot = edot
        if continuity:
            acc.rhodot = rhodot


TERMS = {"harmonic_bonds": HarmonicBondTerm, "pair": PairTerm, "gravity": GravityTerm,
         "mirror_wall": MirrorWallTerm, "spam": SpamTerm, "frozen_axes": FrozenAxesTerm}
