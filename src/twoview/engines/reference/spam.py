"""The reference engine for smooth particles (SPAM): the rate function and its two steppers.

``SpamRates(x, v, rho, e) -> Rates`` evaluates the pair sums of
twoview.physics.spam over a Verlet neighbour list (as PairTerm does for MD).
Steppers see the rate function and arrays only:

* ``rk4``: classic RK4 on the state (x, v, e[, rho]); with summation density
  rho is a function of x, recomputed at every stage.
* ``verlet``: LAMMPS ``fix sph``'s scheme, so that the two engines can agree
  step for step: half steps of e and rho, the velocity estimate
  vest = v + dt a, a half kick and a drift; the rates at the new positions use
  vest; then the second half kicks of v, e and rho.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import InputError
from ...neighbors import pairs_within
from ...physics.spam import kernel_w, kernel_wfd, pressure, sound_speed


class SpamStateError(Exception):
    """A state the continuum equations cannot continue from (the message says which particle and why)."""


@dataclass
class Rates:
    xdot: np.ndarray
    vdot: np.ndarray
    rhodot: np.ndarray
    edot: np.ndarray
    rho: np.ndarray  # the density used (the summation density when the scene sums)


class SpamRates:
    def __init__(self, sph, box, masses: np.ndarray):
        self.sph, self.h = sph, float(sph.h)
        self.m = np.asarray(masses, float)
        self.lo, self.hi = np.asarray(box.lo, float), np.asarray(box.hi, float)
        self.lengths, self.periodic = box.lengths, box.periodic
        self.dim = box.dimension
        self.skin = 0.3 * self.h
        for k, p in enumerate(self.periodic):
            if p and self.lengths[k] < 2.0 * (self.h + self.skin):
                self.skin = max(0.0, 0.5 * self.lengths[k] - self.h) * 0.999
        self.x_built = None
        self.evaluations = 0
        self.w0 = float(kernel_w(sph.density_kernel, np.zeros(1), self.h, self.dim)[0])

    def _pairs(self, x):
        if self.x_built is None or np.max(np.sum((x - self.x_built) ** 2, axis=1)) > (0.5 * self.skin) ** 2:
            i, j, _, _ = pairs_within(x, self.lo, self.hi, self.periodic, self.h + self.skin)
            d = x[i] - x[j]
            self.shift = np.zeros_like(d)
            for a in range(self.dim):
                if self.periodic[a]:
                    self.shift[:, a] = self.lengths[a] * np.round(d[:, a] / self.lengths[a])
            self.i, self.j, self.x_built = i, j, x.copy()
        d = x[self.i] - x[self.j] - self.shift
        r2 = np.sum(d * d, axis=1)
        near = r2 < self.h * self.h
        return self.i[near], self.j[near], d[near], r2[near]

    def summation_density(self, x) -> np.ndarray:
        i, j, _, r2 = self._pairs(x)
        w = kernel_w(self.sph.density_kernel, r2, self.h, self.dim)
        n = len(x)
        return self.m * self.w0 + np.bincount(i, self.m[j] * w, n) + np.bincount(j, self.m[i] * w, n)

    def __call__(self, x, v, rho, e) -> Rates:
        self.evaluations += 1
        sph, h, m, n = self.sph, self.h, self.m, len(x)
        i, j, d, r2 = self._pairs(x)
        lonely = np.setdiff1d(np.arange(n), np.union1d(i, j))
        if lonely.size and self.evaluations == 1:
            raise InputError(f"particle {int(lonely[0]) + 1} has no neighbour within h = {h:g} in the initial "
                             "state: a smooth particle must overlap others (move it, or raise h)")
        self.isolated_max = max(getattr(self, "isolated_max", 0), int(lonely.size))
        if sph.density == "summation":
            w = kernel_w(sph.density_kernel, r2, h, self.dim)
            rho = m * self.w0 + np.bincount(i, m[j] * w, n) + np.bincount(j, m[i] * w, n)
        if np.any(~(rho > 0)):
            k = int(np.argmin(np.where(np.isfinite(rho), rho, -np.inf)))
            raise SpamStateError(f"particle {k + 1} has density {float(rho[k]):.3g}: densities must be positive")
        try:
            pr2 = pressure(sph.eos, rho, e, sph.eos_dict) / (rho * rho)
        except InputError as err:
            raise SpamStateError(str(err)) from None
        wfd = kernel_wfd(sph.kernel, r2, h, self.dim)
        dv = v[i] - v[j]
        dvdr = np.sum(d * dv, axis=1)
        coef = pr2[i] + pr2[j]
        if sph.viscosity:
            c = sound_speed(sph.eos, rho, e, sph.eos_dict)
            mu = h * dvdr / (r2 + 0.01 * h * h)
            coef = coef + np.where(dvdr < 0.0, -sph.viscosity * (c[i] + c[j]) * mu / (rho[i] + rho[j]), 0.0)
        fpair = -m[i] * m[j] * coef * wfd  # force on i is fpair * d (LAMMPS's sign and order)
        vdot = np.zeros_like(x)
        for a in range(self.dim):
            fa = fpair * d[:, a]
            vdot[:, a] = (np.bincount(i, fa, n) - np.bincount(j, fa, n)) / m
        de_pair = -0.5 * fpair * dvdr  # per particle, to both i and j
        edot = (np.bincount(i, de_pair, n) + np.bincount(j, de_pair, n)) / m
        if sph.conductivity:
            esph = m * e
            q = 2.0 * m[i] * m[j] / (m[i] + m[j]) * ((rho[i] + rho[j]) / (rho[i] * rho[j])) \
                * (sph.conductivity * (esph[i] - esph[j]) * wfd)
            edot = edot + (np.bincount(i, q, n) - np.bincount(j, q, n)) / m
        rhodot = np.bincount(i, m[j] * dvdr * wfd, n) + np.bincount(j, m[i] * dvdr * wfd, n)
        xdot = v
        if sph.xsph:
            w = kernel_w(sph.kernel, r2, h, self.dim)
            rij = 0.5 * (rho[i] + rho[j]) if sph.xsph_mean == "arithmetic" else np.sqrt(rho[i] * rho[j])
            g = w / rij
            corr = np.zeros_like(x)
            for a in range(self.dim):
                corr[:, a] = np.bincount(i, -m[j] * dv[:, a] * g, n) + np.bincount(j, m[i] * dv[:, a] * g, n)
            xdot = v + sph.xsph * corr
        return Rates(xdot, vdot, rhodot, edot, rho)


def rk4_step(x, v, rho, e, dt, rates, continuity: bool):
    """Classic RK4 on (x, v, e, rho if continuity)."""
    def deriv(x, v, rho, e):
        r = rates(x, v, rho, e)
        return r.xdot, r.vdot, (r.rhodot if continuity else None), r.edot

    half = 0.5 * dt
    k1 = deriv(x, v, rho, e)
    y2 = [x + half * k1[0], v + half * k1[1], rho + half * k1[2] if continuity else rho, e + half * k1[3]]
    k2 = deriv(*y2)
    y3 = [x + half * k2[0], v + half * k2[1], rho + half * k2[2] if continuity else rho, e + half * k2[3]]
    k3 = deriv(*y3)
    y4 = [x + dt * k3[0], v + dt * k3[1], rho + dt * k3[2] if continuity else rho, e + dt * k3[3]]
    k4 = deriv(*y4)
    s = dt / 6.0
    x = x + s * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0])
    v = v + s * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1])
    e = e + s * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3])
    if continuity:
        rho = rho + s * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2])
    return x, v, rho, e


def sph_verlet_step(x, v, rho, e, r: Rates, dt, rates, continuity: bool):
    """One step of LAMMPS fix sph's scheme; ``r`` holds the rates at the current state (as LAMMPS keeps f,
    drho, desph between steps).  Returns the new state and its rates."""
    dtf = 0.5 * dt
    e = e + dtf * r.edot
    if continuity:
        rho = rho + dtf * r.rhodot
    vest = v + dt * r.vdot
    v = v + dtf * r.vdot
    x = x + dt * v
    r = rates(x, vest, rho, e)
    v = v + dtf * r.vdot
    e = e + dtf * r.edot
    rho = rho + dtf * r.rhodot if continuity else r.rho
    return x, v, rho, e, r
