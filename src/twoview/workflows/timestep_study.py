"""Timestep study: every engine/integrator pair over a list of dt -- error against dt and against cost.

Each run goes into ``runs/<engine>-<integrator>-dt<dt>/`` (a full run
directory, with the first and last trajectory frames) and lasts the horizon
``time``.  Two error measures:

* energy: max over the run of |E(t) - E(0)| / |E(0)| (``max_abs_rel_error``);
* trajectory: max |x - x_ref| at the horizon against a converged run of the
  same engine at a much smaller dt (reference: RK4 at dt_min/8; LAMMPS:
  Verlet at dt_min/16).  For a chaotic scene the horizon must stay inside the
  Lyapunov horizon, or the error measures chaos rather than the method: the
  default is the builder's ``suggested_horizon`` where it has one.

Cost: force evaluations (machine-independent) and wall seconds.  Slopes are
least-squares fits of log10 error against log10 dt over the points above the
rounding floor (``ROUNDOFF_FLOOR`` per step).  The crossover is where the
fitted error-against-force-evaluations lines of reference RK4 and reference
Verlet cross: below that error RK4 is the cheaper method.

The study is a plan (:func:`plan_study`: the horizon and the list of runs, the converged ones first), its
runs (:func:`run_point`, each independent of the others: ``--jobs N`` runs them on a process pool, a Slurm
job array one per task, see :mod:`twoview.workflows.study_array`) and their assembly (:func:`assemble`:
comparisons with the converged runs, fits, figures).  Timings are the only fields that differ between two
studies of the same plan: ``rows[].wall_seconds`` (also in ``pareto``) and the ``advice`` lines, which pick
the fastest run by wall time and quote it.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from ..analysis.tradeoff import ROUNDOFF_FLOOR, advice, crossover, fit_slope, pareto_front
from ..comparison import compare_runs
from ..errors import InputError
from ..plotting import loglog_fit_figure, pareto_figure
from ..rundir import staged, write_json
from ..scenes import get_builder, load_scene
from .fanout import run_tasks
from .run import run_scene

PAIRS = (("reference", "rk4"), ("reference", "verlet"), ("lammps", "verlet"))
CONVERGED = {"reference": ("rk4", 8), "lammps": ("verlet", 16)}  # integrator and dt_min divisor
TIMING_FIELDS = ("rows[].wall_seconds", "pareto.*[].wall_seconds", "advice")


def plan_study(spec: str, sets, dts, time: float | None = None, pairs=PAIRS) -> dict:
    """The horizon and the runs of a timestep study: ``points`` (index, tag, engine, integrator, dt,
    converged), the converged runs of each engine first, then every pair at every dt."""
    dts = sorted(set(float(d) for d in dts))
    if not dts or min(dts) <= 0:
        raise InputError("--dt needs a list of positive timesteps, e.g. --dt 0.01,0.02,0.04")
    base = load_scene(spec, sets)
    builder = get_builder(base.builder)
    suggested = builder.suggested_horizon(base.parameters)
    horizon = time if time is not None else (suggested if suggested is not None else base.run.time)
    for dt in dts:
        k = horizon / dt
        if abs(k - round(k)) > 1e-6 * max(k, 1.0):
            raise InputError(f"the horizon t = {horizon:g} is not a whole number of steps of dt = {dt:g}; "
                             "choose --time as a common multiple of the timesteps")
    points = []
    for engine in sorted({e for e, _ in pairs}):
        integ, div = CONVERGED[engine]
        dtc = dts[0] / div
        points.append({"tag": f"converged-{engine}-{integ}-dt{dtc:g}", "engine": engine, "integrator": integ,
                       "dt": dtc, "converged": True})
    points += [{"tag": f"{engine}-{integrator}-dt{dt:g}", "engine": engine, "integrator": integrator, "dt": dt,
                "converged": False} for engine, integrator in pairs for dt in dts]
    return {"study": "timestep", "scene": base.name, "spec": spec, "sets": list(sets), "time": horizon,
            "horizon_choice": ("given with --time" if time is not None else
                               "the scene builder's suggested horizon (inside the Lyapunov horizon)"
                               if suggested is not None else "the scene's own duration"),
            "pairs": [list(p) for p in pairs], "points": [{"index": k, **p} for k, p in enumerate(points)]}


def run_point(spec: str, sets, horizon: float, point: dict, runs_dir, progress: bool = True) -> dict:
    """Run one point of the plan into ``runs_dir/<tag>``: the scene at the point's dt to the horizon, with
    the first and last trajectory frames; return its summary."""
    scene = load_scene(spec, sets, {"dt": point["dt"], "time": horizon, "integrator": point["integrator"]})
    scene = dataclasses.replace(scene, outputs=dataclasses.replace(scene.outputs, dump_every=scene.run.steps))
    return run_scene(scene, Path(runs_dir) / point["tag"], point["engine"], progress=progress, fixed=("integrator",))


def describe_point(task, s) -> str:
    p = task[3]
    return f"{p['engine']}/{p['integrator']} dt={p['dt']:g}: {s['status']} in {s['wall_seconds']:.3g} s"


def run_study(spec: str, sets, dts, out_dir, time: float | None = None, pairs=PAIRS, progress=True,
              jobs: int = 1) -> dict:
    """The whole study into the new folder ``out_dir``: runs/<tag>/, study.json, figures, advice.txt.
    ``jobs``: runs at a time (a local process pool above 1); the numbers do not depend on it."""
    plan = plan_study(spec, sets, dts, time, pairs)
    with staged(out_dir) as stage:
        (stage / "runs").mkdir()
        tasks = [(spec, list(sets), plan["time"], p, str(stage / "runs"), progress and jobs == 1)
                 for p in plan["points"]]
        summaries = run_tasks(run_point, tasks, jobs, progress, f"timestep study {plan['scene']}", describe_point)
        study = assemble(plan, summaries, stage, stage)
    return study


def assemble(plan: dict, summaries: list, runs_base, out) -> dict:
    """study.json, the figures and advice.txt in ``out`` from the summaries of the plan's points (in its
    order), whose run directories lie in ``runs_base/runs/``; return the study."""
    runs_base, out = Path(runs_base), Path(out)
    pairs = [tuple(p) for p in plan["pairs"]]
    horizon, name = plan["time"], plan["scene"]
    converged, rows = {}, []
    for p, s in zip(plan["points"], summaries):
        run_dir = runs_base / "runs" / p["tag"]
        if p["converged"]:
            converged[p["engine"]] = (run_dir, p["integrator"], p["dt"])
            continue
        traj = None
        if s["status"] == "ok":
            rec, _ = compare_runs(run_dir, converged[p["engine"]][0])
            traj = float(rec["series"]["position_difference"][-1])
        rows.append({"engine": p["engine"], "integrator": p["integrator"], "dt": p["dt"], "steps": s["steps"],
                     "time": s["time"], "final_rel_error": s["energy"]["final_rel_error"],
                     "max_abs_rel_error": s["energy"]["max_abs_rel_error"], "trajectory_error": traj,
                     "wall_seconds": s["wall_seconds"], "force_evaluations": s["force_evaluations"],
                     "status": s["status"], "run_dir": str(Path("runs") / p["tag"])})
    slopes, fits, tslopes = {}, {}, {}
    for engine, integrator in pairs:
        sel = [r for r in rows if r["engine"] == engine and r["integrator"] == integrator and r["status"] == "ok"]
        key = f"{engine}/{integrator}"
        fit = fit_slope([r["dt"] for r in sel], [r["max_abs_rel_error"] for r in sel], [r["steps"] for r in sel])
        slopes[key] = fit[0] if fit else None
        fits[key] = {"slope": fit[0], "intercept": fit[1], "dts_used": fit[2]} if fit else None
        tsel = [r for r in sel if r["trajectory_error"]]
        tfit = fit_slope([r["dt"] for r in tsel], [r["trajectory_error"] for r in tsel], [1] * len(tsel))
        tslopes[key] = tfit[0] if tfit else None
    study = {
        "study": "timestep", "scene": name, "time": horizon, "horizon_choice": plan["horizon_choice"],
        "error_measure": "max over the run of |E(t) - E(0)| / |E(0)| (max_abs_rel_error)",
        "trajectory_error_measure": "max over particles of |x - x_converged| at the horizon, minimum image; "
                                    "converged run: " + "; ".join(f"{e}: {c[1]} at dt = {c[2]:g}"
                                                                   for e, c in converged.items()),
        "roundoff_floor_per_step": ROUNDOFF_FLOOR, "rows": rows, "slopes": slopes, "fits": fits,
        "trajectory_slopes": tslopes,
        "pareto": {k: [rows[i] | {"index": i} for i in pareto_front(rows, k)]
                   for k in ("max_abs_rel_error", "trajectory_error")},
        "crossover": {k: crossover(rows, k) for k in ("max_abs_rel_error", "trajectory_error")},
        "timing_fields": list(TIMING_FIELDS),
    }
    study["advice"] = advice(rows, "max_abs_rel_error", "energy error") + \
        advice(rows, "trajectory_error", "trajectory error")
    write_json(out / "study.json", study)
    groups = {f"{e}/{i}": ([r["dt"] for r in rows if (r["engine"], r["integrator"]) == (e, i)],
                           [r["max_abs_rel_error"] for r in rows if (r["engine"], r["integrator"]) == (e, i)])
              for e, i in pairs}
    lines = {k: (v["slope"], v["intercept"]) for k, v in fits.items() if v}
    loglog_fit_figure(out / "error_vs_dt.png", groups, "dt", "max |E(t)-E(0)|/|E(0)|", lines,
                      title=f"{name}: energy error against timestep (t = {horizon:g})")
    pareto_figure(out / "error_vs_cost.png", rows, study["pareto"], study["crossover"],
                  title=f"{name}: accuracy against cost (t = {horizon:g})")
    (out / "advice.txt").write_text("\n".join(study["advice"]) + "\n")
    return study
