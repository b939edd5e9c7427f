"""Timestep study: every engine/integrator pair over a list of dt, energy error against dt and cost.

Each run goes into ``runs/<engine>-<integrator>-dt<dt>/`` (a full run
directory, with only the first and last trajectory frames).  Slopes are fitted
by least squares on log10 |max_abs_rel_error| against log10 dt, using the
points whose error is above the roundoff floor (``ROUNDOFF_FLOOR`` times the
number of steps; below it the error measures rounding, not the method).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..engines import run_scene
from ..errors import InputError
from ..plotting import loglog_fit_figure
from ..rundir import staged, write_json
from ..scene.loader import load_scene

PAIRS = (("reference", "rk4"), ("reference", "verlet"), ("lammps", "verlet"))
ROUNDOFF_FLOOR = 1e-15  # per step, relative energy error attributable to double-precision rounding


def fit_slope(dt, err, steps) -> tuple[float, float, list[float]] | None:
    """(slope, intercept, dts used) of log10|err| = intercept + slope log10 dt, over points above the floor."""
    dt, err, steps = (np.asarray(a, float) for a in (dt, err, steps))
    use = np.isfinite(err) & (np.abs(err) > ROUNDOFF_FLOOR * steps)
    if use.sum() < 2:
        return None
    s, c = np.polyfit(np.log10(dt[use]), np.log10(np.abs(err[use])), 1)
    return float(s), float(c), dt[use].tolist()


def run_study(spec: str, sets, dts, out_dir, time: float | None = None, pairs=PAIRS, progress=True) -> dict:
    dts = sorted(set(float(d) for d in dts))
    if not dts or min(dts) <= 0:
        raise InputError("--dt needs a list of positive timesteps, e.g. --dt 0.01,0.02,0.04")
    rows = []
    name = load_scene(spec, sets).name
    with staged(out_dir) as stage:
        (stage / "runs").mkdir()
        for engine, integrator in pairs:
            for dt in dts:
                scene = load_scene(spec, sets, {"dt": dt, "time": time, "integrator": integrator})
                scene = dataclasses.replace(scene, outputs=dataclasses.replace(scene.outputs, dump_every=scene.run.steps))
                run_dir = stage / "runs" / f"{engine}-{integrator}-dt{dt:g}"
                s = run_scene(scene, run_dir, engine, progress=progress)
                rows.append({"engine": engine, "integrator": integrator, "dt": dt, "steps": s["steps"],
                             "time": s["time"], "final_rel_error": s["energy"]["final_rel_error"],
                             "max_abs_rel_error": s["energy"]["max_abs_rel_error"],
                             "wall_seconds": s["wall_seconds"], "force_evaluations": s["force_evaluations"],
                             "status": s["status"], "run_dir": str(Path("runs") / run_dir.name)})
        slopes, fits = {}, {}
        for engine, integrator in pairs:
            sel = [r for r in rows if r["engine"] == engine and r["integrator"] == integrator and r["status"] == "ok"]
            fit = fit_slope([r["dt"] for r in sel], [r["max_abs_rel_error"] for r in sel], [r["steps"] for r in sel])
            key = f"{engine}/{integrator}"
            slopes[key] = fit[0] if fit else None
            fits[key] = {"slope": fit[0], "intercept": fit[1], "dts_used": fit[2]} if fit else None
        study = {"study": "timestep", "scene": name, "time": rows[0]["time"],
                 "error_measure": "max over the run of |E(t) - E(0)| / |E(0)| (max_abs_rel_error)",
                 "roundoff_floor_per_step": ROUNDOFF_FLOOR, "rows": rows, "slopes": slopes, "fits": fits}
        write_json(stage / "study.json", study)
        groups = {f"{e}/{i}": ([r["dt"] for r in rows if (r["engine"], r["integrator"]) == (e, i)],
                               [r["max_abs_rel_error"] for r in rows if (r["engine"], r["integrator"]) == (e, i)])
                  for e, i in pairs}
        lines = {k: (v["slope"], v["intercept"]) for k, v in fits.items() if v}
        loglog_fit_figure(stage / "error_vs_dt.png", groups, "dt", "max |E(t)-E(0)|/|E(0)|", lines,
                          title=f"{study['scene']}: energy error against timestep (t = {study['time']:g})")
        cost = {f"{e}/{i}": ([r["force_evaluations"] for r in rows if (r["engine"], r["integrator"]) == (e, i)],
                             [r["max_abs_rel_error"] for r in rows if (r["engine"], r["integrator"]) == (e, i)])
                for e, i in pairs}
        loglog_fit_figure(stage / "error_vs_cost.png", cost, "force evaluations", "max |E(t)-E(0)|/|E(0)|",
                          title=f"{study['scene']}: accuracy against cost")
    return study
