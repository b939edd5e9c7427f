"""The scene builders and scene loading.

Every module of this package is a scene: it defines ``BUILDER``, an instance of a
:class:`twoview.scene.builder.SceneBuilder` subclass (the protocol, with every
hook and its default), registered here under ``BUILDER.name``.  Adding a module
adds the scene; nothing else lists it.
"""

from __future__ import annotations

import importlib
import pkgutil

from ..errors import InputError
from ..scene.builder import SceneBuilder
from ..scene.loader import builtin_scenes, read_scene_file, resolve
from ..scene.model import Scene


def _discover() -> dict[str, SceneBuilder]:
    builders = {}
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{__name__}.{info.name}")
        builder = module.__dict__.get("BUILDER")
        if not isinstance(builder, SceneBuilder):
            raise TypeError(f"scene module {module.__name__} must define BUILDER, a SceneBuilder instance")
        if builder.name in builders:
            raise TypeError(f"two scene modules define the builder {builder.name!r}")
        builders[builder.name] = builder
    return builders


BUILDERS: dict[str, SceneBuilder] = _discover()

__all__ = ["BUILDERS", "builtin_scenes", "get_builder", "load_scene"]


def get_builder(name: str) -> SceneBuilder:
    if name not in BUILDERS:
        raise InputError(f"unknown scene builder {name!r}; accepted: {', '.join(BUILDERS)}")
    return BUILDERS[name]


def load_scene(spec: str, sets=(), overrides: dict | None = None) -> Scene:
    """Resolve a scene: ``spec`` a built-in scene name or a path to a TOML file; ``sets`` ``key=value`` strings
    (``--set``); ``overrides`` typed run settings (``dt``, ``time``, ``steps``, ``integrator``, ``thermo_every``,
    ``dump_every``; None entries ignored).  See twoview.scene.loader for the file layout."""
    default_name, data, path = read_scene_file(spec)
    return resolve(get_builder(data["scene"]), default_name, data, path, sets, overrides)
