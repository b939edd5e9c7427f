"""Compiled (numba) pair sums of the smooth-particle equations: summation density, forces, energy and density rates.

The NumPy path of :class:`twoview.engines.reference.terms.SpamTerm` makes an
array of every intermediate (kernel gradient, v_ij . r_ij, the pressure and
viscosity coefficient, the pair force) over all pairs and scatters them with
``np.bincount``.  Here one loop over the pairs does it all.  Each per-pair
quantity is computed with the same floating-point operations in the same order
as the NumPy expressions, and the scatter keeps, as bincount does, one sum over
the pairs in list order for the first particle of each pair and another for the
second, added together afterwards as the NumPy path adds its two bincounts.
The one difference is the cube of the kernel's (1 - r/h) or (1 - r^2/h^2): NumPy's
``t**3`` is its own vectorised pow, here it is t*t*t, and the two differ in the
last bit for about a quarter of the values.  So the paths agree to roundoff
(tested: 1e-13 of the largest force), not bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from ...physics.kernels import LUCY_NORMALISATION, LUCY_WFD_LAMMPS, QUARTIC_NORMALISATION, lucy_constant
from .compiled import numba

KERNEL_CODES = {"lucy": 0, "quartic": 1}


def kernel_constants(kind: str, h: float, dim: int) -> tuple[float, float, float]:
    """(cw, cg, ihsq): the scalar factors of w and of (1/r) dw/dr, computed as the NumPy kernels compute them."""
    ihsq = 1.0 / (h * h)
    if kind == "lucy":
        cw = lucy_constant(h, dim)
        cg = -LUCY_WFD_LAMMPS[dim] if dim in (2, 3) else -12.0 * LUCY_NORMALISATION[dim]
    else:
        cw = QUARTIC_NORMALISATION[dim]
        cg = -8.0 * QUARTIC_NORMALISATION[dim] / h ** (dim + 2)
    return cw, cg, ihsq


if numba is not None:
    from numba import njit

    @njit(cache=True)
    def _w(code, r2, h, dim, cw, ihsq):
        """w(r) for a squared distance: twoview.physics.kernels.kernel_w's operations."""
        if code == 0:
            s = math.sqrt(r2) / h
            t = max(1.0 - s, 0.0)
            return cw * (1.0 + 3.0 * s) * (t * t * t)
        t = max(1.0 - r2 * ihsq, 0.0)
        t = t * t
        t = t * t
        if dim == 3:
            return cw * t * ihsq * (1.0 / h)
        return cw * t * ihsq

    @njit(cache=True)
    def _wfd(code, r2, h, dim, cg, ihsq, hpow):
        """(1/r) dw/dr: kernel_wfd's operations (Lucy in LAMMPS's order)."""
        if code == 0:
            w = max(h - math.sqrt(r2), 0.0)
            if dim == 2:
                return cg * w * w * ihsq * ihsq * ihsq
            if dim == 3:
                return cg * w * w * ihsq * ihsq * ihsq * (1.0 / h)
            return cg * w * w / hpow
        t = max(1.0 - r2 / (h * h), 0.0)
        return cg * (t * t * t)

    # The kernels write into arrays passed in and return nothing: a numba function that returns an array runs
    # Python code on the way out, where a Ctrl-C or SIGTERM would surface as a SystemError (compiled._call).
    @njit(cache=True)
    def partner_counts(i, j, c):
        """c[k] = how many listed partners particle k has (zero: no neighbour within range)."""
        c[:] = 0
        for p in range(i.shape[0]):
            c[i[p]] += 1
            c[j[p]] += 1

    @njit(cache=True)
    def summation_density(i, j, r2, m, code, h, dim, cw, ihsq, w0, out):
        """out[k] = rho_k = m_k w(0) + sum over pairs of m_partner w_ij (density_sum's two bincounts, then
        their sum)."""
        n = m.shape[0]
        a = np.zeros(n)
        b = np.zeros(n)
        for p in range(i.shape[0]):
            w = _w(code, r2[p], h, dim, cw, ihsq)
            a[i[p]] += m[j[p]] * w
            b[j[p]] += m[i[p]] * w
        for k in range(n):
            out[k] = m[k] * w0 + a[k] + b[k]

    @njit(cache=True)
    def pair_rates(i, j, d, r2, v, m, pr2, c, rho, h, visc, mu_eps, code, dim, cg, ihsq, hpow, continuity,
                   keep_wfd, force, edot, rhodot, wfd_out):
        """Forces (added into ``force``), e-dot (into ``edot``) and, with ``continuity``, rho-dot (into
        ``rhodot``) of SpamTerm's equations; ``wfd_out`` receives (1/r) dw/dr per pair when ``keep_wfd``.

        ``visc`` = 0 skips the viscosity (as the NumPy path does); ``mu_eps`` = 0.01 h^2 as it computes it."""
        n, npairs = m.shape[0], i.shape[0]
        fi = np.zeros((n, dim))
        fj = np.zeros((n, dim))
        ei = np.zeros(n)
        ej = np.zeros(n)
        ri = np.zeros(n)
        rj = np.zeros(n)
        nvisc = -visc
        for p in range(npairs):
            a, b = i[p], j[p]
            wfd = _wfd(code, r2[p], h, dim, cg, ihsq, hpow)
            if keep_wfd:
                wfd_out[p] = wfd
            dvdr = d[p, 0] * (v[a, 0] - v[b, 0])
            for k in range(1, dim):
                dvdr = dvdr + d[p, k] * (v[a, k] - v[b, k])
            coef = pr2[a] + pr2[b]
            if visc != 0.0:
                mu = h * dvdr / (r2[p] + mu_eps)
                if dvdr < 0.0:
                    coef = coef + nvisc * (c[a] + c[b]) * mu / (rho[a] + rho[b])
                else:
                    coef = coef + 0.0
            fpair = -m[a] * m[b] * coef * wfd
            for k in range(dim):
                fa = fpair * d[p, k]
                fi[a, k] += fa
                fj[b, k] += fa
            de = -0.5 * fpair * dvdr
            ei[a] += de
            ej[b] += de
            if continuity:
                ri[a] += m[b] * dvdr * wfd
                rj[b] += m[a] * dvdr * wfd
        for q in range(n):
            for k in range(dim):
                force[q, k] = force[q, k] + (fi[q, k] - fj[q, k])
            edot[q] = (ei[q] + ej[q]) / m[q]
            if continuity:
                rhodot[q] = ri[q] + rj[q]
