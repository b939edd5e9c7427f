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

import numpy as np

from ..errors import InputError, PolicyWarning, warn
from ..resources import check_memory, estimated_bytes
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

    Three layers, each replacing the one before: the file, ``sets`` (``key=value`` strings of ``--set``: the
    only text that is parsed as numbers) and ``overrides`` (typed values: the CLI's flags, a validation case's
    settings, keyword arguments of the Python API; None entries are ignored).  Keys are parameter names, LAMMPS
    options or common keys, optionally qualified (``parameters.n``, ``lammps.potential``, ``run.dt``); a bare
    key is a parameter first, then a common key, then a LAMMPS option.  Every value from the file or an override
    follows :func:`twoview.scene.params.typed_value` (``n = "8"`` is refused).  A later layer's time or steps
    replaces both of an earlier one's; the file's [run] and the overrides may not set both (``--set`` values are
    read in order: the later of the two wins).

    The parameters' sizes are checked against the memory the process can have before anything is built
    (:meth:`SceneBuilder.size_estimate`), and every derived quantity (box, particles, interactions, the
    timestep, the duration and the step count) must come out finite and in range, or the scene is refused naming
    the keys it was given.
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
    if {"time", "steps"} <= set(data.get("run", {})):
        raise InputError(f"{where} sets both time and steps in [run]; keep one (steps = round(time / dt))")

    name = check_name(data.get("name", default_name), "name")
    layers: dict[str, dict[str, Any]] = {"parameters": {}, "common": {}, "lammps": {}}
    given: dict[str, Any] = {}  # keys the caller set (--set, overrides), named when a derived quantity fails
    layers["common"]["title"] = COMMON["title"][1].coerce(f"{where}: title", data.get("title", name))
    for sec in ("run", "output"):
        for k, v in data.get(sec, {}).items():
            layers["common"][k] = COMMON[k][1].coerce(f"{where}: [{sec}] {k}", v)
    for k, v in data.get("parameters", {}).items():
        layers["parameters"][k] = params_decl[k].coerce(f"{where}: [parameters] {k}", v)
    for k, v in data.get("lammps", {}).items():
        layers["lammps"][k] = LAMMPS_OPTIONS[k].coerce(f"{where}: [lammps] {k}", v)
    missing = [k for k in params_decl if k not in layers["parameters"]]
    if missing:
        raise InputError(f"{where} lacks parameters: {', '.join(missing)}")

    def route(key: str) -> tuple[str, str, Param]:
        sec, _, short = key.rpartition(".")
        if sec in ("", "parameters") and short in params_decl and short not in COMMON:
            return "parameters", short, params_decl[short]
        if sec in ("", COMMON.get(short, ("-",))[0]) and short in COMMON:
            return "common", short, COMMON[short][1]
        if sec in ("", "lammps") and short in LAMMPS_OPTIONS:
            return "lammps", short, LAMMPS_OPTIONS[short]
        raise unknown_key(key, list(params_decl) + list(COMMON) + [f"lammps.{k}" for k in LAMMPS_OPTIONS],
                          f"scene {name}")

    def apply(layer: list[tuple[str, str, Any]], ordered: bool) -> None:
        """Set ``layer``'s values; its time or steps replaces both of the layers before.  Within an ordered layer
        (``--set``, read left to right) the later of time and steps wins; an unordered one may not set both."""
        shorts = {short for sec, short, _ in layer if sec == "common"}
        if not ordered and {"time", "steps"} <= shorts:
            raise InputError("the run settings set both time and steps; keep one (steps = round(time / dt))")
        for sec, short, value in layer:
            if short in ("time", "steps") and sec == "common":
                layers["common"].pop("time", None)
                layers["common"].pop("steps", None)
            layers[sec][short] = value
            given[short] = value

    layer = []
    for text in sets:
        key, raw = parse_assignment(text)
        sec, short, decl = route(key)
        layer.append((sec, short, decl.parse(short if sec != "lammps" else f"lammps.{short}", raw)))
    apply(layer, ordered=True)
    layer = []
    for key, val in (overrides or {}).items():
        if val is not None:
            sec, short, decl = route(key)
            layer.append((sec, short, decl.coerce(short if sec != "lammps" else f"lammps.{short}", val)))
    apply(layer, ordered=False)

    typed, params = layers["common"], layers["parameters"]
    lammps = LammpsOptions(**layers["lammps"])
    blame = _blame(given, where)
    particles, neighbours = _derive("the particle count", blame, builder.size_estimate, params)
    count = f"{particles:.0f}" if math.isfinite(particles) and particles < 1e12 else f"{particles:.3g}"
    check_memory(f"scene {name} with {count} particles ({blame})", estimated_bytes(particles, neighbours))
    built = _derive("the scene", blame, builder.build, params)
    derived = _derive("the derived parameters", blame, builder.derived_parameters, params)
    for label, v in _nested_numbers("", derived):
        if not math.isfinite(v):
            raise InputError(f"scene {name}: the derived {label} is {v:g}, not finite, from {blame}")
    if "dt" not in typed:
        default_dt = _derive("the default timestep", blame, builder.default_dt, params)
        if default_dt is not None:
            typed["dt"] = _positive("the default timestep dt", default_dt, blame)
    for need in ("integrator", "dt"):
        if need not in typed:
            raise InputError(f"{where} must set {need} in [run]")
    if "steps" in typed:
        steps = typed["steps"]
    else:
        if "time" in typed:
            horizon, what = typed["time"], "time"
        else:
            horizon = _derive("the scene's duration", blame, builder.default_time, params)
            if horizon is None:
                raise InputError(f"{where} must set time or steps in [run]")
            horizon, what = _positive("the scene's duration", horizon, blame), "the scene's duration"
        ratio = horizon / typed["dt"]
        if not ratio <= MAX_STEPS:  # also inf and nan
            raise InputError(f"{what} = {horizon:g} at dt = {typed['dt']:g} is more than the accepted "
                             f"{MAX_STEPS} steps")
        steps = round(ratio)
        if steps < 1:
            raise InputError(f"{what} = {horizon:g} is shorter than one step of dt = {typed['dt']:g}")
        if what == "time" and abs(steps * typed["dt"] - horizon) > 1e-9 * horizon:
            warn(f"time = {horizon:g} is not a whole number of steps of dt = {typed['dt']:g}: the run is {steps} "
                 f"steps, t = {steps * typed['dt']:g} (steps = round(time / dt))", PolicyWarning)
    if steps > MAX_STEPS or not math.isfinite(steps * typed["dt"]):
        raise InputError(f"steps = {steps} is more than the accepted {MAX_STEPS}")
    controls = _derive("the run's controls", blame, builder.controls, params, typed["dt"])
    scene = Scene(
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
        controls=tuple(controls),
        lammps=lammps,
    )
    check_derived(scene, blame)
    _check_lammps_lengths(scene)
    return scene


def _check_lammps_lengths(scene: Scene) -> None:
    """The LAMMPS options that are lengths against the scene's own: a pair table starts inside the cutoff, and the
    neighbour skin is shorter than the box (a longer one bins every pair together)."""
    lm = scene.lammps
    cutoffs = [o.cutoff for o in scene.interactions if o.kind == "pair"]
    if cutoffs and not lm.table_inner < min(cutoffs):
        raise InputError(f"lammps.table_inner = {lm.table_inner:g} must be below the pair cutoff {min(cutoffs):g} "
                         f"of scene {scene.name}")
    side = float(np.max(scene.box.lengths))
    if not lm.neighbor_skin < side:
        raise InputError(f"lammps.neighbor_skin = {lm.neighbor_skin:g} must be shorter than the box "
                         f"({side:g} of scene {scene.name})")


def _blame(given: dict, where: str) -> str:
    """The keys a derived quantity follows from, as a refusal names them: the numbers the caller set, else the
    scene file's."""
    named = {k: v for k, v in given.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}
    if not named:
        return f"the parameters of {where}"
    return ", ".join(f"{k} = {_short(v)}" for k, v in named.items())


def _short(v: int | float) -> str:
    text = repr(v)
    return text if len(text) <= 24 else f"{text[:8]}...({len(text)} digits)"


def _derive(what: str, blame: str, hook, *args):
    """Call a builder hook with floating-point overflow, division by zero and invalid operations raised, and turn
    an arithmetic failure into one line naming ``blame`` (the keys given)."""
    try:
        with np.errstate(over="raise", divide="raise", invalid="raise"):
            return hook(*args)
    except (ArithmeticError, ValueError) as err:  # ZeroDivisionError, OverflowError, FloatingPointError, domain
        raise InputError(f"{what} cannot be computed from {blame}: {_one_line(err)}") from None
    except MemoryError:
        raise InputError(f"{what} needs more memory than this process can have, from {blame}") from None


def _one_line(err: Exception) -> str:
    if isinstance(err, OverflowError) and str(err).startswith("(34,"):  # math's ERANGE tuple
        return "a number overflows"
    text = " ".join(str(err).split()) or type(err).__name__
    return text if len(text) <= 300 else text[:297] + "..."


def _positive(what: str, value: Any, blame: str) -> float:
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not (math.isfinite(value) and value > 0):
        raise InputError(f"{what} = {value!r} from {blame} is not a finite positive number")
    return float(value)


def check_derived(scene: Scene, blame: str = "its parameters") -> None:
    """Refuse a scene whose built quantities are not finite or out of range: the box (finite, positive lengths),
    the particles (finite positions, velocities, densities and energies, finite positive masses, a finite kinetic
    energy), every number of its interactions, fields, walls and controls (finite; ranges and cutoffs positive),
    and the timestep and duration.  ``blame`` names the keys the scene was given."""
    def refuse(what: str, value) -> None:
        raise InputError(f"scene {scene.name}: {what} is {value}, from {blame}")

    lo, hi = np.asarray(scene.box.lo, float), np.asarray(scene.box.hi, float)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        refuse("the box", f"{tuple(lo)} .. {tuple(hi)}, not finite")
    lengths = hi - lo
    if not (np.all(lengths > 0) and np.all(np.isfinite(lengths))):
        refuse("a side of the box", f"{lengths.min():g} (it must be finite and positive)")
    p = scene.particles
    if p.n < 1:
        refuse("the particle count", "0")
    for label, arr in (("a position", p.positions), ("a velocity", p.velocities), ("a density", p.density),
                       ("an internal energy", p.energy)):
        if arr is not None and not np.all(np.isfinite(arr)):
            refuse(label, "not finite")
    if not (np.all(np.isfinite(p.masses)) and np.all(p.masses > 0)):
        refuse("a mass", f"{float(np.min(p.masses)):g} (it must be finite and positive)")
    with np.errstate(over="ignore", invalid="ignore"):
        ke = 0.5 * float(np.sum(p.masses[:, None] * p.velocities * p.velocities))
    if not math.isfinite(ke):
        refuse("the kinetic energy", f"{ke:g}")
    for obj in (*scene.interactions, *scene.fields, *scene.walls, *scene.controls):
        for f in dataclasses.fields(obj):
            for label, v in _numbers(f.name, getattr(obj, f.name)):
                if not math.isfinite(v):
                    refuse(f"{obj.kind}'s {label}", f"{v:g}, not finite")
                if label in ("h", "cutoff", "radius", "volume", "density", "mass") and not v > 0:
                    refuse(f"{obj.kind}'s {label}", f"{v:g}, not positive")
    if not (math.isfinite(scene.run.dt) and scene.run.dt > 0 and math.isfinite(scene.run.time)):
        refuse("the timestep", f"{scene.run.dt:g}")


def _nested_numbers(prefix: str, record: dict) -> list[tuple[str, float]]:
    """(dotted key, number) of every number in a record of derived parameters (nested dicts read through)."""
    out = []
    for k, v in record.items():
        if isinstance(v, dict):
            out += _nested_numbers(f"{prefix}{k}.", v)
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            out.append((f"{prefix}{k}", float(v)))
    return out


def _numbers(label: str, value) -> list[tuple[str, float]]:
    """The scalar numbers of a field of a scene object (tuples of (key, value) pairs are read through; arrays such
    as bond pairs are indices, not quantities)."""
    if isinstance(value, bool) or isinstance(value, (str, np.ndarray)):
        return []
    if isinstance(value, (int, float)):
        return [(label, float(value))]
    if isinstance(value, tuple):
        out = []
        for item in value:
            if isinstance(item, tuple) and len(item) == 2 and isinstance(item[0], str):
                out += _numbers(item[0], item[1])
        return out
    return []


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
