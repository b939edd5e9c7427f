"""What every engine does at the end of a run: the summary and the resolved scene."""

from __future__ import annotations

import inspect
from pathlib import Path

import numpy as np

from ..rundir import THERMO_COLUMNS, energy_record, read_thermo, versions, write_json
from ..scene.loader import scene_to_toml
from ..scenes import get_builder
from ..trajio import last_frame


def finish_run(scene, stage: Path, *, engine: str, wall_seconds: float, force_evaluations: int,
               status: str, message: str, lammps_version: str | None = None, extra: dict | None = None) -> dict:
    """Write summary.json and scene.toml into ``stage`` and return the summary."""
    (stage / "scene.toml").write_text(scene_to_toml(scene))
    if (stage / "thermo.csv").is_file() or status == "ok":
        thermo = read_thermo(stage)
    else:  # the engine failed before writing any output
        thermo = {c: np.zeros(0) for c in THERMO_COLUMNS}
    energy = energy_record(thermo)
    steps_done = int(thermo["step"][-1]) if len(thermo["step"]) else 0
    observables: dict = {}
    if status == "ok":
        frame = last_frame(stage / "traj.dump")
        builder = get_builder(scene.builder)
        if "run_dir" in inspect.signature(builder.observables).parameters:
            observables = builder.observables(scene, frame.x, frame.v, thermo, run_dir=stage)
        else:
            observables = builder.observables(scene, frame.x, frame.v, thermo)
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
        "energy": energy,
        "wall_seconds": wall_seconds,
        "force_evaluations": int(force_evaluations),
        "status": status,
        "message": message,
        "versions": versions(lammps_version),
        "observables": observables,
        "outputs": {"thermo_every": scene.outputs.thermo_every, "dump_every": scene.outputs.dump_every},
    }
    if extra:
        summary.update(extra)
    write_json(stage / "summary.json", summary)
    return summary


def frame_steps(steps: int, every: int) -> np.ndarray:
    """Steps at which output is written: 0, every, 2 every, ..., and always the last step."""
    out = list(range(0, steps + 1, every))
    if out[-1] != steps:
        out.append(steps)
    return np.array(out)
