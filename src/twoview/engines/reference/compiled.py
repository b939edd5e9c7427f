"""Compiled (numba) kernels for the short-ranged pair sums: the Verlet-list build and the pair forces.

The NumPy path (twoview.neighbors, terms.PairTerm) makes a temporary array for
every stage of a pair sum and finds its pairs through scipy's k-d tree and an
argsort.  Here each stage is one loop over the particles or the pairs:

* The list build is a cell list.  Particles are counting-sorted into cells at
  least (cutoff + skin) / s wide (s = 1, 2 or 3, see CELL_FILL), so that every
  partner of a particle lies within s cells of its own along each axis (cells
  too far apart to hold a pair left out).  The particles are then numbered in
  cell order (the "labels": cell by cell, in increasing index within a cell),
  so that a cell's members are consecutive labels.  The row of label p holds
  its partners q > p: the members of its own cell after p and all members of
  the neighbour cells numbered above its cell, visited in increasing cell
  number, so each row comes out sorted with no sort and every unordered pair is
  met once.  Candidates are measured on positions wrapped into the box (each a
  whole number k of periods from the position as given), which brings the
  periodic image of every neighbour cell to one shift per run of cells, and
  kept when r < cutoff + skin; where rounding could tip that test, the
  operations of twoview.neighbors.pairs_within on the positions as given decide,
  so the list holds exactly the pairs pairs_within finds.  Rows are compressed:
  ``offsets`` (N + 1), ``partners`` (M, int32), and the periodic image of each
  pair between the wrapped positions, ``images`` (M, d, in -1, 0, 1).

* The force kernel takes the positions by label less their k periods, walks the
  rows (neighbours are close in memory), evaluates Lucy's or the Poly8 potential
  for every listed pair with no branch on the distance (pairs beyond the range
  give exact zeros), adds fscalar (x_p - x_q) to p and subtracts it from q, and
  adds the sums to the forces of the particles the labels stand for.  Its sums
  run in another order than the NumPy path's, so the two agree to roundoff, not
  bit for bit; the order is fixed by the positions at the build, so a run
  repeats itself exactly, and a checkpoint restores it (CompiledVerletList
  .restore).

* The same pairs in the order of pairs_within (i < j in the particles' own
  numbering, sorted by (i, j)) come from two counting sorts of the rows; the
  smooth-particle sums use that order, with the image numbers round((x_i -
  x_j) / L), so that their separations are the NumPy path's numbers; so do
  checkpoints and the NumPy sums.

Images: a pair the list holds is within cutoff + skin at the build, cutoff +
skin is at most half of every periodic length, and each particle moves by at
most skin/2 between builds; the pair's other images are then farther than the
cutoff, so the stored image is the nearest one whenever the pair interacts, as
with the NumPy path's stored shift.

Which path runs: :func:`active` says "numba" when numba imports and the
environment variable TWOVIEW_KERNELS is not "numpy"; the NumPy path is complete
on its own.  The kernels are compiled at their first call and cached on disk
beside this file.
"""

from __future__ import annotations

import math
import os

import numpy as np

from ...neighbors import VerletList, checked_pair_search_inputs
from ...space import image_shift

try:
    import numba
    from numba import njit
except ImportError:  # pragma: no cover - the NumPy path runs everything
    numba = None

ENV = "TWOVIEW_KERNELS"
# Cells are made this much (relative) wider than (list range) / s, so that rounding in the cell index of a position
# can never put two particles closer than the range more than s cells apart.
CELL_MARGIN = 1e-9
# Cells are (cutoff + skin) / s wide: thinner cells leave fewer candidates beyond the range, at the cost of more
# cells to visit.  s is the largest of 1, 2, 3 that leaves CELL_FILL particles in a cell on average (measured: the
# 2D Lucy fluid is fastest at s = 2, ~15 a cell; a 3D fluid at s = 2 with ~10 a cell and at s = 1 with ~19 rather
# than s = 2 with ~2; a 1D chain at s = 3).
CELL_FILL = 8.0


def available() -> bool:
    """Whether the compiled kernels can run here (numba imports)."""
    return numba is not None


def active() -> str:
    """The pair-sum kernels in use: "numba", or "numpy" (numba missing, or TWOVIEW_KERNELS=numpy)."""
    if os.environ.get(ENV, "").strip().lower() == "numpy" or numba is None:
        return "numpy"
    return "numba"


if numba is not None:

    @njit(cache=True, error_model="numpy")
    def _cells(x, lo3, len3, per3, dim, reach, sub):
        """Counting sort of the particles into cells no narrower than ``reach / sub`` along any axis.

        Returns (rel (N, dim): the positions from the grid's corner, wrapped into [0, L) on periodic axes,
        ncell (3,), width (3,) of the cells, start (C + 1,), members (N,)): cell c holds particles
        members[start[c]:start[c + 1]], in increasing index.  Periodic axes: the length cut into equal cells.
        Open axes: the grid spans the particles' extent.  Axes beyond ``dim`` are one cell.  The grid is
        coarsened (cells only grow) to at most ~2N cells."""
        n = x.shape[0]
        origin = np.zeros(3)
        length = np.zeros(3)
        ncell = np.ones(3, dtype=np.int64)
        width = reach * (1.0 + CELL_MARGIN) / sub
        for a in range(dim):
            if per3[a]:
                origin[a] = lo3[a]
                length[a] = len3[a]
            else:
                xmin = x[0, a]
                xmax = x[0, a]
                for p in range(1, n):
                    v = x[p, a]
                    xmin = min(xmin, v)
                    xmax = max(xmax, v)
                origin[a] = xmin
                length[a] = xmax - xmin
            ncell[a] = max(1, int(np.floor(min(length[a] / width, 2.0 * n + 1.0))))
        while ncell[0] * ncell[1] * ncell[2] > 2 * n + 1:  # sparse open axes
            a = int(np.argmax(ncell))
            ncell[a] = max(1, ncell[a] // 2)
        scale = np.zeros(3)
        for a in range(dim):
            if length[a] > 0.0:
                scale[a] = ncell[a] / length[a]
        ncells = ncell[0] * ncell[1] * ncell[2]
        start = np.zeros(ncells + 1, dtype=np.int64)
        lin = np.empty(n, dtype=np.int64)
        rel = np.empty((n, dim))
        for p in range(n):
            lc = 0
            stride = 1
            for a in range(dim):
                v = x[p, a] - origin[a]
                if per3[a]:
                    v = np.mod(v, length[a])
                rel[p, a] = v
                c = min(max(int(np.floor(v * scale[a])), 0), ncell[a] - 1)
                lc += stride * c
                stride *= ncell[a]
            lin[p] = lc
            start[lc + 1] += 1
        for c in range(ncells):
            start[c + 1] += start[c]
        fill = start[:-1].copy()
        members = np.empty(n, dtype=np.int64)
        for p in range(n):
            members[fill[lin[p]]] = p
            fill[lin[p]] += 1
        width = np.zeros(3)
        for a in range(dim):
            width[a] = length[a] / ncell[a]
        return rel, ncell, width, start, members

    @njit(cache=True, error_model="numpy")
    def _stencil(ncell, width, per3, sub, reach):
        """Neighbour-cell offsets (K, 3): -sub .. sub along each axis, or each cell once on a periodic axis too
        short for that (so that no two offsets reach the same cell), less the offsets whose cells lie too far
        apart to hold a pair: points in cells o apart along an axis of cells w wide are more than
        (|o| - 1) w apart there, so an offset with sum_a ((|o_a| - 1) w_a)^2 above reach^2 (with a relative
        slack of 1e-6 for the rounding of the cell indices) is left out."""
        steps = np.zeros((3, 2 * sub + 1), dtype=np.int64)
        nsteps = np.zeros(3, dtype=np.int64)
        whole = np.zeros(3, dtype=np.bool_)  # every cell of the axis, in one or two steps: no gap
        for a in range(3):
            nc = ncell[a]
            if nc == 1:
                nsteps[a] = 1
                whole[a] = True
            elif per3[a] and nc < 2 * sub + 1:
                for k in range(nc):
                    steps[a, k] = k
                nsteps[a] = nc
                whole[a] = True
            else:
                for k in range(2 * sub + 1):
                    steps[a, k] = k - sub
                nsteps[a] = 2 * sub + 1
        offsets = np.zeros((nsteps[0] * nsteps[1] * nsteps[2], 3), dtype=np.int64)
        k = 0
        for t2 in range(nsteps[2]):
            for t1 in range(nsteps[1]):
                for t0 in range(nsteps[0]):
                    o = (steps[0, t0], steps[1, t1], steps[2, t2])
                    gap2 = 0.0
                    for a in range(3):
                        if not whole[a]:
                            g = max(abs(o[a]) - 1, 0) * width[a]
                            gap2 += g * g
                    if gap2 > reach * reach * (1.0 + 1e-6):
                        continue
                    offsets[k, 0], offsets[k, 1], offsets[k, 2] = o
                    k += 1
        return offsets[:k]

    @njit(cache=True, error_model="numpy")
    def _neighbour_cells(c, ncell, per3, offsets, nb, wraps):
        """The cells within the stencil of cell c (itself included, each once), in increasing number, in
        nb[:k], and in wraps[:k] how each was reached through the periodic edges: W_a = -1, 0 or 1 periods
        along axis a (cell number c_a + o_a - W_a n_a), coded (W_0 + 1) + 3 (W_1 + 1) + 9 (W_2 + 1).
        Returns k."""
        nc0, nc1, nc2 = ncell[0], ncell[1], ncell[2]
        a0 = c % nc0
        a1 = (c // nc0) % nc1
        a2 = c // (nc0 * nc1)
        k = 0
        for t in range(offsets.shape[0]):
            c0 = a0 + offsets[t, 0]
            w0 = 0
            if per3[0]:
                w0 = c0 // nc0
                c0 -= w0 * nc0
            elif c0 < 0 or c0 >= nc0:
                continue
            c1 = a1 + offsets[t, 1]
            w1 = 0
            if per3[1]:
                w1 = c1 // nc1
                c1 -= w1 * nc1
            elif c1 < 0 or c1 >= nc1:
                continue
            c2 = a2 + offsets[t, 2]
            w2 = 0
            if per3[2]:
                w2 = c2 // nc2
                c2 -= w2 * nc2
            elif c2 < 0 or c2 >= nc2:
                continue
            v = c0 + nc0 * (c1 + nc1 * c2)
            code = (w0 + 1) + 3 * (w1 + 1) + 9 * (w2 + 1)
            u = k  # insertion: the offsets come in increasing cell number but through a periodic edge
            while u > 0 and nb[u - 1] > v:
                nb[u] = nb[u - 1]
                wraps[u] = wraps[u - 1]
                u -= 1
            nb[u] = v
            wraps[u] = code
            k += 1
        return k

    @njit(cache=True, error_model="numpy")
    def _occupancy(x, lo3, len3, per3, dim, reach):
        """Particles per occupied cell of the grid one ``reach`` wide."""
        start = _cells(x, lo3, len3, per3, dim, reach, 1)[3]
        occupied = 0
        for c in range(start.size - 1):
            occupied += start[c + 1] > start[c]
        return x.shape[0] / max(occupied, 1)

    @njit(cache=True, error_model="numpy")
    def _exact_pair(dimtag, xr, kk, p, q, per3, len3, reach2):
        """pairs_within's test for labels p, q: d = x_p - x_q, d - L round(d / L) on periodic axes, kept when
        sum d^2 <= reach2.  Returns (kept, and per axis the cell image W = round(d / L) - (k_p - k_q))."""
        dim = len(dimtag)
        r2 = 0.0
        w = np.zeros(3, dtype=np.int64)
        for a in range(dim):
            d = xr[p, a] - xr[q, a]
            if per3[a]:
                image = np.rint(d / len3[a])
                d -= len3[a] * image
                w[a] = int(image) - (kk[p, a] - kk[q, a])
            r2 += d * d
        return r2 <= reach2, w[0], w[1], w[2]

    @njit(cache=True, error_model="numpy")
    def _scan(dimtag, us, xr, kk, ncell, start, stencil, per3, len3, reach2, band, exact, c_first, offsets,
              partners, images, shifted, m):
        """The rows of the labels in cells c_first, c_first + 1, ..., until done or out of room.

        The neighbour cells of cell c numbered from c on are merged into runs of consecutive numbers reached
        through the same periodic edges W (cell number c_a + o_a - W_a n_a), each a range of consecutive
        labels.  Candidate (p, q) of a run: u_p - u_q - L W from the wrapped positions ``us`` is the pair's
        nearest image to within rounding, so its r2 decides (kept when r2 <= reach2, the test sqrt(r2) <
        reach of pairs_within: :func:`kept_below`), except within ``band`` of reach2, where the rounding
        could tip it, and everywhere with ``exact`` (a periodic length too short for the cell images to be
        the nearest ones): there pairs_within's own operations on the positions ``xr`` decide
        (:func:`_exact_pair`).  A pair's image is W: in the positions less k L, k = ``kk`` the periods each
        lies away from the box, (x_p - k_p L) - (x_q - k_q L) - L W is its nearest image.  A candidate is
        written at slot m whatever the test says, and m advances only when it is kept: no branch on the
        test.  ``shifted[p]`` says whether row p holds a pair with a nonzero image.  Returns (the first cell
        not done, m)."""
        dim = len(dimtag)
        ncells = start.size - 1
        l0, l1, l2 = len3
        lo_band = reach2 - band
        hi_band = reach2 + band
        cap = partners.size
        kmax = stencil.shape[0]
        nb = np.empty(kmax, dtype=np.int64)
        wraps = np.empty(kmax, dtype=np.int64)
        run_lo = np.empty(kmax, dtype=np.int64)
        run_hi = np.empty(kmax, dtype=np.int64)
        run_wrap = np.empty((kmax, 3), dtype=np.int64)
        for c in range(c_first, ncells):
            s, e = start[c], start[c + 1]
            if s == e:
                continue
            k = _neighbour_cells(c, ncell, per3, stencil, nb, wraps)
            nr = 0
            last = -2
            for t in range(k):
                cc = nb[t]
                if cc < c:
                    continue
                if nr > 0 and cc == last + 1 and wraps[t] == wraps[t - 1]:
                    run_hi[nr - 1] = start[cc + 1]
                else:
                    run_lo[nr] = start[cc]
                    run_hi[nr] = start[cc + 1]
                    w = wraps[t]
                    run_wrap[nr, 0] = w % 3 - 1
                    run_wrap[nr, 1] = (w // 3) % 3 - 1
                    run_wrap[nr, 2] = w // 9 - 1
                    nr += 1
                last = cc
            ahead = 0
            for r in range(nr):
                ahead += run_hi[r] - run_lo[r]
            if m + (e - s) * ahead > cap:
                return c, m
            for p in range(s, e):
                row_shifted = False
                for r in range(nr):
                    first = max(run_lo[r], p + 1)  # the first run holds cell c itself: its members after p
                    w0, w1, w2 = run_wrap[r, 0], run_wrap[r, 1], run_wrap[r, 2]
                    wrapped = (w0 != 0) | (w1 != 0) | (w2 != 0)
                    e0 = us[p, 0] - l0 * w0
                    e1 = (us[p, 1] - l1 * w1) if dim > 1 else 0.0
                    e2 = (us[p, 2] - l2 * w2) if dim > 2 else 0.0
                    m_run = m
                    for q in range(first, run_hi[r]):
                        d0 = e0 - us[q, 0]
                        r2 = d0 * d0
                        if dim > 1:
                            d1 = e1 - us[q, 1]
                            r2 += d1 * d1
                        if dim > 2:
                            d2 = e2 - us[q, 2]
                            r2 += d2 * d2
                        partners[m] = q
                        if exact | ((r2 > lo_band) & (r2 < hi_band)):  # rare: pairs_within's operations decide
                            keep, v0, v1, v2 = _exact_pair(dimtag, xr, kk, p, q, per3, len3, reach2)
                            images[m, 0] = v0 * keep
                            if dim > 1:
                                images[m, 1] = v1 * keep
                            if dim > 2:
                                images[m, 2] = v2 * keep
                            row_shifted |= keep & ((v0 != 0) | (v1 != 0) | (v2 != 0))
                            m += keep
                            continue
                        keep = r2 <= reach2
                        if wrapped:  # a slot left by a rejected candidate keeps image 0
                            images[m, 0] = w0 * keep
                            if dim > 1:
                                images[m, 1] = w1 * keep
                            if dim > 2:
                                images[m, 2] = w2 * keep
                        m += keep
                    row_shifted |= wrapped & (m > m_run)
                offsets[p + 1] = m
                shifted[p] = row_shifted
        return ncells, m

    @njit(cache=True, error_model="numpy")
    def _labels(x, lo3, len3, per3, dim, reach, sub, perm, kk):
        """The cell grid of the positions, and what the build keeps of them by label: writes perm (N,) (the
        particle of each label) and kk (N, dim) (the periods between each position and the box on periodic
        axes, 0 on open ones); returns (us (N, dim) the wrapped positions, xr (N, dim) the positions as given,
        ncell, width, start)."""
        n = x.shape[0]
        rel, ncell, width, start, members = _cells(x, lo3, len3, per3, dim, reach, sub)
        us = np.empty((n, dim))
        xr = np.empty((n, dim))
        for p in range(n):
            i = members[p]
            perm[p] = i
            for a in range(dim):
                us[p, a] = rel[i, a]
                xr[p, a] = x[i, a]
                kk[p, a] = int(np.rint(((x[i, a] - lo3[a]) - rel[i, a]) / len3[a])) if per3[a] else 0
        return us, xr, ncell, width, start

    @njit(cache=True, error_model="numpy")
    def _room_needed(c_first, ncell, start, stencil, per3):
        """An upper bound on the pairs of the cells from c_first on: each member times the members of the
        neighbour cells it scans."""
        kmax = stencil.shape[0]
        nb = np.empty(kmax, dtype=np.int64)
        wraps = np.empty(kmax, dtype=np.int64)
        total = 0
        for c in range(c_first, start.size - 1):
            if start[c + 1] == start[c]:
                continue
            k = _neighbour_cells(c, ncell, per3, stencil, nb, wraps)
            ahead = 0
            for t in range(k):
                if nb[t] >= c:
                    ahead += start[nb[t] + 1] - start[nb[t]]
            total += (start[c + 1] - start[c]) * ahead
        return total

    @njit(cache=True, error_model="numpy")
    def _build(dimtag, x, lo3, len3, per3, reach, reach2, sub, perm, kk, offsets, shifted, partners, images, dirty):
        """The pairs closer than ``reach`` as rows of labels, written into perm (N,): the particle of each
        label, kk (N, d): the periods of each label's position, offsets (N + 1,), shifted (N,): the rows with
        a nonzero image, partners (room for M,) int32 and images (room for M, d) int8: the nearest image of
        pair k is (x_p - k_p L) - (x_q - k_q L) - L images[k].  ``images[:dirty]`` may hold an earlier
        list's images; the rest is zero.  Returns (M, 0), or (-1, room needed) if partners is too short.
        (Arrays come in and numbers go out: a call that hands arrays back to Python runs Python code, where
        a signal would surface as an error of the call rather than as KeyboardInterrupt.)"""
        dim = len(dimtag)
        n = x.shape[0]
        us, xr, ncell, width, start = _labels(x, lo3, len3, per3, dim, reach, sub, perm, kk)
        stencil = _stencil(ncell, width, per3, sub, reach)
        # How far the wrapped positions' separations can stray from pairs_within's by rounding: a few units in
        # the last place of the largest magnitudes involved, per axis; r2 then within ``band`` of its value.
        big = 0.0
        exact = False  # a periodic axis of fewer cells than the stencil spans, or a range near half its length
        for a in range(dim):
            big = max(big, abs(lo3[a]) + len3[a] if per3[a] else 0.0)
            exact |= per3[a] and (ncell[a] < 2 * sub + 1 or reach * (1.0 + 1e-6) > 0.49 * len3[a])
        for p in range(n):
            for a in range(dim):
                big = max(big, abs(xr[p, a]))
        err = 64.0 * 2.0 ** -53 * (2.0 * big + max(len3[0], len3[1], len3[2]))
        band = 4.0 * dim * reach * err + dim * err * err + 16.0 * 2.0 ** -53 * reach2
        offsets[0] = 0
        for p in range(n):
            shifted[p] = False
        for k in range(min(dirty, images.shape[0])):
            for a in range(dim):
                images[k, a] = 0
        c, m = _scan(dimtag, us, xr, kk, ncell, start, stencil, per3, len3, reach2, band, exact, 0, offsets,
                     partners, images, shifted, 0)
        if c < start.size - 1:
            return -1, m + _room_needed(c, ncell, start, stencil, per3)
        return m, 0

    @njit(cache=True, error_model="numpy")
    def _to_sorted(perm, kk, offsets, partners, images, rows, out_j, out_images):
        """The rows of labels as rows of the particles' own numbers: pair (p, q) becomes (i, j) = (perm[p],
        perm[q]) ordered so that i < j, rows i in increasing order, partners j increasing within a row, with
        its image number round((x_i - x_j) / L) = W + k_p - k_q (negated if swapped), int32.  Two stable
        counting sorts: the pairs go into buckets by j, then, bucket after bucket, into their rows i.  Writes
        rows (N + 1,), out_j (M,) and out_images (M, d)."""
        n = perm.size
        m = partners.size
        dim = images.shape[1]
        by_j = np.zeros(n + 1, dtype=np.int64)
        rows[:] = 0
        for p in range(n):
            a = perm[p]
            for k in range(offsets[p], offsets[p + 1]):
                b = perm[partners[k]]
                by_j[max(a, b) + 1] += 1
                rows[min(a, b) + 1] += 1
        for i in range(n):
            by_j[i + 1] += by_j[i]
            rows[i + 1] += rows[i]
        fill = by_j[:-1].copy()
        first = np.empty(m, dtype=np.int32)
        bucket_images = np.empty((m, dim), dtype=np.int32)
        for p in range(n):
            a = perm[p]
            for k in range(offsets[p], offsets[p + 1]):
                q = partners[k]
                b = perm[q]
                sign = 1 if a < b else -1
                u = fill[max(a, b)]
                first[u] = min(a, b)
                for ax in range(dim):
                    bucket_images[u, ax] = sign * (images[k, ax] + kk[p, ax] - kk[q, ax])
                fill[max(a, b)] += 1
        fill = rows[:-1].copy()
        for j in range(n):
            for u in range(by_j[j], by_j[j + 1]):
                i = first[u]
                v = fill[i]
                out_j[v] = j
                for ax in range(dim):
                    out_images[v, ax] = bucket_images[u, ax]
                fill[i] += 1
        return m

    @njit(cache=True, error_model="numpy")
    def _moved_beyond(x, x_built, limit2):
        """Whether some particle moved by more than sqrt(limit2) since the build (NaN counts as moved)."""
        n, d = x.shape
        for p in range(n):
            s = 0.0
            for a in range(d):
                da = x[p, a] - x_built[p, a]
                s += da * da
            if not s <= limit2:
                return True
        return False

    @njit(cache=True, error_model="numpy")
    def _within_count(dimtag, x, offsets, partners, images, len3, cut2):
        """How many listed pairs have r2 = |x_i - x_j - L * image|^2 < cut2."""
        dim = len(dimtag)
        n = x.shape[0]
        m = 0
        for i in range(n):
            for k in range(offsets[i], offsets[i + 1]):
                j = partners[k]
                r2 = 0.0
                for a in range(dim):
                    da = (x[i, a] - x[j, a]) - len3[a] * images[k, a]
                    r2 += da * da
                m += r2 < cut2
        return m

    @njit(cache=True, error_model="numpy")
    def _within_fill(dimtag, x, offsets, partners, images, len3, cut2, ii, jj, dd, rr):
        """Writes (i, j, d = x_i - x_j - L * image, r2) of the listed pairs with r2 < cut2, in list order."""
        dim = len(dimtag)
        n = x.shape[0]
        dv = np.empty(dim)
        q = 0
        for i in range(n):
            for k in range(offsets[i], offsets[i + 1]):
                j = partners[k]
                r2 = 0.0
                for a in range(dim):
                    da = (x[i, a] - x[j, a]) - len3[a] * images[k, a]
                    dv[a] = da
                    r2 += da * da
                if r2 < cut2:
                    ii[q], jj[q], rr[q] = i, j, r2
                    for a in range(dim):
                        dd[q, a] = dv[a]
                    q += 1
        return q

    @njit(cache=True, error_model="numpy")
    def _pair_forces(kind, dimtag, x, perm, kk, offsets, partners, images, shifted, len3, c0, c1, c2, force, xs,
                     fneg):
        """Adds the pair forces of the rows of labels to ``force`` (N, d); returns the potential energy.

        kind 0, Lucy: c0 = 1/h, c1 = C_d/h^d, c2 = 12 C_d/h^(d+2); s = r/h, t = max(1 - s, 0),
        fscalar = c2 t^2, phi = c1 (1 + 3 s) t^3.  kind 1, Poly8: u = max(2 - r^2, 0), fscalar =
        16 (u^7 - u^3), phi = u^8 - 2 u^4 (the operations of Lucy.evaluate_rsq and Poly8.evaluate_rsq).
        The positions are taken by label less the periods they had at the build (k L), so that a pair's
        nearest image is x_p - x_q - L images[k] with images in -1, 0, 1; rows without a nonzero image
        (``shifted`` false: all but those across a periodic edge) skip that term.  Every listed pair is
        evaluated, so that no branch depends on the distance.  The force on a label is the sum along its row
        minus the sum over the rows it is a partner in (all earlier: p < q in every pair); the energy is
        summed per row, the rows in blocks of 128, and the blocks (so that its rounding error grows as ~3
        sqrt(128) units in the last place rather than sqrt(M)).  ``xs`` and ``fneg`` (N, d) are scratch
        room."""
        dim = len(dimtag)
        n = perm.size
        l0, l1, l2 = len3
        for p in range(n):
            for a in range(dim):
                xs[p, a] = x[perm[p], a] - len3[a] * kk[p, a]
                fneg[p, a] = 0.0
        pe = 0.0
        block = 0.0
        for p in range(n):
            x0 = xs[p, 0]
            x1 = xs[p, 1] if dim > 1 else 0.0
            x2 = xs[p, 2] if dim > 2 else 0.0
            f0 = 0.0
            f1 = 0.0
            f2 = 0.0
            row = 0.0
            across = shifted[p]
            for k in range(offsets[p], offsets[p + 1]):
                q = partners[k]
                d0 = x0 - xs[q, 0]
                d1 = 0.0
                d2 = 0.0
                if dim > 1:
                    d1 = x1 - xs[q, 1]
                if dim > 2:
                    d2 = x2 - xs[q, 2]
                if across:
                    d0 -= l0 * images[k, 0]
                    if dim > 1:
                        d1 -= l1 * images[k, 1]
                    if dim > 2:
                        d2 -= l2 * images[k, 2]
                r2 = d0 * d0
                if dim > 1:
                    r2 += d1 * d1
                if dim > 2:
                    r2 += d2 * d2
                if kind == 0:
                    s = np.sqrt(r2) * c0
                    t = np.maximum(1.0 - s, 0.0)
                    fs = t * t
                    row += ((s * 3.0 + 1.0) * t) * fs
                    fs = fs * c2
                else:
                    u = np.maximum(2.0 - r2, 0.0)
                    u2 = u * u
                    u3 = u2 * u
                    u4 = u2 * u2
                    row += u4 * u4 - 2.0 * u4
                    fs = (u4 * u3 - u3) * 16.0
                g = fs * d0
                f0 += g
                fneg[q, 0] += g
                if dim > 1:
                    g = fs * d1
                    f1 += g
                    fneg[q, 1] += g
                if dim > 2:
                    g = fs * d2
                    f2 += g
                    fneg[q, 2] += g
            block += row
            if p % 128 == 127:
                pe += block
                block = 0.0
            i = perm[p]
            force[i, 0] += f0 - fneg[p, 0]
            if dim > 1:
                force[i, 1] += f1 - fneg[p, 1]
            if dim > 2:
                force[i, 2] += f2 - fneg[p, 2]
        pe += block
        return c1 * pe if kind == 0 else pe


def kept_below(reach: float) -> float:
    """The largest double r2 with sqrt(r2) < reach: as the square root rounds correctly and never decreases,
    sqrt(r2) < reach exactly when r2 <= kept_below(reach), one comparison with no root."""
    r2 = reach * reach
    while r2 > 0.0 and not math.sqrt(r2) < reach:
        r2 = math.nextafter(r2, -math.inf)
    while math.sqrt(math.nextafter(r2, math.inf)) < reach:
        r2 = math.nextafter(r2, math.inf)
    return r2


def _padded(values, fill):
    v = tuple(values)
    return v + (fill,) * (3 - len(v))


def _image_numbers(x, a, b, lengths, periodic):
    """round((x_a - x_b) / L) on the periodic axes, 0 on the open ones ((M, d) float64): the nearest-image
    numbers of pairs (a, b), computed as twoview.space.image_shift computes the shift."""
    q = np.zeros((len(a), x.shape[1]))
    for k, per in enumerate(periodic):
        if per:
            q[:, k] = np.round((x[a, k] - x[b, k]) / lengths[k])
    return q


def _shifted_rows(offsets, images):
    """Whether each row holds a pair with a nonzero image number."""
    n = len(offsets) - 1
    rows = np.repeat(np.arange(n), np.diff(offsets))
    out = np.zeros(n, dtype=bool)
    out[rows[np.any(images != 0, axis=1)]] = True
    return out


def rows_to_pairs(offsets, partners):
    """(i, j) int64 arrays of a list held as rows."""
    i = np.repeat(np.arange(len(offsets) - 1, dtype=np.int64), np.diff(offsets))
    return i, partners.astype(np.int64)


class _Geometry:
    """What the kernels take of a box: the axes as tuples (their number fixes the compiled variant)."""

    def __init__(self, lo, lengths, periodic, reach: float):
        self.dimtag = tuple(bool(p) for p in periodic)
        self.lo3 = _padded((float(v) for v in lo), 0.0)
        self.len3 = _padded((float(v) for v in lengths), 1.0)
        self.per3 = _padded(self.dimtag, False)
        self.lengths, self.periodic = np.asarray(lengths, float), self.dimtag
        self.reach, self.reach2 = float(reach), kept_below(float(reach))

    def split(self, x) -> int:
        """How many cells the range spans for positions x: the largest s of 1, 2, 3 that leaves CELL_FILL
        particles on average in the occupied cells (those of a grid one range wide, s^d to a cell)."""
        per_cell = _call(_occupancy, x, self.lo3, self.len3, self.per3, x.shape[1], self.reach)
        return max([1] + [s for s in (2, 3) if per_cell / s ** x.shape[1] >= CELL_FILL])

    def build(self, x, room=None):
        """(perm, kk, offsets, partners, images, shifted, room) of the pairs closer than ``reach`` (x checked,
        contiguous): rows of labels (see _build); ``room`` (partners, images, how much of images is
        written) the arrays they are written into, kept for the next build."""
        n, d = x.shape
        perm = np.arange(n, dtype=np.int64)
        kk = np.zeros((n, d), dtype=np.int64)
        offsets = np.zeros(n + 1, dtype=np.int64)
        shifted = np.zeros(n, dtype=bool)
        if room is None:
            room = (np.empty(0, dtype=np.int32), np.zeros((0, d), dtype=np.int8), 0)
        partners, images, dirty = room
        if n < 2:
            return perm, kk, offsets, partners[:0], images[:0], shifted, room
        args = (self.dimtag, x, self.lo3, self.len3, self.per3, self.reach, self.reach2, self.split(x), perm, kk,
                offsets, shifted)
        m, needed = _call(_build, *args, partners, images, dirty)
        if m < 0:  # room for the most the cells could hold (memory is taken only where it is written)
            partners = np.empty(needed + 64, dtype=np.int32)
            images = np.zeros((needed + 64, d), dtype=np.int8)
            m, _ = _call(_build, *args, partners, images, 0)
        room = (partners, images, max(dirty, m))
        return perm, kk, offsets, partners[:m], images[:m], shifted, room

    def relabel(self, x, i, j):
        """The rows of labels of the pairs (i, j) (i < j, sorted) found at positions x, as the build makes
        them: (perm, kk, offsets, partners, images, shifted, room)."""
        n, d = x.shape
        if n < 2:
            return self.build(x)
        perm = np.empty(n, dtype=np.int64)
        kk = np.empty((n, d), dtype=np.int64)
        _call(_labels, x, self.lo3, self.len3, self.per3, d, self.reach, self.split(x), perm, kk)
        label = np.empty(n, dtype=np.int64)
        label[perm] = np.arange(n)
        p, q = np.minimum(label[i], label[j]), np.maximum(label[i], label[j])
        order = np.lexsort((q, p))
        p, q = p[order], q[order]
        offsets = np.concatenate(([0], np.cumsum(np.bincount(p, minlength=n)))).astype(np.int64)
        images = (_image_numbers(x, perm[p], perm[q], self.lengths, self.periodic) - (kk[p] - kk[q])).astype(np.int8)
        partners = q.astype(np.int32)
        return (perm, kk, offsets, partners, images, _shifted_rows(offsets, images),
                (partners, images, len(partners)))


def _call(kernel, *args):
    """kernel(*args), with a Ctrl-C or SIGTERM that Python took during the call (inside numba's own Python
    helpers, where it surfaces as a SystemError) raised as itself, so that the run stops as it would
    between calls."""
    try:
        return kernel(*args)
    except SystemError as err:
        cause = err
        while cause is not None and not isinstance(cause, KeyboardInterrupt):
            cause = cause.__cause__ or cause.__context__
        if cause is None:
            raise
        raise cause from None


def _sorted(perm, kk, offsets, partners, images):
    """The rows of labels in the order of pairs_within (_to_sorted): (offsets, partners, images int32)."""
    n, m, d = len(perm), len(partners), images.shape[1]
    rows, out_j, out_images = np.zeros(n + 1, dtype=np.int64), np.empty(m, dtype=np.int32), np.empty((m, d), np.int32)
    if n >= 2:
        _call(_to_sorted, perm, kk, offsets, partners, images, rows, out_j, out_images)
    return rows, out_j, out_images


def pair_rows(x, lo, hi, periodic, cutoff):
    """The pairs of twoview.neighbors.pairs_within(x, lo, hi, periodic, cutoff), as rows.

    Returns (offsets (N + 1,), partners (M,) int32, images (M, d) int32): row i holds partners[offsets[i]:
    offsets[i + 1]], every j > i with |x_i - x_j| < cutoff (nearest image on periodic axes) in increasing
    order, and images[k] = round((x_i - x_j) / L), so that x_i - x_j - L * images[k] is pair k's nearest
    image."""
    x, lo, hi, periodic, cutoff = checked_pair_search_inputs(x, lo, hi, periodic, cutoff)
    x = np.ascontiguousarray(x)
    perm, kk, offsets, partners, images, _, _ = _Geometry(lo, hi - lo, periodic, cutoff).build(x)
    return _sorted(perm, kk, offsets, partners, images)


class CompiledVerletList(VerletList):
    """The Verlet list of twoview.neighbors with a compiled build, held as rows of labels (cell order).

    Same pairs, same rebuild rule.  ``sorted_rows()`` gives the pairs in the order of pairs_within, and
    ``i``, ``j``, ``shift`` and ``shift_columns`` (the image of each pair at the build, computed as
    VerletList computes it) are made from them when asked for (by the NumPy sums and by checkpoints)."""

    def __init__(self, lo, hi, periodic, cutoff: float, skin: float | None = None):
        super().__init__(lo, hi, periodic, cutoff, skin)
        self.geometry = _Geometry(self.lo, self.lengths, self.periodic, self.cutoff + self.skin)
        self.perm = self.kk = self.offsets = self.partners = self.images = self.shifted = None
        self._sorted = self._pairs = None
        self._room = None  # the arrays the rows are written into, reused by the next build
        self._scratch = None  # (xs, fneg) of the force kernel

    def _take(self, rows, x) -> None:
        self.perm, self.kk, self.offsets, self.partners, self.images, self.shifted, self._room = rows
        self._sorted = self._pairs = None
        self.x_built = x
        if self._scratch is None or self._scratch[0].shape != x.shape:
            self._scratch = (np.empty(x.shape), np.empty(x.shape))

    def update(self, x: np.ndarray) -> bool:
        x = np.ascontiguousarray(x, dtype=np.float64)
        if self.x_built is not None and self.x_built.shape == x.shape and (
                not len(x) or not _call(_moved_beyond, x, self.x_built, (0.5 * self.skin) ** 2)):
            return False
        x, _, _, _, _ = checked_pair_search_inputs(x, self.lo, self.hi, self.periodic, self.geometry.reach)
        room = self._room if self._room is not None and self._room[1].shape[1] == x.shape[1] else None
        self._take(self.geometry.build(x, room), x.copy())
        self.builds += 1
        return True

    def sorted_rows(self):
        """(offsets, partners, images) of the pairs in the order of pairs_within (i < j, sorted by (i, j));
        images are the round((x_i - x_j) / L) of the positions at the build."""
        if self._sorted is None:
            self._sorted = _sorted(self.perm, self.kk, self.offsets, self.partners, self.images)
        return self._sorted

    def _materialise(self):
        if self._pairs is None:
            offsets, partners, _ = self.sorted_rows()
            i, j = rows_to_pairs(offsets, partners)
            x = self.x_built
            shift = image_shift(x[i] - x[j], self.lengths, self.periodic)
            cols = [np.ascontiguousarray(shift[:, a]) if self.periodic[a] else None for a in range(x.shape[1])]
            self._pairs = (i, j, shift, cols)
        return self._pairs

    @property
    def i(self):
        return self._materialise()[0]

    @property
    def j(self):
        return self._materialise()[1]

    @property
    def shift(self):
        return self._materialise()[2]

    @property
    def shift_columns(self):
        return self._materialise()[3]

    def restore(self, i, j, shift, x_built, builds) -> None:
        """Take the list of a checkpoint; the rows of labels are made again from its pairs and positions
        exactly as the build made them (same labels, same order, same images)."""
        x = np.ascontiguousarray(x_built, dtype=np.float64)
        i = np.asarray(i, dtype=np.int64)
        j = np.asarray(j, dtype=np.int64)
        self._take(self.geometry.relabel(x, i, j), x)
        shift = np.asarray(shift, float)
        self._pairs = (i, j, shift, [np.ascontiguousarray(shift[:, a]) if self.periodic[a] else None
                                     for a in range(x.shape[1])])
        self.builds = int(builds)

    def within_cutoff(self, x: np.ndarray):
        x = np.ascontiguousarray(x, dtype=np.float64)
        self.update(x)
        args = (self.geometry.dimtag, x, *self.sorted_rows(), self.geometry.len3, self.cutoff * self.cutoff)
        m = _call(_within_count, *args)
        out = (np.empty(m, dtype=np.int64), np.empty(m, dtype=np.int64), np.empty((m, x.shape[1])), np.empty(m))
        _call(_within_fill, *args, *out)
        return out

    def pair_forces(self, x: np.ndarray, force: np.ndarray, kind: int, params) -> float:
        """Adds the pair forces of potential ``kind`` (0 Lucy, 1 Poly8) to ``force``; returns the energy."""
        x = np.ascontiguousarray(x, dtype=np.float64)
        self.update(x)
        return _call(_pair_forces, kind, self.geometry.dimtag, x, self.perm, self.kk, self.offsets, self.partners,
                     self.images, self.shifted, self.geometry.len3, *params, force, *self._scratch)


def verlet_list(lo, hi, periodic, cutoff: float, skin: float | None = None, kernels: str | None = None):
    """A Verlet list for the kernels in use (or those named): CompiledVerletList with numba, else VerletList."""
    kernels = kernels or active()
    cls = CompiledVerletList if kernels == "numba" and available() else VerletList
    return cls(lo, hi, periodic, cutoff, skin)


def pair_kernel(pot):
    """(kind, parameters) of the compiled pair kernel for a potential, or None if it has none."""
    from ...physics.kernels import lucy_constant
    from ...physics.potentials import Lucy, Poly8

    if isinstance(pot, Lucy):
        c = lucy_constant(pot.h, pot.dim)
        return 0, (1.0 / pot.h, c, 12.0 * c / (pot.h * pot.h))
    if isinstance(pot, Poly8):
        return 1, (0.0, 0.0, 0.0)
    return None
