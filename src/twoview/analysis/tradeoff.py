"""The speed/accuracy trade measured by a set of runs: error slopes, the Pareto front, the RK4/Verlet crossover, advice.

``rows`` are plain records of runs with ``engine``, ``integrator``, ``dt``,
``steps``, ``time``, ``force_evaluations``, ``wall_seconds``, ``status`` and
one or more error measures (e.g. ``max_abs_rel_error``).  Slopes are
least-squares fits of log10 error against log10 dt over the points above the
rounding floor (``ROUNDOFF_FLOOR`` per step).  The crossover is where the
fitted error-against-force-evaluations lines of RK4 and Verlet cross: below
that error RK4 is the cheaper method.
"""

from __future__ import annotations

import numpy as np

ROUNDOFF_FLOOR = 1e-15  # per step, relative energy error attributable to double-precision rounding
TARGETS = (1e-3, 1e-6, 1e-9)


def summary_row(summary: dict, **extra) -> dict:
    """The trade-off record of one run from its summary.json."""
    return {"engine": summary["engine"], "integrator": summary["integrator"], "dt": summary["dt"],
            "steps": summary["steps"], "time": summary["time"],
            "max_abs_rel_error": summary["energy"]["max_abs_rel_error"], "wall_seconds": summary["wall_seconds"],
            "force_evaluations": summary["force_evaluations"], "status": summary["status"], **extra}


def fit_slope(dt, err, steps) -> tuple[float, float, list[float]] | None:
    """(slope, intercept, dts used) of log10|err| = intercept + slope log10 dt, over points above the floor."""
    dt, err, steps = (np.asarray(a, float) for a in (dt, err, steps))
    use = np.isfinite(err) & (np.abs(err) > ROUNDOFF_FLOOR * steps)
    if use.sum() < 2:
        return None
    s, c = np.polyfit(np.log10(dt[use]), np.log10(np.abs(err[use])), 1)
    return float(s), float(c), dt[use].tolist()


def pareto_front(rows: list, key: str) -> list[int]:
    """Indices of the rows not beaten in both cost (force evaluations) and error ``key``."""
    order = sorted((i for i, r in enumerate(rows) if r.get(key) is not None and r["status"] == "ok"),
                   key=lambda i: (rows[i]["force_evaluations"], rows[i][key]))
    front, best = [], np.inf
    for i in order:
        if rows[i][key] < best:
            front.append(i)
            best = rows[i][key]
    return front


def crossover(rows: list, key: str, engine: str = "reference") -> dict | None:
    """Error below which RK4 costs fewer force evaluations than Verlet, from power-law fits of error vs cost."""
    fits = {}
    for integ in ("rk4", "verlet"):
        sel = [r for r in rows if (r["engine"], r["integrator"]) == (engine, integ) and r["status"] == "ok"
               and r.get(key) and r[key] > ROUNDOFF_FLOOR * r["steps"]]
        if len(sel) < 2:
            return None
        b, a = np.polyfit(np.log10([r["force_evaluations"] for r in sel]), np.log10([r[key] for r in sel]), 1)
        fits[integ] = (float(a), float(b))
    (a4, b4), (a2, b2) = fits["rk4"], fits["verlet"]
    if abs(b4 - b2) < 1e-12:
        return None
    logc = (a2 - a4) / (b4 - b2)
    return {"error": float(10 ** (a4 + b4 * logc)), "force_evaluations": float(10**logc),
            "fits": {k: {"intercept": v[0], "slope": v[1]} for k, v in fits.items()},
            "meaning": f"below this {key}, RK4 reaches a given accuracy with fewer force evaluations than Verlet"}


def advice(rows: list, key: str, what: str) -> list[str]:
    out = []
    for target in TARGETS:
        ok = [r for r in rows if r["status"] == "ok" and r.get(key) is not None and r[key] <= target]
        if not ok:
            out.append(f"for {what} below {target:g}: no run in this study reached it")
            continue
        best = min(ok, key=lambda r: r["wall_seconds"])
        out.append(f"for {what} below {target:g}, use {best['engine']}/{best['integrator']} at dt = {best['dt']:g}: "
                   f"measured {best[key]:.2g}, {best['wall_seconds']:.3g} s and {best['force_evaluations']} force "
                   f"evaluations over t = {best['time']:g}")
    return out
