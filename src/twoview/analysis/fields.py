"""Smooth-particle field averages (Hoover 2007, section III, Fig. 6) in two dimensions.

With Lucy's normalised weight ``w`` (range ``h``) the paper defines, at any
point ``r``,

    rho(r)      = sum_i m_i w(|r_i - r|)                      (density)
    rho v(r)    = sum_i m_i w(|r_i - r|) v_i                  (momentum density)
    rho K(r)    = sum_i w(|r_i - r|) m_i v_i^2 / 2            (kinetic-energy density)

so that K is the kinetic energy per unit mass (the paper writes
``sum_i m w m v_i^2/2``, the same for its unit masses), and the weighted
average of a particle property ``F`` as ``<F>(r) = sum_j w_jr F_j / sum_j w_jr``.  The local temperature (k = 1, two
velocity degrees of freedom) is the weighted mean thermal kinetic energy

    T(r) = sum_j w_jr m_j |v_j - v(r)|^2 / (2 sum_j w_jr)
         = (<m v^2> - |<m v>|^2 / <m>) / 2,

which for equal masses is the paper's ``m (<v^2> - |<v>|^2) / 2``; the
velocity ``v(r) = rho v / rho`` is the mass-weighted mean (equal to ``<v>``
for equal masses).  In terms of the sums above ``T = rho (K - |v|^2/2) / sum_j w_jr``
(one pass over the particles; accurate while the flow speed is not many
orders of magnitude above the thermal one).

Boxes are periodic in both axes and every separation is a minimum image;
``h`` must be at most half of each box side, so that a particle meets any point
through one periodic image only.  Where no particle is within ``h`` the
density is 0 and the averages (velocity, K, T) are NaN.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from ..neighbors import pairs_within
from ..physics.kernels import lucy_weight
from ..rundir import verify_recorded
from .frames import dump_geometry, frame_times, pick_frames, run_masses, stream_frames


def _check(x, v, masses, lo, hi, h=None):
    """Validated float64 copies: x, v (N, 2), masses (N,), lo, hi (2,), box lengths (2,)."""
    x = np.asarray(x, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 2 or v.shape != x.shape:
        raise InputError(f"positions and velocities must both have shape (N, 2); got {x.shape} and {v.shape}")
    n = x.shape[0]
    try:
        m = np.broadcast_to(np.asarray(masses, dtype=np.float64), (n,)).copy()
    except ValueError:
        raise InputError(f"masses must be a scalar or have shape ({n},); got {np.shape(masses)}") from None
    lo = np.asarray(lo, dtype=np.float64).reshape(-1)[:2]
    hi = np.asarray(hi, dtype=np.float64).reshape(-1)[:2]
    box = hi - lo
    if lo.shape != (2,) or hi.shape != (2,) or not np.all(box > 0):
        raise InputError(f"the box needs lo < hi on both axes; got lo = {lo.tolist()}, hi = {hi.tolist()}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(v)) and np.all(np.isfinite(m))):
        raise InputError("positions, velocities and masses must be finite")
    if h is not None and not (0.0 < h and 2.0 * h <= box.min()):
        raise InputError(f"the smoothing length h = {h:g} must be positive and at most half the box "
                         f"side {box.min():g}")
    if h is not None and not (h * h > 0 and np.isfinite(5.0 / (np.pi * h * h))):
        raise InputError(f"the smoothing length h = {h:g} is too small: Lucy's normalisation 5/(pi h^2) is not "
                         "a finite number")
    return x, v, m, lo, hi, box


def _divide(num, den):
    """num / den, NaN where den == 0, without warnings."""
    num = np.asarray(num, float)
    out = np.full(np.broadcast_shapes(num.shape, np.shape(den)), np.nan)
    np.divide(num, den, out=out, where=np.broadcast_to(den != 0, out.shape))
    return out


def _averages(sw, rho, px, py, rke):
    """Velocity, K and T from the weighted sums (arrays of one shape); NaN where sum w = 0.

    sw = sum w, rho = sum w m, (px, py) = sum w m v, rke = sum w m v^2 / 2.
    """
    vx, vy, ke = _divide(px, rho), _divide(py, rho), _divide(rke, rho)
    with np.errstate(invalid="ignore"):
        temperature = _divide(rho * (ke - 0.5 * (vx * vx + vy * vy)), sw)
    # A variance: rounding can leave -4e-16 where all sampled velocities agree (a lone particle).
    return vx, vy, ke, np.maximum(temperature, 0.0)


def grid_fields(x, v, masses, lo, hi, grid: int, h: float, dim: int = 2) -> dict:
    """Fields on a G x G grid, G = ``grid``, at points ``lo + (k + 0.5) L / G`` per axis.

    x, v: (N, 2) float64; masses: (N,) or scalar; [lo, hi): the periodic box.
    Returns arrays of shape (G, G) indexed ``[ix, iy]``: ``rho``, ``vx``,
    ``vy`` (the mass-weighted velocity ``rho v / rho``), ``ke`` (``K(r) =
    rho K / rho``, kinetic energy per unit mass; with unit masses also the
    mean kinetic energy per particle),
    ``temperature`` (see the module docstring), ``weight`` (``sum_j w_jr``),
    and the grid coordinates ``xg``, ``yg`` (G,).

    Cost O(N S) with S ~ (2 h G / L)^2 the stencil of grid points within
    ``h`` of a particle: the loop runs over stencil offsets, vectorised over
    particles, and accumulates with ``np.bincount``.
    """
    if dim != 2:
        raise InputError(f"grid_fields works in two dimensions; got dim = {dim}")
    x, v, m, lo, hi, box = _check(x, v, masses, lo, hi, h)
    g = int(grid)
    if g < 1:
        raise InputError(f"grid must be a positive number of points per axis; got {grid}")
    dx = box / g
    # u = position in grid units, measured from grid point 0; k0 = grid point at or below.
    u = np.mod(x - lo, box) / dx - 0.5
    k0 = np.floor(u).astype(np.int64)
    reach = int(np.ceil(h / dx.min()))
    steps = np.arange(-reach, reach + 2)
    e = 0.5 * m * np.sum(v * v, axis=1)  # particle kinetic energies
    sums = np.zeros((5, g * g))  # sum w, sum w m, sum w m vx, sum w m vy, sum w m v^2/2
    for sx in steps:
        kx = k0[:, 0] + sx
        ddx = (kx - u[:, 0]) * dx[0]  # grid point minus particle, unwrapped: a minimum image when |.| < h
        for sy in steps:
            ky = k0[:, 1] + sy
            ddy = (ky - u[:, 1]) * dx[1]
            w = lucy_weight(np.sqrt(ddx * ddx + ddy * ddy), h, 2)
            near = w > 0
            if not near.any():
                continue
            # Since 2 h <= L, a grid point is within h of a particle through one image only.
            idx = np.mod(kx[near], g) * g + np.mod(ky[near], g)
            wn, mw = w[near], w[near] * m[near]
            for row, wt in enumerate((wn, mw, mw * v[near, 0], mw * v[near, 1],
                                      wn * e[near])):
                sums[row] += np.bincount(idx, weights=wt, minlength=g * g)
    sw, rho, px, py, rke = (s.reshape(g, g) for s in sums)
    vx, vy, ke, temperature = _averages(sw, rho, px, py, rke)
    return {"rho": rho, "vx": vx, "vy": vy, "ke": ke, "temperature": temperature, "weight": sw,
            "xg": lo[0] + (np.arange(g) + 0.5) * dx[0], "yg": lo[1] + (np.arange(g) + 0.5) * dx[1]}


def particle_fields(x, v, masses, lo, hi, h: float, dim: int = 2) -> dict:
    """Fields at the particles, self term ``w(0)`` included (as in smooth-particle sums).

    Returns (N,) arrays unless noted: ``rho`` (``rho_i = sum_j m_j w_ij``),
    ``v`` (N, 2) the mass-weighted mean velocity (``sum_j w_ij v_j / sum_j
    w_ij`` for equal masses), ``temperature`` (``T_i = m (<v^2>_i -
    |<v>_i|^2) / 2`` for equal masses; see the module docstring),
    ``temperature_total`` (``<m v^2>_i / 2``, the mean flow not subtracted),
    ``weight`` (``sum_j w_ij``) and ``neighbours`` (particles within ``h``,
    self included).  Pairs come from the O(N) cell list ``pairs_within``.
    """
    if dim != 2:
        raise InputError(f"particle_fields works in two dimensions; got dim = {dim}")
    x, v, m, lo, hi, box = _check(x, v, masses, lo, hi, h)
    n = x.shape[0]
    i, j, _, r = pairs_within(x, lo, hi, (True, True), h)
    w0 = float(lucy_weight(0.0, h, 2))
    wij = lucy_weight(r, h, 2)
    e = 0.5 * m * np.sum(v * v, axis=1)  # particle kinetic energies

    def both(fj, fi):
        """sum over partners: i gets w_ij f_j, j gets w_ij f_i."""
        return np.bincount(i, weights=wij * fj, minlength=n) + np.bincount(j, weights=wij * fi, minlength=n)

    sw = w0 + both(np.ones(j.size), np.ones(i.size))
    rho = w0 * m + both(m[j], m[i])
    px = w0 * m * v[:, 0] + both(m[j] * v[j, 0], m[i] * v[i, 0])
    py = w0 * m * v[:, 1] + both(m[j] * v[j, 1], m[i] * v[i, 1])
    rke = w0 * e + both(e[j], e[i])  # sum_j w_ij m_j v_j^2 / 2
    vx, vy, _, temperature = _averages(sw, rho, px, py, rke)
    neighbours = 1 + np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
    return {"rho": rho, "v": np.column_stack([vx, vy]), "temperature": temperature,
            "temperature_total": rke / sw, "weight": sw, "neighbours": neighbours}


def cell_fields(x, v, masses, lo, hi, cells) -> dict:
    """Plain bin averages on a cells x cells grid (``cells`` an int, or a pair per axis).

    Returns (C, C) arrays indexed ``[ix, iy]``: ``count``, ``rho`` (bin mass /
    bin area), ``vx``, ``vy`` (bin momentum / bin mass), ``temperature``
    (``sum m |v - v_bin|^2 / (2 count)``, i.e. ``m (mean v^2 - |mean v|^2) / 2``
    for equal masses; the plain variance, biased low by (count - 1)/count),
    plus bin centres ``xc``, ``yc``.  Velocities and temperature are NaN in
    bins with fewer than 2 particles.  Positions are wrapped into the box.
    """
    x, v, m, lo, hi, box = _check(x, v, masses, lo, hi)
    c = np.broadcast_to(np.asarray(cells), (2,)).astype(np.int64)
    if np.any(c < 1) or not np.all(np.asarray(cells) == c):
        raise InputError(f"cells must be a positive integer (or a pair of them); got {cells}")
    k = np.floor(np.mod(x - lo, box) / box * c).astype(np.int64)
    k = np.minimum(k, c - 1)  # rounding of x just below hi
    idx = k[:, 0] * c[1] + k[:, 1]
    size = int(c[0] * c[1])

    def total(wt=None):
        return np.bincount(idx, weights=wt, minlength=size).reshape(c[0], c[1])

    count = total()
    mass = total(m)
    px, py = total(m * v[:, 0]), total(m * v[:, 1])
    rke = total(0.5 * m * np.sum(v * v, axis=1))
    few = count < 2
    vx, vy = _divide(px, np.where(few, 0.0, mass)), _divide(py, np.where(few, 0.0, mass))
    with np.errstate(invalid="ignore"):
        temperature = np.maximum(_divide(rke - 0.5 * mass * (vx * vx + vy * vy), np.where(few, 0.0, count)), 0.0)
    area = float(box[0] * box[1] / size)
    return {"count": count.astype(np.int64), "rho": mass / area, "vx": vx, "vy": vy,
            "temperature": temperature,
            "xc": lo[0] + (np.arange(c[0]) + 0.5) * box[0] / c[0],
            "yc": lo[1] + (np.arange(c[1]) + 0.5) * box[1] / c[1]}


def fields_at_times(run_dir, grid: int = 64, times=None, h: float = 3.0) -> dict:
    """:func:`grid_fields` of a run directory at the frames nearest ``times`` (default: 5 evenly spread).

    Returns ``frames`` (the frame index per requested time), ``times`` (the frames' times), ``fields`` (frame
    index -> grid_fields record), ``kinetic_energy`` (frame index -> the exact total K of the frame),
    ``masses`` (N,), ``lo``, ``hi`` (2,), ``n`` and ``frames_in_trajectory``.
    """
    run_dir = Path(run_dir)
    verify_recorded(run_dir, ("traj.dump",))
    geo = dump_geometry(run_dir / "traj.dump")
    masses = run_masses(run_dir, geo["types"])
    all_times = frame_times(run_dir)
    picked = pick_frames(all_times, times)
    fields, kinetic, used = {}, {}, {}
    for frame, t, x, v in stream_frames(run_dir, frames=sorted(set(picked))):
        fields[frame] = grid_fields(x, v, masses, geo["lo"][:2], geo["hi"][:2], grid, h)
        kinetic[frame] = float(np.sum(0.5 * masses * np.sum(v * v, axis=1)))
        used[frame] = t
    return {"frames": picked, "times": np.array([used[f] for f in picked]), "fields": fields,
            "kinetic_energy": kinetic, "masses": masses, "lo": geo["lo"][:2], "hi": geo["hi"][:2], "n": geo["n"],
            "frames_in_trajectory": int(all_times.size)}
