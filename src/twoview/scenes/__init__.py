"""The built-in scene builders (one module each, see twoview.scene.builder for the protocol) and scene loading."""

from __future__ import annotations

from ..errors import InputError
from ..scene.builder import SceneBuilder
from ..scene.loader import builtin_scenes, read_scene_file, resolve
from ..scene.model import Scene
from . import chain, collision, free_expansion, md_column, spam_free_expansion, sph_gas

BUILDERS: dict[str, SceneBuilder] = {b.name: b for b in (
    chain.BUILDER, free_expansion.BUILDER, collision.BUILDER, spam_free_expansion.BUILDER, sph_gas.BUILDER,
    md_column.BUILDER)}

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
