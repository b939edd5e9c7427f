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

from pathlib import Path

import numpy as np

from ..engines import get_engine
from ..errors import EngineError, InputError
from ..monitor import energy_warning
from ..rundir import (THERMO_COLUMNS, drop_repeated_thermo_rows, energy_record, file_hashes, output_problems,
                      provenance, read_thermo, staged, versions, write_json)
from ..scene.loader import scene_to_toml
from ..scenes import get_builder
from ..trajio import last_frame


def prepare(scene, engine: str, fixed=()):
    """(the scene ``engine`` will run, notes on what its policy changed); refuses what it cannot run."""
    eng = get_engine(engine)
    scene, notes = eng.prepare(scene, frozenset(fixed))
    eng.check(scene)
    return scene, notes


def run_scene(scene, out_dir, engine: str, ranks: int = 1, progress: bool = True, fixed=(),
              analyses: bool = True) -> dict:
    """Run ``scene`` on ``engine`` into the new directory ``out_dir``; return the summary.

    ``fixed``: the run settings the user set explicitly (the engine's policy leaves them alone);
    ``analyses``: make the scene's run-directory analyses after a run that ended ok."""
    eng = get_engine(engine)
    if ranks != 1 and ranks > eng.max_ranks:
        raise InputError(f"--np applies to the lammps engine only; the {engine} engine runs on one core")
    scene, notes = prepare(scene, engine, fixed)
    with staged(out_dir) as stage:
        result = eng.run(scene, stage, ranks=ranks, progress=progress)
        extra = dict(result.extra)
        if notes:
            extra["notes"] = notes
        summary = finish_run(scene, stage, engine=engine, wall_seconds=result.wall_seconds,
                             force_evaluations=result.force_evaluations, status=result.status,
                             message=result.message, lammps_version=result.lammps_version, extra=extra,
                             analyses=analyses)
    if result.status == "error":
        raise EngineError(f"{result.message} (deck and log.lammps kept in {out_dir})")
    return summary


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
        "parameters": scene.parameters,
        "energy": energy_record(thermo),
        "wall_seconds": wall_seconds,
        "force_evaluations": int(force_evaluations),
        "status": status,
        "message": message,
        "versions": versions(lammps_version),
        "observables": observables,
        "outputs": {"thermo_every": scene.outputs.thermo_every, "dump_every": scene.outputs.dump_every},
    }
    if status == "ok":
        kin = scene.control("kinetic_control")
        warning = energy_warning(thermo, kin.until_step if kin is not None else 0)
        if warning:
            summary["warnings"] = [warning]
    masses = masses_by_type(scene.particles)
    if masses is not None:
        summary["masses_by_type"] = masses
    if engine == "lammps":
        summary["lammps_options"] = dict(vars(scene.lammps))
    if extra:
        summary.update(extra)
    summary["provenance"] = provenance({"scene.toml": stage / "scene.toml"})
    summary["files"] = file_hashes(stage)  # what `twoview check` verifies
    write_json(stage / "summary.json", summary)
    return summary
