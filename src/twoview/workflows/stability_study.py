"""Stability study: the largest stable dt for each engine/integrator pair, by bracketing and bisection.

Each trial runs ``steps`` steps (a fixed number, so that a slow instability
has the same number of steps to show itself at every dt) and counts as
stable when it ends with status "ok": no non-finite value, no energy jump
beyond the watch bound (100% of the energy scale), no atoms or bond partners
lost by LAMMPS.  From the scene's dt the step is doubled until a trial fails
(or halved until one succeeds), then the bracket is bisected; at most
``max_runs`` trials per pair.  Where linear theory applies (the chain), the
builder's ``stability_theory(params, integrator)`` hook gives the expected limit.

The pairs are independent (``--jobs`` bisects them side by side); the study holds no timings.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from ..errors import InputError
from ..plotting import stability_figure
from ..rundir import staged, write_json
from ..scenes import get_builder, load_scene
from .fanout import run_tasks
from .run import run_scene
from .timestep_study import PAIRS


def _bisect(trial, dt0: float, max_runs: int, rel_tol: float):
    """(largest stable dt, smallest unstable dt) found with at most max_runs calls of trial(dt) -> bool."""
    lo = hi = None
    dt, runs = dt0, 0
    while runs < max_runs:
        ok = trial(dt)
        runs += 1
        if ok:
            lo = dt
            if hi is not None:
                break
            dt *= 2.0
        else:
            hi = dt
            if lo is not None:
                break
            dt *= 0.5
    while runs < max_runs and lo is not None and hi is not None and (hi - lo) > rel_tol * lo:
        mid = 0.5 * (lo + hi)
        if trial(mid):
            lo = mid
        else:
            hi = mid
        runs += 1
    return lo, hi, runs


def bisect_pair(spec: str, sets, engine: str, integrator: str, steps: int, dt0: float, max_runs: int,
                rel_tol: float, runs_dir, progress: bool = True) -> tuple:
    """(largest stable dt, smallest unstable dt, runs, trials) of one engine/integrator pair; the trials' run
    directories go into ``runs_dir``."""
    trials = []

    def trial(dt):
        scene = load_scene(spec, sets, {"dt": dt, "steps": steps, "integrator": integrator})
        scene = dataclasses.replace(scene, outputs=dataclasses.replace(
            scene.outputs, dump_every=steps, thermo_every=max(1, steps // 200)))
        run_dir = Path(runs_dir) / f"{engine}-{integrator}-dt{dt:.8g}"
        s = run_scene(scene, run_dir, engine, progress=False, fixed=("integrator",), analyses=False)
        trials.append({"engine": engine, "integrator": integrator, "dt": dt, "status": s["status"],
                       "steps_completed": s["steps_completed"],
                       "max_abs_rel_error": s["energy"]["max_abs_rel_error"], "message": s["message"]})
        if progress:
            print(f"stability {engine}/{integrator}: dt = {dt:.8g} {s['status']}", flush=True)
        return s["status"] == "ok"

    lo, hi, runs = _bisect(trial, dt0, max_runs, rel_tol)
    return lo, hi, runs, trials


def run_stability_study(spec: str, sets, out_dir, steps: int | None = None, pairs=PAIRS, max_runs: int = 24,
                        rel_tol: float = 1e-4, progress: bool = True, jobs: int = 1) -> dict:
    """``jobs``: pairs bisected at a time (a local process pool above 1); the numbers do not depend on it."""
    base = load_scene(spec, sets)
    builder = get_builder(base.builder)
    steps = int(steps or builder.stability_steps)
    if max_runs < 2:
        raise InputError("--runs must be at least 2")
    rows, trials = [], []
    with staged(out_dir) as stage:
        (stage / "runs").mkdir()
        tasks = [(spec, list(sets), engine, integrator, steps, base.run.dt, max_runs, rel_tol, str(stage / "runs"),
                  progress) for engine, integrator in pairs]
        found = run_tasks(bisect_pair, tasks, jobs, progress and jobs > 1, f"stability study {base.name}",
                          lambda t, r: f"{t[2]}/{t[3]}: largest stable dt {r[0]} ({r[2]} runs)")
        for (engine, integrator), (lo, hi, runs, pair_trials) in zip(pairs, found):
            trials += pair_trials
            theory = builder.stability_theory(base.parameters, integrator)
            rows.append({"engine": engine, "integrator": integrator, "max_stable_dt": lo, "first_unstable_dt": hi,
                         "theory_dt": theory, "runs": runs,
                         "relative_difference_from_theory": (None if theory is None or lo is None
                                                             else (lo - theory) / theory)})
        study = {"study": "stability", "scene": base.name, "steps_per_trial": steps,
                 "criterion": "status ok after the fixed number of steps: finite, energy within 100% of its "
                              "scale, no atoms lost", "rel_tol": rel_tol, "rows": rows, "trials": trials}
        write_json(stage / "study.json", study)
        stability_figure(stage / "stability.png", rows, trials, title=f"{base.name}: largest stable dt "
                                                                      f"({steps} steps a trial)")
    return study
