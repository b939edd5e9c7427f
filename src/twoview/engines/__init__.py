"""Engines turn a scene into a run directory: ``lammps`` and ``reference``."""

from __future__ import annotations

from ..errors import InputError

ENGINES = ("lammps", "reference")


def run_scene(scene, out_dir, engine: str, np_ranks: int = 1, progress: bool = True) -> dict:
    """Run ``scene`` on ``engine`` into the new directory ``out_dir``; return the summary."""
    if engine == "reference":
        from .reference.engine import run
        if np_ranks != 1:
            raise InputError("--np applies to the lammps engine only; the reference engine runs on one core")
        return run(scene, out_dir, progress=progress)
    if engine == "lammps":
        from .lammps.engine import run
        return run(scene, out_dir, np_ranks=np_ranks, progress=progress)
    raise InputError(f"unknown engine {engine!r}; accepted: {', '.join(ENGINES)}")
