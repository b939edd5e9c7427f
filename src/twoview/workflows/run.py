"""Run a scene on an engine into a new run directory, and finish a run directory with its summary.

The one path every run takes (``twoview run``, the studies, validation):

1. the engine's policy: :meth:`Engine.prepare` (stated in summary.json's ``notes``) and its capability check;
2. the engine runs in a staging folder beside the output (twoview.rundir.staged);
3. the scene's observables (a pure function of the final frame and thermo) and its run-directory
   analyses (e.g. the column's voids and front) for a run that ended ok;
4. summary.json and scene.toml; the folder is moved into place.  A failed engine keeps its files (LAMMPS's
   deck and log) with status "error", and the error is raised after the folder is in place.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .. import checkpoint_record
from ..checkpoint_record import sha256_prefix
from ..engines import get_engine
from ..errors import EngineError, InputError, PolicyWarning, ReadError, warn
from ..monitor import energy_warning
from ..rundir import (RESUME_FILES, THERMO_COLUMNS, drop_repeated_thermo_rows, energy_record, file_hashes,
                      output_problems, provenance, read_thermo, resumable_stages, staged, versions, write_json)
from ..scene.loader import scene_to_toml
from ..scenes import get_builder, load_scene
from ..trajio import last_frame


def prepare(scene, engine: str, fixed=()):
    """(the scene ``engine`` will run, notes on what its policy changed); refuses what it cannot run.  Each note
    is also a :class:`~twoview.errors.PolicyWarning` (the CLI prints it as a ``twoview: note:`` line)."""
    eng = get_engine(engine)
    scene, notes = eng.prepare(scene, frozenset(fixed))
    eng.check(scene)
    for note in notes:
        warn(note, PolicyWarning)
    return scene, notes


def run_scene(scene, out_dir, engine: str, ranks: int = 1, progress: bool = True, fixed=(),
              analyses: bool = True, checkpoint_every: int = 0) -> dict:
    """Run ``scene`` on ``engine`` into the new directory ``out_dir``; return the summary.

    ``fixed``: the run settings the user set explicitly (the engine's policy leaves them alone);
    ``analyses``: make the scene's run-directory analyses after a run that ended ok;
    ``checkpoint_every``: steps between checkpoints (0: none); a run stopped by Ctrl-C, SIGTERM or SIGKILL
    then continues with :func:`resume_run` (``twoview resume``)."""
    eng = get_engine(engine)
    if ranks != 1 and ranks > eng.max_ranks:
        raise InputError(f"--np applies to the lammps engine only; the {engine} engine runs on one core")
    scene, notes = prepare(scene, engine, fixed)
    problem = eng.checkpoint_problem(scene, ranks) if checkpoint_every else None
    if problem:
        raise InputError(f"--checkpoint-every: {problem}")
    with staged(out_dir, resumable=bool(checkpoint_every)) as stage:
        if checkpoint_every:
            (stage / "scene.toml").write_text(scene_to_toml(scene))
            write_json(stage / "resume.json", {"engine": engine, "ranks": ranks, "notes": notes,
                                               "analyses": analyses, "checkpoint_every": checkpoint_every,
                                               "scene_sha256": sha256_prefix(stage / "scene.toml")})
        kwargs = {"checkpoint_every": checkpoint_every} if checkpoint_every else {}
        result = eng.run(scene, stage, ranks=ranks, progress=progress, **kwargs)
        summary = _finish(scene, stage, engine, result, notes, analyses,
                          {"checkpoint_every": checkpoint_every} if checkpoint_every else {})
    if result.status == "error":
        raise EngineError(f"{result.message} (deck and log.lammps kept in {out_dir})")
    return summary


def _finish(scene, stage, engine, result, notes, analyses, more) -> dict:
    extra = dict(result.extra) | more
    if notes:
        extra["notes"] = notes
    return finish_run(scene, stage, engine=engine, wall_seconds=result.wall_seconds,
                      force_evaluations=result.force_evaluations, status=result.status, message=result.message,
                      lammps_version=result.lammps_version, extra=extra, analyses=analyses)


def resume_run(out_dir, progress: bool = True) -> dict:
    """Continue a run to ``out_dir`` that was stopped (Ctrl-C, SIGTERM, SIGKILL) after it wrote a checkpoint;
    return its summary.  The resumed run's outputs equal those of the uninterrupted run (reference engine:
    bit for bit).

    Nothing is changed before the stopped run is verified (:func:`verify_stopped_run`): a stage that fails a
    check is refused (ReadError, exit 2) and left as it is; a resume that fails later keeps the stage too (its
    checkpoint still continues the run)."""
    stages = resumable_stages(out_dir)
    if not stages:
        raise InputError(f"there is no stopped run to {str(out_dir)!r} to continue (only runs started with "
                         "--checkpoint-every can be resumed)")
    old = stages[-1]
    scene, req, record = verify_stopped_run(old)
    engine, every = req["engine"], req["checkpoint_every"]
    eng = get_engine(engine)
    start = record["step"] if record is not None else None
    with staged(out_dir, resumable=True, adopt=old) as stage:
        if record is not None and record["pending"]:  # the run was stopped between its checkpoint's two renames
            checkpoint_record.commit(stage)
        result = eng.run(scene, stage, ranks=req["ranks"], progress=progress, checkpoint_every=every,
                         resume=record is not None)
        summary = _finish(scene, stage, engine, result, req.get("notes") or [], bool(req.get("analyses", True)),
                          {"checkpoint_every": every, "resumed_from_step": start or 0})
    return summary


def verify_stopped_run(stage: Path):
    """(scene, resume.json's request, the checkpoint's record or None) of a stopped run's staging folder, once
    resume.json is well formed, scene.toml is the one the run started with, and the checkpoint (if any) passes
    twoview.checkpoint_record.verify and the engine's own check of its data.  Reads only."""
    where = stage / "resume.json"
    try:
        req = json.loads(where.read_text())
    except (OSError, ValueError, UnicodeDecodeError) as err:
        raise ReadError(f"{where} cannot be read: {err}") from None
    if not isinstance(req, dict):
        raise ReadError(f"{where} is not a resume request (a JSON object)")
    whole = lambda v: isinstance(v, int) and not isinstance(v, bool)  # noqa: E731
    if req.get("engine") not in ("lammps", "reference"):
        raise ReadError(f"{where}: engine = {req.get('engine')!r} is not one of lammps, reference")
    if not (whole(req.get("checkpoint_every")) and req["checkpoint_every"] > 0):
        raise ReadError(f"{where}: checkpoint_every = {req.get('checkpoint_every')!r} is not a positive whole number")
    req.setdefault("ranks", 1)
    if not (whole(req["ranks"]) and req["ranks"] >= 1):
        raise ReadError(f"{where}: ranks = {req['ranks']!r} is not a positive whole number")
    if not (stage / "scene.toml").is_file():
        raise ReadError(f"{stage} lacks scene.toml: the stopped run cannot be continued")
    if req.get("scene_sha256") is not None and sha256_prefix(stage / "scene.toml") != req["scene_sha256"]:
        raise ReadError(f"{stage / 'scene.toml'} was changed after the run started: the stopped run cannot be "
                        "continued with it")
    scene = load_scene(str(stage / "scene.toml"))
    record = checkpoint_record.verify(stage, engine=req["engine"], steps=scene.run.steps,
                                      every=req["checkpoint_every"])
    if record is None and req.get("scene_sha256") is None:
        raise ReadError(f"{where} does not record the scene the run started with")
    problem = None
    if record is not None and req["engine"] == "reference":
        from ..engines.reference.checkpoint import consistency_problem
        problem = consistency_problem(stage, scene, record["step"])
    elif record is not None:
        from ..engines.lammps.execute import restart_problem
        problem = restart_problem(stage, record["file"], scene.particles.n)
    if problem:
        raise ReadError(f"the checkpoint in {stage} cannot continue the run: {problem}")
    return scene, req, record

def masses_by_type(particles) -> dict | None:
    """{type: mass} when every type has one mass (read back by analysis.frames.run_masses), else None."""
    out = {}
    for t in np.unique(particles.types):
        m = particles.masses[particles.types == t]
        if np.ptp(m) != 0:
            return None
        out[str(int(t))] = float(m[0])
    return out


def finish_run(scene, stage: Path, *, engine: str, wall_seconds, force_evaluations: int, status: str, message: str,
               lammps_version: str | None = None, extra: dict | None = None, analyses: bool = True) -> dict:
    """Write summary.json and scene.toml into ``stage`` and return the summary."""
    stage = Path(stage)
    (stage / "scene.toml").write_text(scene_to_toml(scene))
    if (stage / "thermo.csv").is_file():
        drop_repeated_thermo_rows(stage)
        thermo = read_thermo(stage, whole_rows=True)
    else:  # the engine failed before writing any output
        thermo = {c: np.zeros(0) for c in THERMO_COLUMNS}
    steps_done = int(thermo["step"][-1]) if len(thermo["step"]) else 0
    if status == "ok":  # ok means every step ran and every output is complete
        problems = output_problems(stage, scene.run.steps, scene.outputs.thermo_every, scene.outputs.dump_every,
                                   lammps_log=engine == "lammps")
        if problems:
            status = "interrupted" if steps_done < scene.run.steps else "error"
            message = "; ".join(problems)
    observables: dict = {}
    if status == "ok":
        builder = get_builder(scene.builder)
        observables = dict(builder.observables(scene, last_frame(stage / "traj.dump"), thermo))
        if analyses:
            for step in builder.analyses():
                observables.update(step.measure(scene, stage))
    summary = {
        "scene": scene.name,
        "title": scene.title,
        "engine": engine,
        "integrator": scene.run.integrator,
        "dt": scene.run.dt,
        "steps": scene.run.steps,
        "steps_completed": steps_done,
        "time": scene.run.time,
        "n_particles": scene.particles.n,
        "dimension": scene.dimension,
        "parameters": {**scene.parameters, **get_builder(scene.builder).derived_parameters(scene.parameters)},
        "energy": energy_record(thermo),
        "wall_seconds": wall_seconds,
        "force_evaluations": int(force_evaluations),
        "status": status,
        "message": message,
        "versions": versions(lammps_version),
        "observables": observables,
        "outputs": {"thermo_every": scene.outputs.thermo_every, "dump_every": scene.outputs.dump_every},
    }
    extra = dict(extra or {})
    warnings = list(extra.pop("warnings", []))  # what the engine knows about its own representation
    if status == "ok":
        kin = scene.control("kinetic_control")
        warning = energy_warning(thermo, kin.until_step if kin is not None else 0)
        if warning:
            warnings.insert(0, warning)
    kin = scene.control("kinetic_control")
    if kin is not None and len(thermo["step"]) and thermo["step"][-1] > kin.until_step:
        # the energy record of the conservative part: from the end of the control on (before it, E changes by
        # the work of the control)
        after = thermo["step"] >= kin.until_step
        summary["energy_after_control"] = {"from_step": int(kin.until_step),
                                           **energy_record({k: v[after] for k, v in thermo.items()})}
    if warnings:
        summary["warnings"] = warnings
    masses = masses_by_type(scene.particles)
    if masses is not None:
        summary["masses_by_type"] = masses
    if engine == "lammps":
        summary["lammps_options"] = dict(vars(scene.lammps))
    if extra:
        summary.update(extra)
    summary["provenance"] = provenance({"scene.toml": stage / "scene.toml"})
    summary["files"] = file_hashes(stage, skip=("summary.json", *RESUME_FILES))  # what `twoview check` verifies
    write_json(stage / "summary.json", summary)
    return summary
