"""Measures of the penetration scene (Hoover 2007, section VII, Fig. 11) and of the elastic-plastic solid's checks.

Run directories hold ``traj.dump`` with the columns ``id type x y z vx vy vz ep sxx syy szz sxy seq`` (ep the
effective plastic strain, s** the Cauchy stress, seq = sqrt(3/2)|dev sigma| the von Mises stress), frames every
``dump_every`` steps at time step * dt, and ``summary.json`` with ``dt`` and the scene ``parameters``.

* Penetration.  A rigid ball, one particle of type 2 (the highest id) of radius R (``ball_radius``), is fired
  down (-y) at a plate of type-1 smooth particles, initially -thickness <= y <= 0 on a square lattice of
  spacing s (``spacing``).  :func:`ball_history` follows the ball; its *depth* is how far its lowest point lies
  below the plate's original top surface, depth = y_top - (y_ball - R), y_top the highest plate particle of
  the first frame (negative before contact).  :func:`plate_measures` compares a frame with the first: the
  deflection (largest downward displacement -(y - y0) of any plate particle, and of the bottom-surface
  particles, the lowest of each lattice column), the plastic zone (particles with ep > threshold, area
  count s^2, its x range and its depth below y_top, from the current positions), max ep and max seq.
  :func:`history` and :func:`run_measures` take them at the frames nearest given times; :func:`compare_histories`
  measures how far two runs' ball trajectories differ.

* Elastic waves (:func:`wave_front`).  A square block |x|, |y| <= L/2 starts with v_c = A exp(-(x/w)^2)
  (c = x: a longitudinal bump, c = y: a shear bump); it splits into two pulses of amplitude A/2 moving at
  +-c_wave.  Along the central band |y| < band the mean |v_c| is binned by the particles' *initial* x (their
  Lagrangian coordinate: bins one lattice column wide hold the same particles in every frame; to linear
  order in the small amplitude the Lagrangian speed is the speed sqrt(M / rho0) of the exact solution).
  The pulse position x_peak (x > 0) is the bin of largest mean, refined by the vertex of the parabola through
  the logarithms of the three bins around it - exact for a Gaussian pulse sampled at its columns (the plain
  parabola through the values is used when one of them is 0).  x_peak = x0 + c t is fitted by least squares
  over a window: from the first frame where the pulses have separated (x_peak > 2 w) to before x_peak reaches
  0.8 L/2 and, given c_p, before the release from the free edges |y| = L/2 reaches the band,
  t < (L/2 - band) / c_p.

* Uniaxial strain (:func:`uniaxial_history`).  The block starts with v_x = rate x; near its centre the strain is
  uniaxial until release waves from the free edges arrive.  The mean stresses, seq and ep of the particles
  initially within |x|, |y| < region are followed, with the log strain ln(spread / initial spread) of their x,
  and the first frame with ep > 0 (the yield point, compared with :func:`twoview.physics.solid_theory.yield_point`).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import ReadError
from ..rundir import read_summary, verify_recorded
from ..trajio import frame_steps, iter_frames

BALL_TYPE = 2
PLATE_TYPE = 1
SOLID_COLUMNS = ("ep", "sxx", "syy", "szz", "sxy", "seq")


# ---------------------------------------------------------------- reading a run

def _dump(run_dir) -> Path:
    """The run's traj.dump, once checked against summary.json's record (twoview.rundir.verify_recorded)."""
    verify_recorded(run_dir, ("traj.dump",))
    return Path(run_dir) / "traj.dump"


def _parameters(run_dir, meta=None) -> tuple[float, dict]:
    """(dt, parameters) of a run's summary.json, or ``meta`` = (dt, parameters) when given (a run being finished,
    whose summary.json is not written yet)."""
    if meta is not None:
        return float(meta[0]), dict(meta[1])
    summary = read_summary(run_dir)
    params = summary.get("parameters") or {}
    if not isinstance(params, dict):
        raise ReadError(f"{Path(run_dir) / 'summary.json'}: parameters is not a dict")
    return float(summary["dt"]), params


def _parameter(run_dir, params: dict, name: str) -> float:
    if name not in params:
        raise ReadError(f"{Path(run_dir) / 'summary.json'} lacks parameters.{name}: not a penetration run")
    return float(params[name])


def _require_columns(frame, names, path) -> None:
    missing = [c for c in names if c not in frame.columns]
    if missing:
        raise ReadError(f"{path}: the frame at step {frame.step} lacks the columns {', '.join(missing)}")


def ball_index(frame) -> int:
    """Row of the ball in a frame (sorted by id): the highest id, which must be of type 2."""
    if len(frame.ids) == 0 or frame.types[-1] != BALL_TYPE:
        raise ReadError(f"frame at step {frame.step}: the particle of highest id is not of type {BALL_TYPE} "
                        "(the ball)")
    return len(frame.ids) - 1


def plate_top(first) -> float:
    """The original top surface of the plate: the highest y of the type-1 particles in the first frame."""
    plate = first.types == PLATE_TYPE
    if not plate.any():
        raise ReadError(f"frame at step {first.step} holds no plate particle (type {PLATE_TYPE})")
    return float(first.columns["y"][plate].max())


def time_key(t: float) -> str:
    """The suffix for a time in summary keys: 4.0 -> 't4', 2.5 -> 't2p5', 0.125 -> 't0p125'."""
    return "t" + f"{float(t):g}".replace("-", "m").replace(".", "p")


def nearest_steps(run_dir, times, dt: float) -> list[int]:
    """The dump's steps whose times (step dt) lie nearest the requested times, in the order asked."""
    # the frames iter_frames yields: each step beyond the last read (a dump restarted from an earlier step
    # repeats steps, which the reader skips)
    seen, kept = -np.inf, []
    for st in frame_steps(_dump(run_dir)):
        if st > seen:
            kept.append(st)
            seen = st
    steps = np.asarray(kept, np.int64)
    if steps.size == 0:
        raise ReadError(f"{_dump(run_dir)} holds no frame")
    return [int(steps[np.argmin(np.abs(steps * dt - float(t)))]) for t in times]


def _scan(run_dir, steps=()) -> dict:
    """One pass over the dump: the ball in every frame, the first frame and the frames at ``steps``."""
    path = _dump(run_dir)
    wanted = set(int(s) for s in steps)
    first, picked, rows = None, {}, []
    for fr in iter_frames(path):
        if first is None:
            first = fr
        k = ball_index(fr)
        c = fr.columns
        rows.append((fr.step, c["x"][k], c["y"][k], c["vx"][k], c["vy"][k]))
        if fr.step in wanted:
            picked[fr.step] = fr
    if first is None:
        raise ReadError(f"trajectory {str(path)!r} holds no frame")
    return {"first": first, "picked": picked, "ball": np.array(rows, float).reshape(-1, 5)}


def _ball_dict(rows: np.ndarray, dt: float, top: float, radius: float) -> dict:
    step = rows[:, 0].astype(np.int64)
    y = rows[:, 2]
    return {"step": step, "time": step * dt, "x": rows[:, 1].copy(), "y": y.copy(), "vx": rows[:, 3].copy(),
            "vy": rows[:, 4].copy(), "depth": top - (y - radius), "top": top, "radius": radius}


def ball_history(run_dir, meta=None) -> dict:
    """The ball in every frame: ``time``, ``step``, ``x``, ``y``, ``vx``, ``vy`` (N_frames,) and ``depth`` =
    y_top - (y - R), how far its lowest point is below the plate's original top y_top (``top``; ``radius`` R)."""
    dt, params = _parameters(run_dir, meta)
    radius = _parameter(run_dir, params, "ball_radius")
    scan = _scan(run_dir)
    return _ball_dict(scan["ball"], dt, plate_top(scan["first"]), radius)


def frames_at(run_dir, times, meta=None) -> tuple:
    """(first frame, [(time of the frame, frame)] nearest each requested time, in the order asked)."""
    dt, _ = _parameters(run_dir, meta)
    chosen = nearest_steps(run_dir, times, dt)
    scan = _scan(run_dir, chosen)
    return scan["first"], [(s * dt, scan["picked"][s]) for s in chosen]


# ---------------------------------------------------------------- the plate

def _match(first, frame, mask) -> np.ndarray:
    """Rows of ``frame`` holding the particles ``first.ids[mask]`` (both sorted by id)."""
    ids = first.ids[mask]
    rows = np.searchsorted(frame.ids, ids)
    if np.any(rows >= len(frame.ids)) or np.any(frame.ids[np.minimum(rows, len(frame.ids) - 1)] != ids):
        raise ReadError(f"the frame at step {frame.step} lacks plate particles of the first frame")
    return rows


def bottom_surface(x0, y0, spacing: float) -> np.ndarray:
    """Boolean (N,): the particle of lowest y in each lattice column (columns: x0 rounded to the spacing)."""
    x0, y0 = np.asarray(x0, float), np.asarray(y0, float)
    out = np.zeros(len(x0), bool)
    if len(x0) == 0:
        return out
    col = np.round((x0 - x0.min()) / spacing).astype(np.int64)
    order = np.lexsort((y0, col))
    starts = np.concatenate(([True], col[order][1:] != col[order][:-1]))
    out[order[starts]] = True
    return out


def plate_measures(first, frame, spacing: float, threshold: float = 1e-3) -> dict:
    """Deflection and plastic zone of the plate in ``frame`` against the ``first`` frame (trajio Frames).

    Returns floats: ``deflection`` max -(y - y0) over the plate particles and ``deflection_x`` its initial x;
    ``bottom_deflection``, ``bottom_deflection_x`` the same over the bottom surface (the lowest particle of each
    column in the first frame); ``plastic_count`` (ep > threshold), ``plastic_area`` = count s^2,
    ``plastic_xmin``, ``plastic_xmax`` (current x range) and ``plastic_depth`` = y_top - min y of the plastic
    particles (NaN without plastic particles); ``max_ep``, ``max_seq``; ``top`` y_top."""
    if not spacing > 0:
        raise ValueError(f"spacing must be positive, got {spacing!r}")
    _require_columns(frame, ("ep", "seq"), "dump")
    plate = first.types == PLATE_TYPE
    top = plate_top(first)
    rows = _match(first, frame, plate)
    x0, y0 = first.columns["x"][plate], first.columns["y"][plate]
    x, y = frame.columns["x"][rows], frame.columns["y"][rows]
    ep, seq = frame.columns["ep"][rows], frame.columns["seq"][rows]
    down = -(y - y0)
    bottom = bottom_surface(x0, y0, spacing)
    k, kb = int(np.argmax(down)), int(np.flatnonzero(bottom)[np.argmax(down[bottom])])
    plastic = ep > threshold
    n = int(plastic.sum())
    nan = float("nan")
    return {"deflection": float(down[k]), "deflection_x": float(x0[k]),
            "bottom_deflection": float(down[kb]), "bottom_deflection_x": float(x0[kb]),
            "plastic_count": n, "plastic_area": n * float(spacing) ** 2,
            "plastic_xmin": float(x[plastic].min()) if n else nan,
            "plastic_xmax": float(x[plastic].max()) if n else nan,
            "plastic_depth": float(top - y[plastic].min()) if n else nan,
            "max_ep": float(ep.max()), "max_seq": float(seq.max()), "top": top}


def history(run_dir, times, meta=None) -> dict:
    """The ball and the plate at the frames nearest each requested time: arrays (len(times),) ``requested``,
    ``time`` (the frame's), ``step``, ``ball_x``, ``ball_y``, ``ball_vx``, ``ball_vy``, ``depth`` and every
    :func:`plate_measures` key (spacing from the summary's ``spacing``); ``ball`` the whole ball history."""
    dt, params = _parameters(run_dir, meta)
    radius = _parameter(run_dir, params, "ball_radius")
    spacing = _parameter(run_dir, params, "spacing")
    chosen = nearest_steps(run_dir, times, dt)
    scan = _scan(run_dir, chosen)
    first = scan["first"]
    ball = _ball_dict(scan["ball"], dt, plate_top(first), radius)
    at = [int(np.searchsorted(ball["step"], s)) for s in chosen]
    out = {"requested": np.asarray(times, float), "time": ball["time"][at], "step": ball["step"][at],
           "ball_x": ball["x"][at], "ball_y": ball["y"][at], "ball_vx": ball["vx"][at], "ball_vy": ball["vy"][at],
           "depth": ball["depth"][at]}
    measures = [plate_measures(first, scan["picked"][s], spacing) for s in chosen]
    for key in (measures[0] if measures else {}):
        out[key] = np.array([m[key] for m in measures], float)
    out["ball"] = ball
    return out


RUN_MEASURE_KEYS = ("ball_vy", "depth", "deflection", "bottom_deflection", "plastic_area", "plastic_depth",
                    "max_ep")


def run_measures(run_dir, times=(4.0, 12.0, 20.0), meta=None) -> dict:
    """Plain floats for summary.json: for each time (key suffix :func:`time_key`) the frame's ``time_t*``,
    ``ball_vy_t*``, ``depth_t*``, ``deflection_t*``, ``bottom_deflection_t*``, ``plastic_area_t*``,
    ``plastic_depth_t*``, ``max_ep_t*``; and ``ball_vy_initial``, ``ball_vy_final``, ``depth_final``,
    ``time_final``, ``depth_max`` with ``time_depth_max``."""
    h = history(run_dir, times, meta)
    ball = h["ball"]
    out = {}
    gaps = np.diff(ball["time"])
    reach = 0.5 * float(np.median(gaps)) if gaps.size else 0.0
    for k, t in enumerate(times):
        key = time_key(t)
        if abs(float(h["time"][k]) - float(t)) > reach + 1e-9 * max(1.0, abs(float(t))):
            continue  # no frame near this time (the run ended before it): leave it out rather than mislabel one
        out[f"time_{key}"] = float(h["time"][k])
        for name in RUN_MEASURE_KEYS:
            out[f"{name}_{key}"] = float(h[name][k])
    j = int(np.argmax(ball["depth"]))
    out.update({"ball_vy_initial": float(ball["vy"][0]), "ball_vy_final": float(ball["vy"][-1]),
                "depth_final": float(ball["depth"][-1]), "time_final": float(ball["time"][-1]),
                "depth_max": float(ball["depth"][j]), "time_depth_max": float(ball["time"][j])})
    return out


def compare_histories(a, b) -> dict:
    """How far two ball histories (:func:`ball_history` dicts, or run directories) differ over their common times.

    b is interpolated (linearly) onto a's frame times within b's time range unless both have the same frame
    times.  Returns ``max_vy_difference`` and ``time_max_vy_difference``, ``max_depth_difference`` and
    ``time_max_depth_difference``, ``max_vy_difference_rel`` (over max |vy| of a), ``n_times``, ``interpolated``,
    ``t_start``, ``t_end``."""
    a = ball_history(a) if isinstance(a, (str, Path)) else a
    b = ball_history(b) if isinstance(b, (str, Path)) else b
    ta, tb = np.asarray(a["time"], float), np.asarray(b["time"], float)
    if ta.size == 0 or tb.size == 0:
        raise ValueError("the two histories have no common time")
    tscale = max(1.0, float(np.abs(ta).max(initial=0.0)))
    same = ta.shape == tb.shape and np.allclose(ta, tb, rtol=1e-12, atol=1e-12 * tscale)
    if same:
        keep = np.ones(len(ta), bool)
        vy_b, depth_b = np.asarray(b["vy"], float), np.asarray(b["depth"], float)
    else:
        tol = 1e-9 * max(1.0, float(np.abs(tb).max(initial=0)))
        keep = (ta >= tb.min(initial=np.inf) - tol) & (ta <= tb.max(initial=-np.inf) + tol)
        vy_b = np.interp(ta[keep], tb, b["vy"])
        depth_b = np.interp(ta[keep], tb, b["depth"])
    t = ta[keep]
    if t.size == 0:
        raise ValueError("the two histories have no common time")
    dvy = np.abs(np.asarray(a["vy"], float)[keep] - vy_b)
    dd = np.abs(np.asarray(a["depth"], float)[keep] - depth_b)
    i, j = int(np.argmax(dvy)), int(np.argmax(dd))
    scale = float(np.abs(np.asarray(a["vy"], float)).max())
    return {"max_vy_difference": float(dvy[i]), "time_max_vy_difference": float(t[i]),
            "max_depth_difference": float(dd[j]), "time_max_depth_difference": float(t[j]),
            "max_vy_difference_rel": float(dvy[i] / scale) if scale > 0 else float("nan"),
            "n_times": int(t.size), "interpolated": not same, "t_start": float(t[0]), "t_end": float(t[-1])}


# ---------------------------------------------------------------- elastic waves

def lattice_spacing(x) -> float:
    """The median nearest-neighbour distance of positions x (N, 2): the spacing of a lattice."""
    from scipy.spatial import cKDTree

    x = np.asarray(x, float)[:, :2]
    if len(x) < 2:
        raise ValueError("need two particles or more for a spacing")
    d, _ = cKDTree(x).query(x, k=2)
    return float(np.median(d[:, 1]))


def refine_peak(values, k: int) -> float:
    """Offset from bin k (a local maximum of ``values``), in bins, of the vertex of the parabola through
    ln(values[k-1:k+2]) (exact for equally spaced samples of a Gaussian), or through the values themselves where
    one is <= 0; within [-1/2, 1/2], and 0 at an edge of the array."""
    if k <= 0 or k >= len(values) - 1:
        return 0.0
    a, b, c = (float(v) for v in values[k - 1:k + 2])
    if min(a, b, c) > 0:
        a, b, c = math.log(a), math.log(b), math.log(c)
    curv = a - 2.0 * b + c
    if not curv < 0:
        return 0.0
    return float(np.clip(0.5 * (a - c) / curv, -0.5, 0.5))


def pulse_position(x0, value, bin_width: float, origin: float = 0.0) -> float:
    """Position of the maximum of mean ``value`` binned by ``x0`` in bins of ``bin_width`` centred on
    origin + k bin_width (k >= 0: the x > 0 side, from the bin about the origin), refined by :func:`refine_peak`.
    NaN when no particle lies in a bin."""
    x0, value = np.asarray(x0, float), np.asarray(value, float)
    k = np.round((x0 - origin) / bin_width).astype(np.int64)
    ok = k >= 0
    if not ok.any():
        return float("nan")
    k, value = k[ok], value[ok]
    n = int(k.max()) + 1
    count = np.bincount(k, minlength=n)
    mean = np.bincount(k, value, minlength=n) / np.maximum(count, 1)
    peak = int(np.argmax(np.where(count > 0, mean, -np.inf)))
    return float(origin + (peak + refine_peak(mean, peak)) * bin_width)


def fit_line(t, x) -> dict:
    """Least squares x = x0 + c t: ``c``, ``c_err`` (standard error, sqrt(SSR/(n-2)/Stt)), ``x0``, ``n``."""
    t, x = np.asarray(t, float), np.asarray(x, float)
    n = len(t)
    if n < 2:
        return {"c": float("nan"), "c_err": float("nan"), "x0": float("nan"), "n": n}
    tm, xm = t.mean(), x.mean()
    stt = float(np.sum((t - tm) ** 2))
    if stt == 0:
        return {"c": float("nan"), "c_err": float("nan"), "x0": float("nan"), "n": n}
    c = float(np.sum((t - tm) * (x - xm)) / stt)
    x0 = float(xm - c * tm)
    err = float(np.sqrt(np.sum((x - x0 - c * t) ** 2) / (n - 2) / stt)) if n > 2 else float("nan")
    return {"c": c, "c_err": err, "x0": x0, "n": n}


def wave_front(run_dir, component: str, band: float | None = None, window=None, c_p: float | None = None,
               width: float | None = None, half_length: float | None = None, bin_width: float | None = None,
               meta=None) -> dict:
    """The speed of the right-going pulse of a Gaussian velocity bump v_component = A exp(-(x/w)^2) (see the module).

    ``component`` "x" (longitudinal) or "y" (shear); ``band``: the half-width of the central band |y0| < band
    (default two lattice spacings s, the median nearest-neighbour distance of the first frame); ``window`` (t0, t1)
    of the fit (default: from the first frame with x_peak > 2 w to before x_peak >= 0.8 L/2 and, given ``c_p``,
    t < (L/2 - band) / c_p); ``width`` w (default sqrt(2 sum x0^2 |v| / sum |v|) over the band in the first frame,
    exact for a continuous Gaussian); ``half_length`` L/2 (default the largest |x0| plus s/2); ``bin_width``
    (default s, bins centred on the lattice column nearest x = 0).

    Returns ``c``, ``c_err``, ``x0`` of the fit, ``window`` [t0, t1], ``n_used``, the points ``t``, ``x_peak``
    (every frame) and ``used`` (bool), and ``width``, ``half_length``, ``band``, ``bin_width``, ``component``."""
    if component not in ("x", "y"):
        raise ValueError(f"component must be 'x' or 'y', got {component!r}")
    dt, _ = _parameters(run_dir, meta)
    first, times, peaks = None, [], []
    for fr in iter_frames(_dump(run_dir)):
        if first is None:
            first = fr
            x0, y0 = fr.columns["x"], fr.columns["y"]
            s = lattice_spacing(np.column_stack([x0, y0]))
            band = 2.0 * s if band is None else float(band)
            sel = np.abs(y0) < band
            if not sel.any():
                raise ValueError(f"no particle lies in the band |y| < {band:g}")
            xb = x0[sel]
            b = s if bin_width is None else float(bin_width)
            origin = float(xb[np.argmin(np.abs(xb))])
            if half_length is None:
                half_length = float(np.abs(x0).max() + 0.5 * s)
        if len(fr.ids) == len(first.ids) and np.array_equal(fr.ids, first.ids):
            v = fr.columns["v" + component][sel]
        else:
            v = fr.columns["v" + component][_match(first, fr, sel)]
        if fr is first and width is None:
            wv = np.abs(v)
            width = float(np.sqrt(2.0 * np.sum(xb**2 * wv) / np.sum(wv))) if wv.sum() > 0 else float("nan")
        times.append(fr.step * dt)
        peaks.append(pulse_position(xb, np.abs(v), b, origin))
    if first is None:
        raise ReadError(f"trajectory {str(_dump(run_dir))!r} holds no frame")
    t, xp = np.asarray(times), np.asarray(peaks)
    if window is None:
        apart = np.flatnonzero(xp > 2.0 * width)
        t0 = float(t[apart[0]]) if apart.size else float("inf")
        far = np.flatnonzero((xp >= 0.8 * half_length) & (t >= t0))
        t1 = float(t[far[0]]) if far.size else float("inf")
        if c_p is not None:
            t1 = min(t1, (half_length - band) / float(c_p))
        used = (t >= t0) & (t < t1)
    else:
        t0, t1 = (float(v) for v in window)
        used = (t >= t0) & (t <= t1)
    used &= np.isfinite(xp)
    fit = fit_line(t[used], xp[used])
    return {"c": fit["c"], "c_err": fit["c_err"], "x0": fit["x0"], "window": [t0, t1], "n_used": int(used.sum()),
            "t": t, "x_peak": xp, "used": used, "width": float(width), "half_length": float(half_length),
            "band": float(band), "bin_width": float(b), "component": component}


# ---------------------------------------------------------------- uniaxial strain

def uniaxial_history(run_dir, region: float | None = None, meta=None) -> dict:
    """Mean stresses of the central particles of a block started with v_x = rate x.

    The particles initially within |x|, |y| < ``region`` (default two lattice spacings) are followed.  Returns
    arrays over the frames: ``time``, ``sxx``, ``syy``, ``szz``, ``seq``, ``ep`` (means over them) and ``strain``
    = ln(rms x-spread about their mean / its initial value), the log strain of a homogeneous stretch; and
    ``rate`` (sum vx x / sum x^2 over the whole first frame), ``n_region``, ``region``, the yield point
    ``yield_time`` (first frame with mean ep > 0), ``yield_time_before`` (the frame before it), ``yield_sxx``,
    ``yield_strain`` (NaN without yielding)."""
    dt, _ = _parameters(run_dir, meta)
    path = _dump(run_dir)
    first, rows, sel = None, [], None
    names = ("sxx", "syy", "szz", "seq", "ep")
    for fr in iter_frames(path):
        _require_columns(fr, names, path)
        if first is None:
            first = fr
            x0, y0 = fr.columns["x"], fr.columns["y"]
            if region is None:
                region = 2.0 * lattice_spacing(np.column_stack([x0, y0]))
            sel = (np.abs(x0) < region) & (np.abs(y0) < region)
            if not sel.any():
                raise ValueError(f"no particle lies within |x|, |y| < {region:g}")
            xs = x0[sel]
            spread0 = float(np.sqrt(np.mean((xs - xs.mean()) ** 2)))
            rate = float(np.sum(fr.columns["vx"] * x0) / np.sum(x0**2)) if np.sum(x0**2) > 0 else float("nan")
        r = sel if (len(fr.ids) == len(first.ids) and np.array_equal(fr.ids, first.ids)) else _match(first, fr, sel)
        xs = fr.columns["x"][r]
        spread = float(np.sqrt(np.mean((xs - xs.mean()) ** 2)))
        strain = math.log(spread / spread0) if spread0 > 0 and spread > 0 else float("nan")
        rows.append([fr.step * dt, *(float(np.mean(fr.columns[c][r])) for c in names), strain])
    if first is None:
        raise ReadError(f"trajectory {str(path)!r} holds no frame")
    data = np.array(rows, float)
    out = {"time": data[:, 0], **{c: data[:, k + 1] for k, c in enumerate(names)}, "strain": data[:, 6],
           "rate": rate, "n_region": int(sel.sum()), "region": float(region)}
    yielded = np.flatnonzero(out["ep"] > 0)
    nan = float("nan")
    if yielded.size:
        k = int(yielded[0])
        out.update({"yield_time": float(out["time"][k]), "yield_time_before": float(out["time"][k - 1]) if k else nan,
                    "yield_sxx": float(out["sxx"][k]), "yield_strain": float(out["strain"][k])})
    else:
        out.update({"yield_time": nan, "yield_time_before": nan, "yield_sxx": nan, "yield_strain": nan})
    return out
