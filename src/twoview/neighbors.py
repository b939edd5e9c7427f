"""Neighbour search: the O(N) pair search and the Verlet list shared by the reference engine, builders and analysis.

Pair forces with a finite range only need the pairs closer than the cutoff
``rc``.  Space is cut into cells no smaller than ``rc`` along every axis, so
the partner of any such pair lies in the same or an adjacent cell; looking at
the 3^d cells around each particle costs O(N) at fixed density instead of the
O(N^2) of checking every pair.
"""

import numpy as np

from .space import image_shift, minimum_image

# Cells are made this much (relative) wider than the cutoff, so that the
# rounding of a position lying exactly on a cell boundary can never put two
# particles closer than the cutoff two cells apart.
_CELL_MARGIN = 1e-9
# Source particles handled per vectorised batch.
_BLOCK = 4096


def _cell_grid(x, lo, hi, periodic, cutoff):
    """Cell index of every particle along every axis.

    Returns (cell (N, d) int64, ncell (d,) int64).  Periodic axes: positions
    are wrapped into [lo, hi) and the box is cut into ncell equal cells.
    Open axes: the grid spans the particles' actual extent.  The grid is
    coarsened (never below the cutoff) so that it has at most ~2N cells.
    """
    n, d = x.shape
    origin = np.empty(d)
    length = np.empty(d)
    for a in range(d):
        if periodic[a]:
            origin[a], length[a] = lo[a], hi[a] - lo[a]
        else:
            origin[a] = x[:, a].min()
            length[a] = x[:, a].max() - origin[a]
    span = length / (cutoff * (1.0 + _CELL_MARGIN))
    ncell = np.maximum(1, np.floor(np.minimum(span, 2.0 * n + 1))).astype(np.int64)
    while ncell.prod() > 2 * n + 1:  # sparse open axes: coarsen, at most ~log2 steps
        a = int(np.argmax(ncell))
        ncell[a] = max(1, ncell[a] // 2)
    rel = x - origin
    for a in range(d):
        if periodic[a]:
            rel[:, a] = np.mod(rel[:, a], length[a])
    scale = np.where(length > 0, ncell / np.where(length > 0, length, 1.0), 0.0)
    cell = np.floor(rel * scale).astype(np.int64)
    return np.clip(cell, 0, ncell - 1), ncell


def _offsets(ncell, periodic):
    """Neighbour-cell offsets, (K, d): {-1, 0, 1} per axis, reduced on short
    periodic axes (1 or 2 cells) so that no two offsets reach the same cell."""
    per_axis = []
    for nc, p in zip(ncell, periodic):
        steps = np.array([-1, 0, 1])
        if p and nc < 3:
            steps = np.unique(steps % nc)
        per_axis.append(steps)
    grids = np.meshgrid(*per_axis, indexing="ij")
    return np.stack([g.ravel() for g in grids], axis=1)


def checked_pair_search_inputs(x, lo, hi, periodic, cutoff):
    """(x (N, d) float64, lo, hi (d,) float64, periodic (d,) bool, cutoff float) of a pair search, checked.

    Raises ValueError for a shape other than (N, d) with d in 1, 2, 3, a cutoff that is not positive and
    finite or not below half the box length along a periodic axis, or positions that are not finite."""
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] not in (1, 2, 3):
        raise ValueError(f"x must have shape (N, d) with d in 1, 2, 3; got {x.shape}")
    d = x.shape[1]
    lo = np.broadcast_to(np.asarray(lo, dtype=np.float64), (d,))
    hi = np.broadcast_to(np.asarray(hi, dtype=np.float64), (d,))
    periodic = np.broadcast_to(np.asarray(periodic, dtype=bool), (d,))
    cutoff = float(cutoff)
    if not cutoff > 0.0 or not np.isfinite(cutoff):
        raise ValueError(f"cutoff must be positive and finite; got {cutoff}")
    box = hi - lo
    for a in np.flatnonzero(periodic):
        if not box[a] >= 2.0 * cutoff:
            raise ValueError(
                f"cutoff {cutoff} must be below half the box length along periodic "
                f"axis {a} (length {box[a]}): a pair would interact with several images"
            )
    if not np.all(np.isfinite(x)):
        raise ValueError("positions must be finite")
    return x, lo, hi, periodic, cutoff


def pairs_within(x, lo, hi, periodic, cutoff):
    """All unordered pairs closer than `cutoff`, by cell list (O(N)).

    x: (N, d) float64 positions, d in 1, 2, 3 (may lie outside [lo, hi) on
    periodic axes: wrapped internally).
    lo, hi: length-d box bounds; periodic: length-d bools (non-periodic axes:
    particles may be anywhere, the grid covers their actual extent).
    Returns (i, j, dvec, r): i < j int64 arrays (M,), dvec = x[i] - x[j] by
    minimum image on periodic axes (M, d), r = |dvec| (M,); a pair is kept
    when r < cutoff (strictly), so coincident particles give r = 0.
    Pairs are returned in a deterministic order: sorted by (i, j).

    Raises ValueError if the cutoff is not positive, or is not below half
    the box length along some periodic axis (a pair could then interact
    through more than one periodic image).
    """
    x, lo, hi, periodic, cutoff = checked_pair_search_inputs(x, lo, hi, periodic, cutoff)
    n, d = x.shape
    box = hi - lo
    empty = np.empty(0, dtype=np.int64)
    if n < 2:
        return empty, empty.copy(), np.empty((0, d)), np.empty(0)
    if np.all(periodic) or not np.any(periodic):
        return _pairs_kdtree(x, lo, box, bool(periodic[0]), cutoff)

    # Sort particles by linear cell id (so cells are contiguous in memory);
    # sorted particle s is original particle order[s]; cell c holds sorted
    # particles start[c] .. start[c] + counts[c] - 1.
    cell, ncell = _cell_grid(x, lo, hi, periodic, cutoff)
    strides = np.cumprod(np.concatenate(([1], ncell[:-1])))
    lin = cell @ strides
    order = np.argsort(lin, kind="stable").astype(np.int64, copy=False)
    xs, cs = x[order], cell[order]
    counts = np.bincount(lin, minlength=int(ncell.prod()))
    start = np.cumsum(counts) - counts

    # Sources go in blocks of cell-sorted particles, so that the candidate
    # arrays stay cache-sized (a loop over N / _BLOCK blocks, not particles).
    out = []
    offsets = _offsets(ncell, periodic)
    for s0 in range(0, n, _BLOCK):
        cb = cs[s0:s0 + _BLOCK]
        for off in offsets:
            nb = cb + off
            nb = np.where(periodic, nb % ncell, nb)
            ok = np.all((nb >= 0) & (nb < ncell), axis=1)
            src, nbl = s0 + np.flatnonzero(ok), nb[ok] @ strides
            cnt = counts[nbl]
            # Sorted particle a meets every member b of its neighbour cell.
            a = np.repeat(src, cnt)
            b = np.repeat(start[nbl] - (np.cumsum(cnt) - cnt), cnt) + np.arange(a.size)
            i, j = order[a], order[b]
            keep = i < j  # each unordered pair once (offsets reach distinct cells)
            a, b, i, j = a[keep], b[keep], i[keep], j[keep]
            dvec = xs[a] - xs[b]  # = x[i] - x[j], then minimum image
            minimum_image(dvec, box, periodic, out=dvec)
            r = np.sqrt(np.sum(dvec * dvec, axis=1))
            near = r < cutoff
            out.append((i[near], j[near], dvec[near], r[near]))
    i, j, dvec, r = (np.concatenate(parts) for parts in zip(*out))
    srt = np.argsort(i * n + j)  # (i, j) order; the keys are unique
    return i[srt], j[srt], dvec[srt], r[srt]


def _pairs_kdtree(x, lo, box, periodic: bool, cutoff: float):
    """The same result through scipy's k-d tree (compiled; ~10x faster than the cell list at N = 16384).

    All axes periodic (positions wrapped into the box, boxsize = the box) or all open.
    """
    from scipy.spatial import cKDTree

    n, d = x.shape
    pts = lo + np.mod(x - lo, box) if periodic else x
    if periodic:
        pts = np.where(pts >= lo + box, lo, pts)  # rounding can give exactly lo + box
        tree = cKDTree(pts - lo, boxsize=box)
    else:
        tree = cKDTree(pts)
    pairs = tree.query_pairs(cutoff * (1.0 + 1e-9), output_type="ndarray")  # then our own r < cutoff
    if len(pairs) == 0:
        empty = np.empty(0, dtype=np.int64)
        return empty, empty.copy(), np.empty((0, d)), np.empty(0)
    i, j = pairs[:, 0].astype(np.int64), pairs[:, 1].astype(np.int64)
    swap = i > j
    i[swap], j[swap] = j[swap], i[swap]
    srt = np.argsort(i * n + j)
    i, j = i[srt], j[srt]
    dvec = x[i] - x[j]
    minimum_image(dvec, box, (periodic,) * d, out=dvec)
    r = np.sqrt(np.sum(dvec * dvec, axis=1))
    keep = r < cutoff  # the tree's distance and ours may differ in the last bit
    return i[keep], j[keep], dvec[keep], r[keep]


class VerletList:
    """Pairs closer than ``cutoff + skin``, rebuilt when a particle has moved more than skin/2 since the last build.

    So no pair inside ``cutoff`` is ever missed between builds.  Each listed
    pair (``i < j``, sorted) keeps the periodic image it had at the build:
    ``shift`` (M, d) is subtracted from ``x[i] - x[j]`` until the next build.
    The skin defaults to 0.3 cutoff and shrinks where a periodic box is too
    short for it.  ``builds`` counts the builds.  One class for every pair
    sum of the reference engine (pair potentials and smooth particles).
    """

    def __init__(self, lo, hi, periodic, cutoff: float, skin: float | None = None):
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)
        self.lengths = self.hi - self.lo
        self.periodic = tuple(bool(p) for p in periodic)
        self.cutoff = float(cutoff)
        self.skin = 0.3 * self.cutoff if skin is None else float(skin)
        for k, per in enumerate(self.periodic):
            if per and self.lengths[k] < 2.0 * (self.cutoff + self.skin):
                self.skin = max(0.0, 0.5 * self.lengths[k] - self.cutoff) * 0.999
        self.x_built = None
        self.builds = 0

    def update(self, x: np.ndarray) -> bool:
        """Rebuild if needed for positions ``x`` (N, d); True if it did."""
        if self.x_built is not None and self.x_built.shape == x.shape and (
                not len(x) or np.max(np.sum((x - self.x_built) ** 2, axis=1)) <= (0.5 * self.skin) ** 2):
            return False
        i, j, _, _ = pairs_within(x, self.lo, self.hi, self.periodic, self.cutoff + self.skin)
        self.i, self.j = i, j
        self.shift = image_shift(x[i] - x[j], self.lengths, self.periodic)
        self.shift_columns = [np.ascontiguousarray(self.shift[:, a]) if self.periodic[a] else None
                              for a in range(x.shape[1])]
        self.x_built = x.copy()
        self.builds += 1
        return True

    def restore(self, i, j, shift, x_built, builds) -> None:
        """Take the list of a checkpoint: its pairs, their images, the positions it was built at, its count."""
        self.i, self.j, self.shift, self.x_built = i, j, shift, x_built
        self.builds = int(builds)
        self.shift_columns = [np.ascontiguousarray(self.shift[:, a]) if self.periodic[a] else None
                              for a in range(self.x_built.shape[1])]

    def within_cutoff(self, x: np.ndarray):
        """(i, j, d (M, d) = x_i - x_j by the listed image, r2 (M,)) for the pairs closer than the cutoff."""
        self.update(x)
        d = x[self.i] - x[self.j] - self.shift
        r2 = np.sum(d * d, axis=1)
        near = r2 < self.cutoff * self.cutoff
        return self.i[near], self.j[near], d[near], r2[near]
