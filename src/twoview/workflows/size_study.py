"""Size study: the same scene at several particle numbers (Hoover 2007, Fig. 7: entropy against time per N).

Each size runs with the scene's own defaults (its duration scales with the box,
two sound-traversal times for the free expansion) into ``runs/n<N>/``, with
about ``frames`` trajectory frames.  Entropy curves are drawn against
t / t_traversal so that the sizes share one axis.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from ..analysis.entropy import entropy_series
from ..analysis.partition import energy_partition
from ..errors import InputError
from ..plotting import sizes_entropy_figure
from ..rundir import staged, write_json
from ..scenes import load_scene
from .fanout import run_tasks
from .run import prepare, run_scene

DEFAULT_SIZES = (1024, 2304, 4096, 9216, 16384)


def run_size_study(spec: str, sets, sizes, out_dir, engine: str = "lammps", integrator: str | None = None,
                   frames: int = 40, progress: bool = True, jobs: int = 1) -> dict:
    """``jobs``: sizes run at a time (a local process pool above 1); the numbers but the timings
    (``wall_seconds``, ``atom_steps_per_second``) do not depend on it."""
    sizes = sorted(set(int(n) for n in sizes))
    if not sizes:
        raise InputError("--n needs a list of particle numbers, e.g. --n 1024,4096,16384")
    base = load_scene(spec, sets)
    if "n" not in base.parameters:
        raise InputError(f"scene {base.name} has no parameter n; the size study needs one")
    fixed = ("integrator",) if integrator is not None else ()
    scenes = [prepare(load_scene(spec, [*sets, f"n={n}"], {"integrator": integrator}), engine, fixed)[0]
              for n in sizes]  # validate all first
    with staged(out_dir) as stage:
        (stage / "runs").mkdir()
        tasks = [(n, scene, engine, fixed, frames, str(stage / "runs"), progress and jobs == 1)
                 for n, scene in zip(sizes, scenes)]
        done = run_tasks(size_point, tasks, jobs, progress, f"size study {base.name}",
                         lambda t, r: f"n = {t[0]}: {r[0]['status']} in {r[0]['wall_seconds']:.3g} s")
        rows = [row for row, _ in done]
        curves = {n: curve for n, (_, curve) in zip(sizes, done)}
        study = {"study": "sizes", "scene": base.name, "engine": engine, "rows": rows, "curves": curves}
        write_json(stage / "study.json", study)
        sizes_entropy_figure(stage / "fig7.png", curves, title=f"{base.name}: entropy increase against time, "
                                                             f"{engine}/{scenes[0].run.integrator}")
    return study


def size_point(n: int, scene, engine: str, fixed, frames: int, runs_dir, progress: bool = True) -> tuple:
    """(row, entropy curves) of the scene at size ``n``, run into ``runs_dir/n<N>``."""
    every = max(1, scene.run.steps // frames)
    scene = dataclasses.replace(scene, outputs=dataclasses.replace(scene.outputs, dump_every=every))
    run_dir = Path(runs_dir) / f"n{n}"
    s = run_scene(scene, run_dir, engine, progress=progress, fixed=fixed)
    part = energy_partition(run_dir)
    h = scene.parameters.get("h", 3.0)
    ent = entropy_series(run_dir, h)
    t_s = s["observables"].get("sound_traversal_time") or scene.run.time
    curve = {"t_over_traversal": (ent["time"] / t_s).tolist(),
             **{k: (ent[k] - ent[k][0]).tolist() for k in ("particle", "cell", "total_ke")}}
    row = {"n": n, "engine": engine, "integrator": scene.run.integrator, "dt": scene.run.dt,
           "steps": scene.run.steps, "time": scene.run.time, "sound_traversal_time": t_s,
           "wall_seconds": s["wall_seconds"], "atom_steps_per_second": n * scene.run.steps / s["wall_seconds"],
           "energy_max_abs_rel_error": s["energy"]["max_abs_rel_error"],
           "ke_per_particle_plateau": part["plateau"]["ke_per_particle"],
           "pe_per_particle_plateau": part["plateau"]["pe_per_particle"],
           "entropy_increase_final": {k: curve[k][-1] for k in ("particle", "cell", "total_ke")},
           "status": s["status"], "run_dir": f"runs/n{n}"}
    return row, curve
