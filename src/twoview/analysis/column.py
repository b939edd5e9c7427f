"""Measurements of the fluid column (Hoover 2007, section V): height, density profile, front, voids, evaporation.

* density profile: particles per unit area in slabs of height 1 across the column's width;
* height: the highest slab whose density is at least half the bulk (the median over the lower third of the slabs);
* front: the half-width (99th minus 1st percentile of x, halved) against time after the release; its
  speed is a least-squares slope over the collapse;
* voids: the density smoothed with Lucy's weight (range 2, on cells of 0.5) below half the bulk, in
  connected regions that do not reach the edge of the grid (so the vacuum outside does not count);
* evaporation: particles outside the largest cluster of particles closer than 1.5.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..neighbors import pairs_within
from ..physics.column import lattice_sound_speed
from ..physics.kernels import lucy_weight
from ..rundir import verify_recorded
from ..trajio import iter_frames


def density_profile(x: np.ndarray, width: float, dy: float = 1.0):
    """(slab centres, particles per unit area) in half-open slabs [k dy, (k + 1) dy) from y = 0 up to the highest
    particle (at least one slab)."""
    y = x[:, 1]
    edges = np.arange(max(1, int(np.floor(y.max() / dy)) + 1) + 1) * dy
    counts, _ = np.histogram(y, edges)
    return 0.5 * (edges[1:] + edges[:-1]), counts / (width * dy)


def column_height(x: np.ndarray, width: float) -> tuple[float, float]:
    """(height, bulk density)."""
    yc, rho = density_profile(x, width)
    lower = rho[: max(1, len(rho) // 3)]
    bulk = float(np.median(lower))
    dense = np.flatnonzero(rho >= 0.5 * bulk)
    return (float(yc[dense[-1]] + 0.5) if dense.size else 0.0), bulk


def half_width(x: np.ndarray) -> float:
    return 0.5 * float(np.percentile(x[:, 0], 99) - np.percentile(x[:, 0], 1))


def smoothed_density(x: np.ndarray, h: float = 2.0, cell: float = 0.5):
    """Lucy-weighted number density on a grid covering the particles with a margin of h."""
    from scipy.ndimage import convolve

    lo = x.min(axis=0) - h - cell
    hi = x.max(axis=0) + h + cell
    nx, ny = (np.ceil((hi - lo) / cell)).astype(int)
    counts, _, _ = np.histogram2d(x[:, 0], x[:, 1], [nx, ny], [[lo[0], lo[0] + nx * cell], [lo[1], lo[1] + ny * cell]])
    k = int(np.ceil(h / cell))
    o = np.arange(-k, k + 1) * cell
    kern = lucy_weight(np.hypot(*np.meshgrid(o, o, indexing="ij")), h)
    return convolve(counts, kern, mode="constant")


def voids(x: np.ndarray, bulk: float, h: float = 2.0, cell: float = 0.5) -> dict:
    from scipy.ndimage import label

    rho = smoothed_density(x, h, cell)
    low = rho < 0.5 * bulk
    lab, nlab = label(low)
    edge = set(np.unique(np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]]))) - {0}
    areas = [float((lab == k).sum() * cell * cell) for k in range(1, nlab + 1) if k not in edge]
    areas = [a for a in areas if a >= 2 * cell * cell]
    return {"count": len(areas), "area": float(sum(areas))}


def evaporated(x: np.ndarray, bond: float = 1.5) -> int:
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = len(x)
    i, j, _, _ = pairs_within(x, x.min(axis=0) - 1, x.max(axis=0) + 1, (False, False), bond)
    graph = coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n))
    _, comp = connected_components(graph, directed=False)
    return int(n - np.bincount(comp).max())


def column_series(scene, run_dir) -> dict:
    """Height at the release and, over the collapse, half-width, voids and evaporation per frame."""
    run_dir = Path(run_dir)
    release = scene.control("lateral_release")
    at = release.at_step if release else scene.run.steps
    width = scene.box.lengths[0]
    out = {"time": [], "half_width": [], "void_count": [], "void_area": [], "evaporated": []}
    height = bulk = None
    verify_recorded(run_dir, ("traj.dump",))
    for fr in iter_frames(run_dir / "traj.dump"):
        x = fr.x[:, :2]
        if fr.step <= at:
            height, bulk = column_height(x, width)
            profile = density_profile(x, width)
        if fr.step >= at:
            vd = voids(x, bulk)
            out["time"].append(fr.step * scene.run.dt)
            out["half_width"].append(half_width(x))
            out["void_count"].append(vd["count"])
            out["void_area"].append(vd["area"])
            out["evaporated"].append(evaporated(x))
    out = {k: np.asarray(v) for k, v in out.items()}
    out.update(height=height, bulk_density=bulk, profile_y=profile[0], profile_rho=profile[1])
    return out


def front_speed(series: dict) -> float | None:
    t, w = series["time"], series["half_width"]
    if len(t) < 3:
        return None
    return float(np.polyfit(t[1:], w[1:], 1)[0])  # from the first frame after the release


def column_observables(scene, run_dir) -> dict:
    s = column_series(scene, run_dir)
    return {"equilibrated_height": s["height"], "bulk_density": s["bulk_density"],
            "lattice_sound_speed": lattice_sound_speed(), "front_speed": front_speed(s),
            "void_count_final": int(s["void_count"][-1]) if len(s["void_count"]) else None,
            "evaporated_count_final": int(s["evaporated"][-1]) if len(s["evaporated"]) else None}
