"""Engines turn a scene into the files of a run directory: ``lammps`` and ``reference`` (protocol in .base)."""

from __future__ import annotations

from ..errors import InputError
from .base import Engine, RunResult
from .lammps.engine import LammpsEngine
from .reference.engine import ReferenceEngine

ENGINES: dict[str, Engine] = {e.name: e for e in (LammpsEngine(), ReferenceEngine())}

__all__ = ["ENGINES", "Engine", "RunResult", "get_engine"]


def get_engine(name: str) -> Engine:
    if name not in ENGINES:
        raise InputError(f"unknown engine {name!r}; accepted: {', '.join(ENGINES)}")
    return ENGINES[name]
