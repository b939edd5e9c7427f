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
from .run import run_scene

PAIRS = (("reference", "rk4"), ("reference", "verlet"), ("lammps", "verlet"))
CONVERGED = {"reference": ("rk4", 8), "lammps": ("verlet", 16)}  # integrator and dt_min divisor


def run_study(spec: str, sets, dts, out_dir, time: float | None = None, pairs=PAIRS, progress=True) -> dict:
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
    engines = sorted({e for e, _ in pairs})
    rows = []

    def one(engine, integrator, dt, tag):
        scene = load_scene(spec, sets, {"dt": dt, "time": horizon, "integrator": integrator})
        scene = dataclasses.replace(scene, outputs=dataclasses.replace(scene.outputs, dump_every=scene.run.steps))
        run_dir = stage / "runs" / tag
        return run_dir, run_scene(scene, run_dir, engine, progress=progress, fixed=("integrator",))

    with staged(out_dir) as stage:
        (stage / "runs").mkdir()
        converged = {}
        for engine in engines:
            integ, div = CONVERGED[engine]
            dtc = dts[0] / div
            converged[engine] = (one(engine, integ, dtc, f"converged-{engine}-{integ}-dt{dtc:g}")[0], integ, dtc)
        for engine, integrator in pairs:
            for dt in dts:
                run_dir, s = one(engine, integrator, dt, f"{engine}-{integrator}-dt{dt:g}")
                traj = None
                if s["status"] == "ok":
                    rec, _ = compare_runs(run_dir, converged[engine][0])
                    traj = float(rec["series"]["position_difference"][-1])
                rows.append({"engine": engine, "integrator": integrator, "dt": dt, "steps": s["steps"],
                             "time": s["time"], "final_rel_error": s["energy"]["final_rel_error"],
                             "max_abs_rel_error": s["energy"]["max_abs_rel_error"], "trajectory_error": traj,
                             "wall_seconds": s["wall_seconds"], "force_evaluations": s["force_evaluations"],
                             "status": s["status"], "run_dir": str(Path("runs") / run_dir.name)})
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
            "study": "timestep", "scene": base.name, "time": horizon,
            "horizon_choice": ("given with --time" if time is not None else
                               "the scene builder's suggested horizon (inside the Lyapunov horizon)"
                               if suggested is not None else "the scene's own duration"),
            "error_measure": "max over the run of |E(t) - E(0)| / |E(0)| (max_abs_rel_error)",
            "trajectory_error_measure": "max over particles of |x - x_converged| at the horizon, minimum image; "
                                        "converged run: " + "; ".join(f"{e}: {c[1]} at dt = {c[2]:g}"
                                                                       for e, c in converged.items()),
            "roundoff_floor_per_step": ROUNDOFF_FLOOR, "rows": rows, "slopes": slopes, "fits": fits,
            "trajectory_slopes": tslopes,
            "pareto": {k: [rows[i] | {"index": i} for i in pareto_front(rows, k)]
                       for k in ("max_abs_rel_error", "trajectory_error")},
            "crossover": {k: crossover(rows, k) for k in ("max_abs_rel_error", "trajectory_error")},
        }
        study["advice"] = advice(rows, "max_abs_rel_error", "energy error") + \
            advice(rows, "trajectory_error", "trajectory error")
        write_json(stage / "study.json", study)
        groups = {f"{e}/{i}": ([r["dt"] for r in rows if (r["engine"], r["integrator"]) == (e, i)],
                               [r["max_abs_rel_error"] for r in rows if (r["engine"], r["integrator"]) == (e, i)])
                  for e, i in pairs}
        lines = {k: (v["slope"], v["intercept"]) for k, v in fits.items() if v}
        loglog_fit_figure(stage / "error_vs_dt.png", groups, "dt", "max |E(t)-E(0)|/|E(0)|", lines,
                          title=f"{base.name}: energy error against timestep (t = {horizon:g})")
        pareto_figure(stage / "error_vs_cost.png", rows, study["pareto"], study["crossover"],
                      title=f"{base.name}: accuracy against cost (t = {horizon:g})")
        (stage / "advice.txt").write_text("\n".join(study["advice"]) + "\n")
    return study
