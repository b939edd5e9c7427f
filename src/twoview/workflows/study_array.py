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
import os
import shutil
from pathlib import Path

from ..errors import InputError, ReadError
from ..rundir import staged, write_json
from ..scene.loader import read_scene_file
from .slurm import SlurmRequest, array_script
from .timestep_study import PAIRS, assemble, plan_study, run_point

PLAN = "study-plan.json"
SCRIPT = "study.slurm"
FINISHED = ("ok", "unstable")  # a point that ran to its end; "unstable" is a measured result of a large dt


def write_study_array(spec: str, sets, dts, out_dir, req: SlurmRequest, time: float | None = None,
                      pairs=PAIRS) -> dict:
    """Write DIR (new) with the plan, ``study.slurm`` (``--array=0-(K-1)``), ``runs/`` and ``logs/``; return
    the plan."""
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
        (stage / SCRIPT).write_text(array_script(plan["scene"], req, len(plan["points"]), PLAN))
        (stage / SCRIPT).chmod(0o755)
    return plan


def read_plan(study_dir) -> dict:
    study_dir = Path(study_dir)
    try:
        plan = json.loads((study_dir / PLAN).read_text())
        if plan.get("study") != "timestep" or not isinstance(plan.get("points"), list):
            raise ValueError("not a timestep study plan")
    except FileNotFoundError:
        raise InputError(f"{str(study_dir)!r} holds no {PLAN}: expected a folder written by "
                         "`twoview study timestep ... --slurm`") from None
    except (OSError, ValueError) as err:
        raise ReadError(f"{study_dir / PLAN} cannot be read: {err}") from None
    return plan


def _spec(study_dir: Path, plan: dict) -> str:
    return str(study_dir / plan["spec"]) if plan.get("spec_is_file") else plan["spec"]


def run_study_point(study_dir, index: int, progress: bool = True) -> tuple[dict, dict]:
    """Run point ``index`` of the study in ``study_dir`` into runs/<tag>; return (point, summary)."""
    study_dir = Path(study_dir)
    plan = read_plan(study_dir)
    n = len(plan["points"])
    if not 0 <= index < n:
        raise InputError(f"point {index} is not in this study: it has points 0 to {n - 1}")
    point = plan["points"][index]
    summary = run_point(_spec(study_dir, plan), plan["sets"], plan["time"], point, study_dir / "runs", progress)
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
    """(summaries or None, the missing points, the failed points as (point, status)), in the plan's order."""
    summaries, missing, failed = [], [], []
    for p in plan["points"]:
        path = Path(study_dir) / "runs" / p["tag"] / "summary.json"
        try:
            s = json.loads(path.read_text())
        except FileNotFoundError:
            missing.append(p)
            summaries.append(None)
            continue
        except (OSError, ValueError) as err:
            failed.append((p, f"unreadable summary.json: {err}"))
            summaries.append(None)
            continue
        if s.get("status") not in FINISHED:
            failed.append((p, f"status {s.get('status')}"))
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
                         + "; ".join(parts) + f"; run them again with: sbatch --array={again} {SCRIPT}")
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
