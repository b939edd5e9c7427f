"""``twoview collect DIR``: complete a deck that was run outside twoview (bare ``lmp`` or mpiexec)."""

from __future__ import annotations

import re
from pathlib import Path

from ..engines.lammps.engine import scan_thermo
from ..errors import InputError
from ..scenes import load_scene
from .run import finish_run


def _wall_seconds(log: Path) -> float | None:
    if not log.is_file():
        return None
    m = re.search(r"Total wall time: (\d+):(\d+):(\d+)", log.read_text(errors="replace"))
    return None if m is None else 3600.0 * int(m[1]) + 60.0 * int(m[2]) + int(m[3])


def collect(run_dir) -> dict:
    run_dir = Path(run_dir)
    for need in ("scene.toml", "in.lmp", "thermo.csv", "traj.dump"):
        if not (run_dir / need).is_file():
            raise InputError(f"{str(run_dir)!r} lacks {need}: expected a folder written by `twoview deck` "
                             "and run there with `lmp -in in.lmp`")
    if (run_dir / "summary.json").exists():
        raise InputError(f"{str(run_dir)!r} already has a summary.json")
    scene = load_scene(str(run_dir / "scene.toml"))
    status, message = scan_thermo(run_dir, scene.run.dt)
    return finish_run(scene, run_dir, engine="lammps", wall_seconds=_wall_seconds(run_dir / "log.lammps"),
                      force_evaluations=scene.run.steps + 1, status=status, message=message,
                      extra={"ranks": None, "threads": scene.lammps.threads,
                             "collected": "run outside twoview; wall_seconds from log.lammps "
                             "(whole seconds)"})
