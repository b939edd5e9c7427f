"""Measures of the SPAM column (Hoover 2007, section VI and Fig. 10): hydrostatics, pressure maps, string fluid.

The fluid has P = rho^3 - rho^2 (stress-free density 1), equal particle masses m and Lucy's summation density
with the self term, rho_i = m w(0) + sum_j m w(r_ij), w(r < h) = 5/(pi h^2)(1 - 6q^2 + 8q^3 - 3q^4), q = r/h.

* Summation density (:func:`summation_density`): the sum above, recomputed from positions for dumps that do not
  carry the density (LAMMPS's), with the periodic images of the frame's box.

* Hydrostatic deviation (:func:`hydrostatic_deviation`), judged in the mass coordinate.  In equilibrium
  dP/dz = -rho g, and with dP = (3 rho^2 - 2 rho) d rho and P = 0 (rho = 1) at the free surface this integrates to
  rho(s) = (2 + sqrt(1 + 6 g s))/3 at depth s (:mod:`twoview.physics.spam_column`).  Integrating dP/ds = rho g
  from the surface also says P(s) = g mu(s), mu the mass per unit width above depth s: the pressure carries
  the weight above.  So each particle is given the mass per width above it,
  mu_i = m (number of particles above i + 1/2) / width (particles at exactly the same height count half each,
  so a row of n sits at the mass of its middle), and its exact density is the root > 1 of
  rho^3 - rho^2 = g mu_i; its exact depth s_i = [(3 rho - 2)^2 - 1]/(6 g) is the depth that carries mu_i
  (``column_depth(mu_i, g)``) and rho_exact_i = ``density_at_depth(s_i, g)``.  Ranking by mass rather than by
  height makes the comparison blind to where the discrete free surface lies (half a lattice spacing, a range
  h of kernel deficit).  The bulk are particles at least ``exclude`` h below the top and above the floor
  (depth D - s_i, D the depth carrying the whole mass), where the kernel sees no edge.
  On a lattice with rows of n particles whose heights scatter a little, ranking one by one spreads a row
  over a mass of n m / width and gives a saw-tooth of +-g n m/(2 width)/(3 rho^2 - 2 rho) in rho_exact;
  ``layer`` > 0 spreads each particle's mass uniformly over a slab of that height (a row spacing), which
  restores the row's mass level and, in a disordered fluid, the continuous mass above.

* Pressure maps (:func:`pressure_grid`): the smooth-particle interpolants on the centres of a fixed grid,
  rho_g = sum_j m w(|r_g - x_j|) and P_g = sum_j (m/rho_j) P_j w(|r_g - x_j|), P_j = rho_j^3 - rho_j^2.  The
  material is where rho_g > 1/2 (half the stress-free density); within it, P_g > 0 is compression and
  P_g < 0 tension.  Fig. 10's bottom row marks the positive-pressure regions; their shapes at different
  particle numbers are compared on the same physical window with :func:`mask_overlap` (Jaccard index,
  |a & b| / |a | b|) and :func:`area_fraction` (area of a region relative to the material's).

* String fluid (:func:`string_measure`).  Without surface tension the smooth particles line up in strings
  (Hoover 2007, section VI).  Per particle the kernel-weighted structure tensor of its neighbour
  directions, T_i = sum_j w(r_ij) e_ij e_ij^T / sum_j w(r_ij), has eigenvalues lambda_min <= lambda_max; the
  anisotropy a_i = 1 - lambda_min/lambda_max is 0 for a neighbourhood with square or hexagonal symmetry and 1
  for neighbours on a line (a string one particle thick, or its end).  The range is short, 1.5 lattice
  spacings at the stress-free density (1.5 sqrt(m)), so that one-particle-thick strings are seen; the weight
  is Lucy's with that range.  A continuous half-disk has the second moments of a disk, but a lattice surface
  does not: on a flat edge of a square lattice the surface row itself weighs 2/3 of the neighbours and
  a = w1/(2 w1 + w2) ~ 0.498 (w1, w2 the weights at one and sqrt(2) spacings), the same for a strip two
  particles thick; on a hexagonal edge a = 0.4.  Isolated particles have no tensor (NaN) and are left out.
  It did not separate the string fluid from the column with surface energy (0.68 against 0.67 at n = 640);
  :func:`clumping_measure` (the third-nearest over the nearest neighbour distance) is the one reported.

* The measures of a whole run (:func:`run_measures`): the frame at the end of the damping against the exact
  hydrostatic profile, with each particle's mass coordinate taken from its lattice row (the rows keep their
  mass while the velocities are damped); pressure maps at the release and 10 and 20 later on a grid fixed
  in the column's units (x from -W to 2 W, y from -0.05 W to 1.15 W, 64 cells per W); the tensile area
  fraction and the clumped fraction at each; :func:`convergence` compares successive sizes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from ..neighbors import pairs_within
from ..physics.kernels import kernel_self, lucy_weight
from ..physics.spam import density_sum
from ..physics.spam_column import column_depth, density_at_depth
from ..rundir import verify_recorded
from ..trajio import frame_steps, iter_frames, last_frame


def _masses(m, n: int) -> np.ndarray:
    masses = np.broadcast_to(np.asarray(m, float), (n,)).astype(float)
    if not np.all(masses > 0):
        raise ValueError("particle masses must be positive")
    return masses


def _box2(lo, hi, periodic):
    lo = np.asarray(lo, float)[:2]
    hi = np.asarray(hi, float)[:2]
    per = tuple(bool(p) for p in tuple(periodic)[:2])
    return lo, hi, per


def summation_density(x, m, h: float, lo, hi, periodic) -> np.ndarray:
    """Lucy summation density with the self term, rho_i = m w(0) + sum_j m w(r_ij), for positions x (N, 2).

    ``m`` scalar or (N,); ``lo``, ``hi``, ``periodic``: the box (only the first two axes are used, so a frame's
    3-vectors may be passed); pairs through periodic images on periodic axes."""
    x = np.asarray(x, float)[:, :2]
    lo, hi, per = _box2(lo, hi, periodic)
    masses = _masses(m, len(x))
    i, j, _, r = pairs_within(x, lo, hi, per, h)
    return density_sum(i, j, lucy_weight(r, h, 2), masses, kernel_self("lucy", h, 2))


def _hydrostatic_density(c: np.ndarray) -> np.ndarray:
    """The root rho >= 1 of rho^3 - rho^2 = c for c >= 0 (Newton from 1 + c^(1/3), where the cubic is >= 0;
    it is convex there, so the iterates fall monotonically onto the root)."""
    rho = 1.0 + np.cbrt(c)
    for _ in range(100):
        step = (rho**3 - rho**2 - c) / (3.0 * rho**2 - 2.0 * rho)
        rho = rho - step
        if np.all(np.abs(step) <= 4e-16 * rho):
            break
    return rho


def mass_coordinate(y, masses, width: float, layer: float = 0.0) -> np.ndarray:
    """Mass per unit width above each particle, half of its own mass included.

    ``layer`` = 0: particles strictly higher count whole, those at the same height half.  ``layer`` > 0: each
    particle's mass is spread uniformly over a slab of that height centred on it, and mu_i is the mass of all
    slabs above y_i."""
    y = np.asarray(y, float)
    masses = np.asarray(masses, float)
    order = np.argsort(y, kind="stable")
    ys, ms = y[order], masses[order]
    cm = np.concatenate(([0.0], np.cumsum(ms)))
    total = cm[-1]
    if layer <= 0.0:
        left = np.searchsorted(ys, y, "left")
        right = np.searchsorted(ys, y, "right")
        mu = (total - cm[right]) + 0.5 * (cm[right] - cm[left])
    else:
        yref = ys - ys.mean()
        cmy = np.concatenate(([0.0], np.cumsum(ms * yref)))
        lo = np.searchsorted(ys, y - 0.5 * layer, "right")
        hi = np.searchsorted(ys, y + 0.5 * layer, "left")
        inside = cm[hi] - cm[lo]
        moment = cmy[hi] - cmy[lo] - (y - ys.mean()) * inside
        mu = (total - cm[hi]) + 0.5 * inside + moment / layer
    return mu / width


def hydrostatic_deviation(x, rho, m, g: float, width: float, h: float, floor: float = 0.0, exclude: float = 2.0,
                          layer: float = 0.0, mu=None) -> dict:
    """Each particle's density against the exact hydrostatic density at its mass coordinate.

    x (N, 2) positions (only the heights are used, to rank the particles), rho (N,) their densities, m the
    particle mass (scalar or (N,)), g > 0 gravity, width the column's width (mass per width = mass / width),
    h the smoothing length; bulk = exact depth s >= exclude h and s <= D - exclude h.

    Returns ``max_abs`` (max |rho - rho_exact| over the bulk), ``rms``, ``max_rel`` (max |rho - rho_exact| /
    rho_exact), ``n_bulk`` (NaN measures when the bulk is empty), and per particle ``s`` (exact depth), ``mu``
    (mass per width above), ``rho``, ``rho_exact``, ``bulk`` (bool), ``y`` and ``y_exact`` = floor + D - s (the
    height of the particle's mass level in the exact column); also ``depth`` D and ``g``."""
    x = np.asarray(x, float)
    rho = np.asarray(rho, float)
    if not (g > 0 and width > 0 and h > 0):
        raise ValueError("g, width and h must be positive")
    if len(x) == 0 or rho.shape != (len(x),):
        raise ValueError("need one density per particle and at least one particle")
    masses = _masses(m, len(x))
    # ``mu`` given: the mass per width above each particle known otherwise (e.g. from its lattice row)
    mu = mass_coordinate(x[:, 1], masses, width, layer) if mu is None else np.asarray(mu, float)
    rho_exact = _hydrostatic_density(g * mu)
    s = ((3.0 * rho_exact - 2.0) ** 2 - 1.0) / (6.0 * g)
    rho_exact = density_at_depth(np.maximum(s, 0.0), g)
    depth = column_depth(masses.sum() / width, g)
    bulk = (s >= exclude * h) & (depth - s >= exclude * h)
    dev = np.abs(rho - rho_exact)
    n_bulk = int(bulk.sum())
    if n_bulk:
        max_abs = float(dev[bulk].max())
        rms = float(np.sqrt(np.mean(dev[bulk] ** 2)))
        max_rel = float((dev[bulk] / rho_exact[bulk]).max())
    else:
        max_abs = rms = max_rel = float("nan")
    return {"max_abs": max_abs, "rms": rms, "max_rel": max_rel, "n_bulk": n_bulk, "s": s, "mu": mu, "rho": rho,
            "rho_exact": rho_exact, "bulk": bulk, "y": x[:, 1].copy(), "y_exact": floor + depth - s,
            "depth": depth, "g": float(g)}


def _images(x, values, lo, hi, periodic, reach_lo, reach_hi):
    """Copies of the particles on periodic axes so that every point of [reach_lo, reach_hi] sees all the images
    within reach; values (N, k) travel with them."""
    for a in range(2):
        if not periodic[a]:
            continue
        length = hi[a] - lo[a]
        base = x.copy()
        base[:, a] = lo[a] + np.mod(base[:, a] - lo[a], length)
        shifts = np.arange(np.floor((reach_lo[a] - hi[a]) / length), np.ceil((reach_hi[a] - lo[a]) / length) + 1)
        xs = [base + np.eye(2)[a] * (k * length) for k in shifts]
        x = np.concatenate(xs)
        values = np.concatenate([values] * len(shifts))
    keep = np.all((x >= reach_lo) & (x <= reach_hi), axis=1)
    return x[keep], values[keep]


def pressure_grid(x, rho, m, h: float, window, cells, lo=None, hi=None, periodic=(False, False),
                  threshold: float = 0.5) -> dict:
    """Smooth-particle density and pressure interpolated onto the centres of a grid over a fixed window.

    x (N, 2), rho (N,) the particles' densities, m scalar or (N,), window = (xlo, xhi, ylo, yhi), cells =
    (nx, ny).  Optional box ``lo``, ``hi``, ``periodic`` adds the periodic images (default: open).
    Returns ``rho`` and ``P`` (ny, nx) (row k at height yc[k]), ``inside`` (rho > threshold), ``positive``
    (inside and P > 0), ``tensile`` (inside and P < 0), the centres ``xc`` (nx,), ``yc`` (ny,), ``window``."""
    from scipy.spatial import cKDTree

    x = np.asarray(x, float)[:, :2]
    rho = np.asarray(rho, float)
    masses = _masses(m, len(x))
    xlo, xhi, ylo, yhi = (float(v) for v in window)
    nx, ny = (int(c) for c in cells)
    if not (xhi > xlo and yhi > ylo and nx > 0 and ny > 0 and h > 0):
        raise ValueError(f"bad window {window!r}, cells {cells!r} or h {h!r}")
    xc = xlo + (np.arange(nx) + 0.5) * (xhi - xlo) / nx
    yc = ylo + (np.arange(ny) + 0.5) * (yhi - ylo) / ny
    gx, gy = np.meshgrid(xc, yc)
    points = np.column_stack([gx.ravel(), gy.ravel()])
    values = np.column_stack([masses, masses / rho * (rho**3 - rho**2)])
    reach_lo, reach_hi = np.array([xlo - h, ylo - h]), np.array([xhi + h, yhi + h])
    if any(periodic):
        if lo is None or hi is None:
            raise ValueError("a periodic axis needs the box lo and hi")
        blo, bhi, per = _box2(lo, hi, periodic)
        xp, vp = _images(x, values, blo, bhi, per, reach_lo, reach_hi)
    else:
        keep = np.all((x >= reach_lo) & (x <= reach_hi), axis=1)
        xp, vp = x[keep], values[keep]
    dens = np.zeros(len(points))
    pres = np.zeros(len(points))
    if len(xp):
        pairs = cKDTree(points).sparse_distance_matrix(cKDTree(xp), h, output_type="ndarray")
        w = lucy_weight(pairs["v"], h, 2)
        dens = np.bincount(pairs["i"], w * vp[pairs["j"], 0], len(points))
        pres = np.bincount(pairs["i"], w * vp[pairs["j"], 1], len(points))
    dens, pres = dens.reshape(ny, nx), pres.reshape(ny, nx)
    inside = dens > threshold
    return {"rho": dens, "P": pres, "inside": inside, "positive": inside & (pres > 0), "tensile": inside & (pres < 0),
            "xc": xc, "yc": yc, "window": (xlo, xhi, ylo, yhi)}


def mask_overlap(a, b) -> float:
    """Jaccard index |a & b| / |a | b| of two boolean masks of the same shape; 1 when both are empty."""
    a, b = np.asarray(a, bool), np.asarray(b, bool)
    if a.shape != b.shape:
        raise ValueError(f"masks differ in shape: {a.shape} and {b.shape}")
    union = int(np.count_nonzero(a | b))
    return 1.0 if union == 0 else int(np.count_nonzero(a & b)) / union


def area_fraction(mask, inside) -> float:
    """Cells of ``mask`` within the material over the material's cells (NaN when there is no material)."""
    mask, inside = np.asarray(mask, bool), np.asarray(inside, bool)
    if mask.shape != inside.shape:
        raise ValueError(f"masks differ in shape: {mask.shape} and {inside.shape}")
    n = int(np.count_nonzero(inside))
    return float("nan") if n == 0 else int(np.count_nonzero(mask & inside)) / n


def string_measure(x, m, lo, hi, periodic, reach: float | None = None, threshold: float = 0.5) -> dict:
    """Anisotropy of each particle's near-neighbour directions, a_i = 1 - lambda_min/lambda_max of T_i.

    x (N, 2); m the particle mass (sets the default reach 1.5 sqrt(m / 1)); box ``lo``, ``hi``, ``periodic``.
    Returns ``mean_anisotropy`` and ``fraction_stringy`` (a_i > threshold) over the particles that have
    neighbours, ``per_particle`` (N,) (NaN for isolated particles), ``n_isolated`` and ``reach``."""
    x = np.asarray(x, float)[:, :2]
    lo, hi, per = _box2(lo, hi, periodic)
    m = float(np.mean(np.asarray(m, float)))
    reach = 1.5 * np.sqrt(m / 1.0) if reach is None else float(reach)
    n = len(x)
    i, j, d, r = pairs_within(x, lo, hi, per, reach)
    ok = r > 0
    i, j, d, r = i[ok], j[ok], d[ok], r[ok]
    w = lucy_weight(r, reach, 2)
    e = d / r[:, None]
    txx, txy, tyy = w * e[:, 0] ** 2, w * e[:, 0] * e[:, 1], w * e[:, 1] ** 2

    def both(v):
        return np.bincount(i, v, n) + np.bincount(j, v, n)

    wsum, sxx, sxy, syy = both(w), both(txx), both(txy), both(tyy)
    have = wsum > 0
    a = np.full(n, np.nan)
    sxx, sxy, syy = sxx[have] / wsum[have], sxy[have] / wsum[have], syy[have] / wsum[have]
    half_trace = 0.5 * (sxx + syy)
    radius = np.sqrt((0.5 * (sxx - syy)) ** 2 + sxy**2)
    a[have] = 2.0 * radius / (half_trace + radius)
    vals = a[have]
    return {"mean_anisotropy": float(vals.mean()) if vals.size else float("nan"),
            "fraction_stringy": float(np.mean(vals > threshold)) if vals.size else float("nan"),
            "per_particle": a, "n_isolated": int(n - have.sum()), "reach": reach}


def _clip_to_cell(grid: dict, frame) -> None:
    """A periodic frame is one cell of an infinite slab: its periodic images (beyond lo, hi) are not material."""
    for a, centres in ((0, grid["xc"]), (1, grid["yc"])):
        if frame.periodic[a]:
            out = (centres < frame.lo[a]) | (centres >= frame.hi[a])
            sel = (slice(None), out) if a == 0 else (out, slice(None))
            for key in ("inside", "positive", "tensile"):
                grid[key][sel] = False


def clumping_measure(x, lo, hi, periodic, ratio: float = 1.5) -> dict:
    """The fraction of particles whose third-nearest neighbour is more than ``ratio`` times as far as the
    nearest: 0 on any 2D packing with four or more nearly equidistant neighbours (square, hexagonal, this
    scene's centred rectangular lattice: 1.0, 1.0, 1.25), near 1 where particles sit in pairs or in strings
    one particle thick (a chain's third neighbour is two spacings off).  Periodic axes add their images.
    Returns ``fraction``, ``median_ratio`` (median d3/d1) and ``per_particle`` (d3/d1)."""
    from scipy.spatial import cKDTree

    x = np.asarray(x, float)[:, :2]
    pts, lo2, hi2 = x, np.asarray(lo, float)[:2], np.asarray(hi, float)[:2]
    for a in (0, 1):
        if periodic[a]:
            length = hi2[a] - lo2[a]
            pts = np.concatenate([pts + np.eye(2)[a] * k * length for k in (-1, 0, 1)])
    d, _ = cKDTree(pts).query(x, k=4)
    r = d[:, 3] / np.maximum(d[:, 1], 1e-300)
    return {"fraction": float(np.mean(r > ratio)), "median_ratio": float(np.median(r)), "per_particle": r}


def frame_pressure_maps(run_dir, m, h: float, times, window, cells, dt: float) -> list:
    """Pressure maps of the frames of ``run_dir/traj.dump`` nearest the requested times (time = step dt).

    The density is the dump's ``rho`` column when it has one, else :func:`summation_density` in the frame's
    box.  Returns [(time of the frame, x (N, 2), rho (N,), :func:`pressure_grid` dict)], one per requested time,
    in the order asked."""
    verify_recorded(run_dir, ("traj.dump",))
    path = Path(run_dir) / "traj.dump"
    steps = np.unique(frame_steps(path))
    if steps.size == 0:
        raise ValueError(f"{path} holds no frame")
    chosen = [int(steps[np.argmin(np.abs(steps * dt - t))]) for t in times]
    wanted = set(chosen)
    maps = {}
    for frame in iter_frames(path):
        if frame.step not in wanted:
            continue
        x = frame.x[:, :2]
        if "rho" in frame.columns:
            rho = np.asarray(frame.columns["rho"], float)
        else:
            rho = summation_density(x, m, h, frame.lo, frame.hi, frame.periodic)
        grid = pressure_grid(x, rho, m, h, window, cells, lo=frame.lo, hi=frame.hi, periodic=frame.periodic[:2])
        _clip_to_cell(grid, frame)
        grid["frame_box"] = (np.asarray(frame.lo, float), np.asarray(frame.hi, float), tuple(frame.periodic))
        maps[frame.step] = (frame.step * dt, x, rho, grid)
        if len(maps) == len(wanted):
            break
    return [maps[s] for s in chosen]


# ---------------------------------------------------------------- the measures of a spam-column run

STAGES = (0.0, 10.0, 20.0)  # time after the release of Fig. 10's columns
GRID_PER_WIDTH = 64  # grid cells per column width W (common to every size)


def check_column(scene, run_dir):
    if scene.builder != "spam-column":
        raise InputError(f"{run_dir} is a run of {scene.name}, not of a spam-column scene")
    verify_recorded(run_dir, ("traj.dump",))


def geometry_of(scene) -> dict:
    """What the measures need of a spam-column scene, read off the scene itself: particle mass, h, the
    column's width W (the periodic width), and each particle's lattice row (0 at the top) from its initial
    height."""
    p = scene.particles
    heights, row = np.unique(np.round(p.positions[:, 1], 9), return_inverse=True)
    rows = len(heights)
    return {"mass": float(p.masses[0]), "h": float(scene.interactions[0].h), "width": float(scene.box.lengths[0]),
            "rows": rows, "row": rows - 1 - row, "per_row": p.n // rows}


def release_time(scene) -> float:
    rel = scene.control("lateral_release")
    return rel.at_step * scene.run.dt if rel is not None else 0.0


def window_of(scene) -> tuple:
    w = geometry_of(scene)["width"]
    return (-w, 2.0 * w, -0.05 * w, 1.15 * w)


def cells_of(scene) -> tuple:
    return (3 * GRID_PER_WIDTH, int(round(1.2 * GRID_PER_WIDTH)))


def stage_times(scene) -> list[float]:
    t0 = release_time(scene)
    return [t0 + d for d in STAGES if t0 + d <= scene.run.time + 1e-9]


def _frame_at(run_dir: Path, step: int):
    verify_recorded(run_dir, ("traj.dump",))
    for fr in iter_frames(run_dir / "traj.dump"):
        if fr.step == step:
            return fr
        if fr.step > step:
            break
    return None


def hydrostatics(scene, run_dir) -> dict:
    """The equilibrated column (the frame at the end of the damping) against the exact hydrostatic profile."""
    geo = geometry_of(scene)
    kin = scene.control("kinetic_control")
    if kin is None:
        return {"available": False, "why": "no equilibration (equilibration = 0)"}
    fr = _frame_at(Path(run_dir), kin.until_step)
    if fr is None:
        return {"available": False, "why": f"no dump frame at the end of the equilibration (step {kin.until_step}); "
                "set dump_every to a divisor of it"}
    x = fr.x[:, :2]
    rho = fr.columns["rho"] if "rho" in fr.columns else summation_density(x, geo["mass"], geo["h"], fr.lo, fr.hi,
                                                                          fr.periodic)
    rows = geo["row"][np.searchsorted(scene.particles.ids, fr.ids)]  # frames are sorted by id
    mu = (rows + 0.5) * geo["per_row"] * geo["mass"] / geo["width"]
    ordered = bool(all(x[rows == r, 1].min() > x[rows == r + 1, 1].max() for r in range(geo["rows"] - 1)))
    d = hydrostatic_deviation(x, rho, geo["mass"], scene.parameters["g"], geo["width"], geo["h"], mu=mu)
    ke = 0.5 * geo["mass"] * float(np.sum(fr.v[:, :2] ** 2))
    return {"available": True, "time": fr.step * scene.run.dt, "max_abs": d["max_abs"], "rms": d["rms"],
            "max_rel": d["max_rel"], "n_bulk": d["n_bulk"], "rows_ordered": ordered,
            "top": float(x[:, 1].max()), "exact_top": float(geo["width"]), "kinetic_energy": ke,
            "curve": d}


def run_measures(scene, run_dir) -> dict:
    """Everything twoview measures of one spam-column run: hydrostatics at the end of the damping, pressure
    maps, tensile area fractions and clumped fractions at the stages, the anisotropy measure at the end."""
    check_column(scene, run_dir)
    run_dir = Path(run_dir)
    geo = geometry_of(scene)
    times = stage_times(scene)
    maps = frame_pressure_maps(run_dir, geo["mass"], geo["h"], times, window_of(scene), cells_of(scene),
                               scene.run.dt)
    last = last_frame(run_dir / "traj.dump")
    strings = string_measure(last.x[:, :2], geo["mass"], last.lo, last.hi, last.periodic)
    return {"hydrostatics": hydrostatics(scene, run_dir), "maps": maps,
            "tensile_fraction": [area_fraction(g["tensile"], g["inside"]) for _, _, _, g in maps],
            "clumped_fraction": [clumping_measure(x, *g["frame_box"])["fraction"] for _, x, _, g in maps],
            "stage_times": [t for t, _, _, _ in maps],
            "strings": {"mean_anisotropy": strings["mean_anisotropy"],
                        "fraction_stringy": strings["fraction_stringy"], "time": last.step * scene.run.dt}}


def convergence(measures: dict) -> list[dict]:
    """Tensile-mask overlaps of successive sizes (sorted by n) at each common stage."""
    sizes = sorted(measures)
    out = []
    for a, b in zip(sizes[:-1], sizes[1:]):
        ma, mb = measures[a]["maps"], measures[b]["maps"]
        for k in range(min(len(ma), len(mb))):
            out.append({"sizes": [a, b], "time": ma[k][0], "tensile_overlap": mask_overlap(ma[k][3]["tensile"],
                                                                                          mb[k][3]["tensile"]),
                        "positive_overlap": mask_overlap(ma[k][3]["positive"], mb[k][3]["positive"]),
                        "material_overlap": mask_overlap(ma[k][3]["inside"], mb[k][3]["inside"])})
    return out
