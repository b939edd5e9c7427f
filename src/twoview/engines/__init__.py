"""Engines turn a scene into the files of a run directory: ``lammps`` and ``reference`` (protocol in .base)."""

from __future__ import annotations

import importlib

from ..errors import InputError
from .base import Engine, RunResult

# Each engine's module is imported when it is first asked for: a LAMMPS run does not pay for the reference
# engine's imports (numba, scipy), nor the other way round.
_MODULES = {"lammps": (".lammps.engine", "LammpsEngine"), "reference": (".reference.engine", "ReferenceEngine")}
_MADE: dict[str, Engine] = {}

__all__ = ["ENGINES", "Engine", "RunResult", "get_engine"]


def get_engine(name: str) -> Engine:
    if name not in _MODULES:
        raise InputError(f"unknown engine {name!r}; accepted: {', '.join(_MODULES)}")
    if name not in _MADE:
        module, cls = _MODULES[name]
        _MADE[name] = getattr(importlib.import_module(module, __name__), cls)()
    return _MADE[name]


def __getattr__(attr: str):
    if attr == "ENGINES":  # every engine, made on first use
        return {name: get_engine(name) for name in _MODULES}
    raise AttributeError(f"module {__name__!r} has no attribute {attr!r}")
