"""A timestep study as a Slurm job array: ``twoview study timestep ... --slurm -o DIR`` writes the plan, the
array script and an empty folder for the runs; task i runs point i (``twoview study run-point DIR i``), and
``twoview study collect DIR`` assembles study.json and the figures from the finished points exactly as the
direct study does (the same plan, the same runs, the same assembly).

DIR holds ``study-plan.json`` (the plan of :func:`twoview.workflows.timestep_study.plan_study`, with the scene
as a built-in name or a copy of the scene file under ``source/``), ``study.slurm``, ``runs/`` (one run
directory per point, written by its task) and ``logs/`` (Slurm's output of each task).
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
from pathlib import Path

from ..errors import InputError, ReadError
from ..rundir import staged, write_json
from ..scene.loader import read_scene_file
from .check import check_run
from .slurm import SlurmRequest, array_script, job_folder, job_name
from .timestep_study import CONVERGED, PAIRS, assemble, plan_study, run_point

PLAN = "study-plan.json"
SCRIPT = "study.slurm"
FINISHED = ("ok", "unstable")  # a point that ran to its end; "unstable" is a measured result of a large dt
_TAG = re.compile(r"[A-Za-z0-9_+-][A-Za-z0-9_.+-]{0,99}", re.ASCII)  # a plain folder name under runs/


def write_study_array(spec: str, sets, dts, out_dir, req: SlurmRequest, time: float | None = None,
                      pairs=PAIRS) -> dict:
    """Write DIR (new) with the plan, ``study.slurm`` (``--array=0-(K-1)``), ``runs/`` and ``logs/``; return
    the plan."""
    folder = job_folder(out_dir)  # checked before anything is written
    plan = plan_study(spec, sets, dts, time, pairs)
    _, _, path = read_scene_file(spec)
    builtin = not (spec.endswith(".toml") or Path(spec).is_file())
    with staged(out_dir) as stage:
        for sub in ("runs", "logs"):
            (stage / sub).mkdir()
        if not builtin:  # the scene file as it is now; its name is the scene's default name
            (stage / "source").mkdir()
            shutil.copyfile(path, stage / "source" / path.name)
            plan["spec"] = f"source/{path.name}"
        plan["spec_is_file"] = not builtin
        write_json(stage / PLAN, plan)
        name = job_name(plan["scene"], Path(folder).name)
        (stage / SCRIPT).write_text(array_script(name, req, folder, len(plan["points"]), PLAN,
                                                 [p["tag"] for p in plan["points"]]))
        (stage / SCRIPT).chmod(0o755)
    return plan


def read_plan(study_dir) -> dict:
    """The study's plan, checked: a plan that was edited into something this study could not have written (a
    tag that is a path, an unknown engine, a dt that is not a positive number, ...) is a ReadError."""
    study_dir = Path(study_dir)
    try:
        plan = json.loads((study_dir / PLAN).read_text())
    except FileNotFoundError:
        raise InputError(f"{str(study_dir)!r} holds no {PLAN}: expected a folder written by "
                         "`twoview study timestep ... --slurm`") from None
    except (OSError, ValueError) as err:
        raise ReadError(f"{study_dir / PLAN} cannot be read: {err}") from None
    problem = _plan_problem(plan)
    if problem:
        raise ReadError(f"{study_dir / PLAN} is not a plan this study could have written: {problem}")
    return plan


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _plan_problem(plan) -> str | None:
    if not isinstance(plan, dict) or plan.get("study") != "timestep":
        return "not a timestep study plan"
    if not isinstance(plan.get("scene"), str) or not isinstance(plan.get("spec"), str):
        return "its scene or spec is not a name"
    if not isinstance(plan.get("sets"), list) or not all(isinstance(s, str) for s in plan["sets"]):
        return "its sets are not a list of KEY=VALUE texts"
    if not _number(plan.get("time")) or plan["time"] <= 0:
        return f"its time {plan.get('time')!r} is not a positive number"
    if plan.get("spec_is_file"):
        spec = Path(plan["spec"])
        if spec.is_absolute() or len(spec.parts) != 2 or spec.parts[0] != "source" or not _TAG.fullmatch(spec.name):
            return f"its scene file {plan['spec']!r} is not a file under source/"
    points = plan.get("points")
    if not isinstance(points, list) or not points:
        return "it has no list of points"
    tags = set()
    for k, p in enumerate(points):
        if not isinstance(p, dict) or p.get("index") != k:
            return f"point {k} is not the plan's point {k}"
        tag = p.get("tag")
        if not isinstance(tag, str) or not _TAG.fullmatch(tag) or tag in tags:
            return (f"point {k}'s tag {tag!r} is not a plain folder name (letters, digits and _ . + -, not "
                    "starting with '.') of its own")
        tags.add(tag)
        if p.get("engine") not in CONVERGED or not isinstance(p.get("integrator"), str):
            return f"point {k}'s engine {p.get('engine')!r} is not one of {', '.join(sorted(CONVERGED))}"
        if not _number(p.get("dt")) or p["dt"] <= 0:
            return f"point {k}'s dt {p.get('dt')!r} is not a positive number"
        if not isinstance(p.get("converged"), bool):
            return f"point {k}'s converged {p.get('converged')!r} is not true or false"
    return None


def _spec(study_dir: Path, plan: dict) -> str:
    return str(study_dir / plan["spec"]) if plan.get("spec_is_file") else plan["spec"]


def point_problem(plan: dict, p: dict, s) -> str | None:
    """Why the summary ``s`` of point ``p`` is not the run the plan asked for (None: it is): a summary that is
    not a record of this point (another engine, scene, integrator or dt; a run of another length) is refused,
    whatever its status says."""
    if not isinstance(s, dict):
        return f"its summary.json is a JSON {type(s).__name__}, not a run's summary"
    for key, want in (("engine", p["engine"]), ("scene", plan["scene"]), ("integrator", p["integrator"])):
        if s.get(key) != want:
            return f"its summary says {key} {s.get(key)!r}, the plan {want!r}"
    if not _number(s.get("dt")) or s["dt"] != p["dt"]:
        return f"its summary says dt {s.get('dt')!r}, the plan {p['dt']!r}"
    steps = round(plan["time"] / p["dt"])
    if not isinstance(s.get("steps"), int) or isinstance(s["steps"], bool) or s["steps"] != steps:
        return f"its summary says {s.get('steps')!r} steps, the plan's time {plan['time']:g} is {steps}"
    if not isinstance(s.get("status"), str):
        return f"its status {s.get('status')!r} is not a status"
    energy = s.get("energy")
    if not isinstance(energy, dict):
        return "its summary has no energy record"
    for key in ("final_rel_error", "max_abs_rel_error"):
        if energy.get(key) is not None and not isinstance(energy.get(key), (int, float)):
            return f"its energy {key} {energy.get(key)!r} is not a number"
    for key in ("wall_seconds", "force_evaluations"):
        if not _number(s.get(key)) or s[key] < 0:
            return f"its {key} {s.get(key)!r} is not a number of at least 0"
    return None


def point_state(study_dir, plan: dict, p: dict) -> tuple[dict | None, str | None]:
    """(summary, None) for a point that ran as planned and whose files verify; (None, None) for a point not
    run; (None, why) for a point that failed, or whose run directory is not what the plan asked for."""
    run_dir = Path(study_dir) / "runs" / p["tag"]
    path = run_dir / "summary.json"
    try:
        s = json.loads(path.read_text())
    except FileNotFoundError:
        return None, None
    except (OSError, ValueError) as err:
        return None, f"unreadable summary.json: {err}"
    problem = point_problem(plan, p, s)
    if problem:
        return None, problem
    if s["status"] not in FINISHED:
        return None, f"status {s['status']}"
    try:
        problems = check_run(run_dir)[1]
    except (InputError, ReadError) as err:
        problems = [str(err)]
    if problems:
        return None, f"its files do not verify ({problems[0]})"
    return s, None


def run_study_point(study_dir, index: int, progress: bool = True) -> tuple[dict, dict]:
    """Run point ``index`` of the study in ``study_dir`` into runs/<tag>; return (point, summary).  A point that
    ran as planned is kept (InputError); one that failed is run again in place of the failed run."""
    study_dir = Path(study_dir)
    plan = read_plan(study_dir)
    n = len(plan["points"])
    if not 0 <= index < n:
        raise InputError(f"point {index} is not in this study: it has points 0 to {n - 1}")
    point = plan["points"][index]
    runs = study_dir / "runs"
    run_dir = runs / point["tag"]
    if run_dir.is_symlink() or (run_dir.exists() and run_dir.resolve().parent != runs.resolve()):
        raise InputError(f"{str(run_dir)!r} is not a folder of this study's runs/; remove it first")
    done, why = point_state(study_dir, plan, point)
    if done is not None:
        raise InputError(f"point {index} ({point['tag']}) ran already (status {done['status']}): its run "
                         f"directory {str(run_dir)!r} is kept")
    if why is not None and run_dir.is_dir():
        print(f"twoview: point {index} ({point['tag']}) failed before ({why}): running it again in place of "
              "that run", flush=True)
        shutil.rmtree(run_dir)
    summary = run_point(_spec(study_dir, plan), plan["sets"], plan["time"], point, runs, progress)
    return point, summary


def index_ranges(indices) -> str:
    """Slurm's --array list of sorted task indices: [0, 1, 2, 5] -> "0-2,5"."""
    out, start = [], None
    for k, i in enumerate(indices):
        if start is None:
            start = i
        if k + 1 == len(indices) or indices[k + 1] != i + 1:
            out.append(f"{start}" if start == i else f"{start}-{i}")
            start = None
    return ",".join(out)


def point_states(study_dir, plan: dict) -> tuple[list, list, list]:
    """(summaries or None, the missing points, the failed points as (point, why)), in the plan's order."""
    summaries, missing, failed = [], [], []
    for p in plan["points"]:
        s, why = point_state(study_dir, plan, p)
        if s is None:
            (missing.append(p) if why is None else failed.append((p, why)))
        summaries.append(s)
    return summaries, missing, failed


def collect_study(study_dir) -> dict:
    """study.json, figures and advice.txt in ``study_dir`` from its finished points; InputError naming the
    points that are missing or failed (nothing is written then)."""
    study_dir = Path(study_dir)
    plan = read_plan(study_dir)
    if (study_dir / "study.json").exists():
        raise InputError(f"{str(study_dir)!r} already holds study.json")
    summaries, missing, failed = point_states(study_dir, plan)
    if missing or failed:
        parts = [f"{p['index']} ({p['tag']}) missing" for p in missing]
        parts += [f"{p['index']} ({p['tag']}) failed: {why}" for p, why in failed]
        again = index_ranges(sorted(p["index"] for p in missing + [f[0] for f in failed]))
        raise InputError(f"{len(parts)} of {len(plan['points'])} study points are not finished: "
                         + "; ".join(parts) + f"; run them again with: sbatch --array={again} --chdir={study_dir} "
                         f"{study_dir / SCRIPT}")
    tmp = study_dir / f".collect-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    try:
        study = assemble(plan, summaries, study_dir, tmp)
        names = sorted(p.name for p in tmp.iterdir())
        for name in [n for n in names if n != "study.json"] + ["study.json"]:  # study.json last: it says done
            os.replace(tmp / name, study_dir / name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return study
