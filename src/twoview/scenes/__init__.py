"""Scene builders: each turns a typed parameter table into particles and interactions.

A builder module provides ``DESCRIPTION``, ``PARAMETERS`` (name -> Param),
``OBSERVABLES`` (name -> meaning, the names it reports in summary.json),
``build(params) -> dict`` (box, particles, interactions, fields, walls) and
``observables(scene, x, v, thermo) -> dict``, and optionally
``default_time(params)``, the duration used when a scene file sets neither
time nor steps.
"""

from __future__ import annotations

from types import ModuleType

from ..errors import InputError
from . import chain, collision, free_expansion, md_column, spam_free_expansion, sph_gas

BUILDERS: dict[str, ModuleType] = {"chain": chain, "free-expansion": free_expansion, "collision": collision,
                                   "spam-free-expansion": spam_free_expansion,
                                   "sph-gas": sph_gas, "md-column": md_column}


def get_builder(name: str) -> ModuleType:
    if name not in BUILDERS:
        raise InputError(f"unknown scene builder {name!r}; accepted: {', '.join(BUILDERS)}")
    return BUILDERS[name]
