"""Scene files: read TOML, apply ``--set`` and CLI overrides, resolve a scene with its builder; write it back.

Scene file layout (see ``inputs/chain.toml``)::

    scene = "chain"            # builder that constructs the particles
    title = "..."              # free text, one line (checked, see safe_text)
    [parameters]               # physics parameters, typed by the builder
    [lammps]                   # how LAMMPS represents the interactions (scene.model.LammpsOptions)
    [run]                      # integrator, dt, and time or steps
    [output]                   # thermo_every, dump_every

This module knows the layout, not the builders: :func:`resolve` is given one
(``twoview.scenes.load_scene`` looks it up by name).
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..resources import BYTES_PER_PARTICLE, check_memory
from ..safe_text import check_name, check_title
from .builder import SceneBuilder
from .model import LammpsOptions, Outputs, RunControl, Scene
from .params import Param, parse_assignment, unknown_key

COMMON: dict[str, tuple[str, Param]] = {
    "title": ("", Param(str, "free-text title (one line)", check=lambda s: _title_error(s))),
    "integrator": ("run", Param(str, "time integrator", choices=("rk4", "verlet"))),
    "dt": ("run", Param(float, "timestep", gt=0)),
    "time": ("run", Param(float, "duration (steps = round(time/dt))", gt=0)),
    "steps": ("run", Param(int, "number of steps", ge=1)),
    # output intervals: at most LAMMPS's int (an interval above the run's steps gives its first and last only)
    "thermo_every": ("output", Param(int, "thermo.csv row every N steps", ge=1, le=2**31 - 1)),
    "dump_every": ("output", Param(int, "traj.dump frame every N steps", ge=1, le=2**31 - 1)),
}
LAMMPS_OPTIONS: dict[str, Param] = {
    "potential": Param(str, "LAMMPS representation of pair potentials and bonds", choices=("exact", "table")),
    "table_points": Param(int, "points of a LAMMPS table", ge=10, le=2_000_000),
    "table_style": Param(str, "LAMMPS table interpolation", choices=("linear", "spline")),
    "table_spacing": Param(str, "pair-table points uniform in r or in r^2", choices=("r", "rsq")),
    "table_inner": Param(float, "inner cutoff of pair tables", gt=0),
    "neighbor_skin": Param(float, "LAMMPS neighbour skin (0: the deck's default, 0.3 of the cutoff)", ge=0),
    "atom_sort": Param(bool, "LAMMPS's default spatial sort of the atoms (false: they keep the data file's order)"),
    "surface_route": Param(str, "LAMMPS route of the smooth particles' surface energy: meam/spline in the deck, a "
                           "NumPy fix external in-process on one rank, or auto (external in-process)",
                           choices=("auto", "meam-spline", "external")),
    "threads": Param(int, "OpenMP threads per MPI rank of the LAMMPS engine (package omp N, suffix omp)", ge=1,
                     le=1024),
}
SECTIONS = {"": {"scene", "name", "title"}, "run": {"integrator", "dt", "time", "steps"},
            "output": {"thermo_every", "dump_every"}, "lammps": set(LAMMPS_OPTIONS)}
MAX_STEPS = 100_000_000


def _title_error(s: str) -> str | None:
    try:
        check_title(s)
    except InputError as err:
        return str(err).removeprefix("title ")
    return None


def inputs_dir() -> Path:
    """The folder of built-in scene files (``inputs/`` at the project root)."""
    here = Path(__file__).resolve()
    for cand in (here.parents[3] / "inputs", here.parents[1] / "_inputs"):
        if cand.is_dir():
            return cand
    raise InputError("the built-in scene folder inputs/ was not found; install twoview from its source tree (pip install -e .)")


def builtin_scenes() -> dict[str, Path]:
    return {p.stem: p for p in sorted(inputs_dir().glob("*.toml"))}


def read_scene_file(spec: str) -> tuple[str, dict, Path]:
    """(default name, TOML data, path) of a built-in scene name or a path to a .toml file."""
    path = Path(spec)
    if spec.endswith(".toml") or path.is_file():
        if not path.is_file():
            raise InputError(f"scene file {spec!r} does not exist")
        default_name = path.stem
    else:
        scenes = builtin_scenes()
        if spec not in scenes:
            raise InputError(f"unknown scene {spec!r}; built-in scenes: {', '.join(scenes)} "
                             "(or give a path to a .toml scene file)")
        path, default_name = scenes[spec], spec
    try:
        data = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise InputError(f"scene file {str(path)!r} is not valid TOML: {err}") from None
    builder_name = data.get("scene")
    if not isinstance(builder_name, str):
        raise InputError(f"scene file {path.name} must name its builder: scene = \"chain\" (for example)")
    return default_name, data, path


def resolve(builder: SceneBuilder, default_name: str, data: dict, path: Path, sets=(),
            overrides: dict[str, Any] | None = None) -> Scene:
    """Resolve the scene file ``data`` with ``builder``.

    ``sets``: ``key=value`` strings (``--set``); keys are parameter names,
    LAMMPS options or common keys, optionally qualified (``parameters.n``,
    ``lammps.potential``, ``run.dt``); a bare key is a parameter first, then a
    common key, then a LAMMPS option.  ``overrides``: already-typed values from
    CLI flags (``dt``, ``time``, ``steps``, ``integrator``, ``thermo_every``,
    ``dump_every``); None entries are ignored.
    """
    where = f"scene file {path.name}"
    params_decl: dict[str, Param] = builder.parameters
    for key in data:
        if key in ("parameters", "run", "output", "lammps"):
            if not isinstance(data[key], dict):
                raise InputError(f"{where}: [{key}] must be a table")
            accepted = list(params_decl) if key == "parameters" else list(SECTIONS[key])
            for sub in data[key]:
                if sub not in accepted:
                    raise unknown_key(sub, accepted, f"[{key}] in {where}")
        elif key not in SECTIONS[""]:
            raise unknown_key(key, list(SECTIONS[""]) + ["parameters", "lammps", "run", "output"], where)

    name = check_name(data.get("name", default_name), "name")
    values: dict[str, Any] = {"title": data.get("title", name)}
    for sec in ("run", "output"):
        values.update(data.get(sec, {}))
    pvalues: dict[str, Any] = dict(data.get("parameters", {}))
    lvalues: dict[str, Any] = dict(data.get("lammps", {}))
    missing = [k for k in params_decl if k not in pvalues]
    if missing:
        raise InputError(f"{where} lacks parameters: {', '.join(missing)}")

    for text in sets:
        key, raw = parse_assignment(text)
        sec, _, short = key.rpartition(".")
        if sec in ("", "parameters") and short in params_decl and short not in COMMON:
            pvalues[short] = raw
        elif sec in ("", COMMON.get(short, ("-",))[0]) and short in COMMON:
            _set_common(values, short, raw)
        elif sec in ("", "lammps") and short in LAMMPS_OPTIONS:
            lvalues[short] = raw
        else:
            raise unknown_key(key, list(params_decl) + list(COMMON) + [f"lammps.{k}" for k in LAMMPS_OPTIONS],
                              f"scene {name}")
    for key, val in (overrides or {}).items():
        if val is not None:
            _set_common(values, key, val)

    typed = {k: COMMON[k][1].coerce(k, v) for k, v in values.items()}
    params = {k: params_decl[k].coerce(k, pvalues[k]) for k in params_decl}
    lammps = LammpsOptions(**{k: LAMMPS_OPTIONS[k].coerce(f"lammps.{k}", v) for k, v in lvalues.items()})
    if "dt" not in typed and builder.default_dt(params) is not None:
        typed["dt"] = builder.default_dt(params)
    for need in ("integrator", "dt"):
        if need not in typed:
            raise InputError(f"{where} must set {need} in [run]")
    if "steps" in typed:
        steps = typed["steps"]
    else:
        if "time" in typed:
            horizon, what = typed["time"], "time"
        elif builder.default_time(params) is not None:
            horizon, what = builder.default_time(params), "the scene's duration"
        else:
            raise InputError(f"{where} must set time or steps in [run]")
        ratio = horizon / typed["dt"]
        if not ratio <= MAX_STEPS:  # also inf and nan
            raise InputError(f"{what} = {horizon:g} at dt = {typed['dt']:g} is more than the accepted "
                             f"{MAX_STEPS} steps")
        steps = round(ratio) if what == "time" else max(1, round(ratio))
        if steps < 1:
            raise InputError(f"time = {typed['time']:g} is shorter than one step of dt = {typed['dt']:g}")
    if steps > MAX_STEPS or not math.isfinite(steps * typed["dt"]):
        raise InputError(f"steps = {steps} is more than the accepted {MAX_STEPS}")
    if "n" in params and isinstance(params["n"], int):
        check_memory(f"n = {params['n']}", params["n"] * BYTES_PER_PARTICLE)

    built = builder.build(params)
    return Scene(
        name=name,
        title=typed["title"],
        builder=builder.name,
        dimension=built.box.dimension,
        box=built.box,
        particles=built.particles,
        run=RunControl(typed["integrator"], typed["dt"], int(steps)),
        outputs=Outputs(typed.get("thermo_every", 1), typed.get("dump_every", 10)),
        parameters=params,
        interactions=tuple(built.interactions),
        fields=tuple(built.fields),
        walls=tuple(built.walls),
        controls=tuple(builder.controls(params, typed["dt"])),
        lammps=lammps,
    )


def _set_common(values: dict, key: str, val: Any) -> None:
    if key not in COMMON:
        raise unknown_key(key, list(COMMON), "run settings")
    values[key] = val
    if key == "time":
        values.pop("steps", None)
    elif key == "steps":
        values.pop("time", None)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(float(v))
    return json.dumps(str(v), ensure_ascii=False)


def scene_to_toml(scene: Scene) -> str:
    """The fully resolved scene as TOML; loading it again gives the same scene."""
    lines = [
        f"# Resolved scene {scene.name}: {scene.particles.n} particles, dimension {scene.dimension}, "
        f"{scene.run.steps} steps of dt = {scene.run.dt!r} (time {scene.run.time!r})",
        f"# interactions: {', '.join(scene.kinds()) or 'none'}",
        f"name = {_toml_value(scene.name)}",
        f"scene = {_toml_value(scene.builder)}",
        f"title = {_toml_value(scene.title)}",
        "",
        "[parameters]",
        *(f"{k} = {_toml_value(v)}" for k, v in scene.parameters.items()),
        "",
        "[lammps]",
        *(f"{k} = {_toml_value(v)}" for k, v in dataclasses.asdict(scene.lammps).items()),
        "",
        "[run]",
        f"integrator = {_toml_value(scene.run.integrator)}",
        f"dt = {_toml_value(scene.run.dt)}",
        f"steps = {scene.run.steps}",
        "",
        "[output]",
        f"thermo_every = {scene.outputs.thermo_every}",
        f"dump_every = {scene.outputs.dump_every}",
        "",
    ]
    return "\n".join(lines)
