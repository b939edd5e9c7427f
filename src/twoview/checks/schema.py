"""Validation cases as data: the layout of ``validation/<scene>.toml``, checked on load.

::

    scene = "chain"                 # the builder this case validates
    set = ["n=1024"]                # --set applied to every run (optional)
    [quick]                         # optional: `--quick` adds these sets
    set = ["n=1024", "dump_every=16"]

    [runs.reference-rk4]            # one table per run (or sweep of runs), run in file order
    engine = "reference"            # reference | lammps
    integrator = "rk4"              # optional: the scene's otherwise
    dt = [0.01, 0.02]               # a number, or a list: a sweep, runs named "reference-rk4, dt=0.01", ...
    dt_factor = 0.5                 # alternatively: the scene's dt times this
    time = 102.4                    # or steps = 50 (optional: the scene's otherwise)
    dump_every = 1                  # thermo_every too (optional)
    ranks = 2                       # MPI ranks (lammps; optional)
    scene = "free-expansion"        # another scene (optional), with ...
    inherit = ["n", "h"]            # ... only these keys of the case's and the user's --set
    set = ["potential=exact"]       # --set of this run, applied last
    full_only = true                # optional: left out of `--quick` (so are the checks that use it)

    [checks.rk4_slope]              # one table per check
    measure = "slope"               # a registered measurement (twoview.checks.measures, or a scene's)
    runs = ["reference-rk4"]        # runs or run groups it measures
    args = { of = "final_rel_error" }
    expected = 5.0                  # a number; [lo, hi] for compare = "range"; or instead:
    theory = "NAME"                 # a named theory function (twoview.physics.theory)
    compare = "absolute"            # absolute | relative | upper | lower | range
    tolerance = 0.1
    allowance = { steps = 1e-15 }   # optional: + factor * the item's context value, per key
    label = "..."                   # optional: the item label of a one-item check
    full_only = true                # optional: left out of `--quick` (required when it uses a full_only run)
    source = "where the expected value and the tolerance come from"

Every key is checked: an unknown key, a wrong type, an unknown measurement,
theory, run or comparison kind is refused with an :class:`InputError` that
names it.
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError
from ..physics.theory import THEORIES
from ..scene.params import shown, typed_value, unknown_key
from .kinds import KINDS
from .measures import MEASUREMENTS

ENGINE_NAMES = ("reference", "lammps")

# A check must be able to fail.  Refused on load, by kind (see _vacuous):
# - a negative tolerance or allowance factor (a band narrower than nothing: it inverts the comparison);
# - relative: a tolerance of 1 or more, as |value - e| <= |e| holds value = 0, what a measurement that found
#   nothing gives, and values of the opposite sign;
# - absolute around a non-zero expected value: a tolerance of |expected| or more, for the same reason;
# - any limit (expected, the ends of a range, expected +- tolerance) beyond LIMIT_CEILING in magnitude: no
#   quantity a twoview check measures comes near it (the largest are energies and counts of scenes that memory
#   bounds to ~1e8 particles), so such a bound passes whatever the run does;
# - an allowance factor above ALLOWANCE_CEILING: the factors count units of the item's own uncertainty
#   (standard deviations, rounding per step), of which a few, not a million, are meant.
LIMIT_CEILING = 1e12
ALLOWANCE_CEILING = 1e6
# a validation case runs each run on this one machine (mpiexec); the shipped cases use 2 ranks
MAX_RANKS = 64


@dataclass(frozen=True)
class RunSpec:
    name: str  # the run's name (for a sweep: the group name plus ", dt=...")
    group: str
    engine: str
    overrides: dict  # typed run settings: integrator, dt, time, steps, dump_every, thermo_every
    sets: tuple = ()
    dt_factor: float | None = None
    scene: str | None = None
    inherit: tuple | None = None
    ranks: int = 1
    full_only: bool = False


@dataclass(frozen=True)
class CheckSpec:
    name: str
    measure: str
    runs: tuple
    source: str
    compare: str = "absolute"
    expected: float | list | None = None
    theory: str | None = None
    tolerance: float = 0.0
    allowance: dict = field(default_factory=dict)
    args: dict = field(default_factory=dict)
    label: str | None = None
    full_only: bool = False


@dataclass(frozen=True)
class Case:
    scene: str
    path: Path
    sets: tuple
    quick: tuple | None
    runs: dict  # name -> RunSpec, in order
    groups: dict  # group -> [run names]
    checks: tuple


def _where(path: Path, table: str = "") -> str:
    return f"{path.name}" + (f" [{table}]" if table else "")


def _take(table: dict, key: str, kind, where: str, default=...):
    if key not in table:
        if default is ...:
            raise InputError(f"{where} must set {key}")
        return default
    v = table[key]
    if kind in (float, int, str, bool):  # the one typing rule of values from files (twoview.scene.params)
        return typed_value(f"{where}: {key}", v, kind)
    if not isinstance(v, kind):
        raise InputError(f"{where}: {key} must be {'a list' if kind is list else 'a table'}, got {shown(v)}")
    return v


def _number(x) -> bool:
    try:
        typed_value("", x, float)
    except InputError:
        return False
    return True


def _positive(x) -> bool:
    return _number(x) and x > 0


def _strings(table: dict, key: str, where: str) -> tuple:
    v = _take(table, key, list, where, [])
    if not all(isinstance(s, str) for s in v):
        raise InputError(f"{where}: {key} must be a list of strings, got {v!r}")
    return tuple(v)


def _known(table: dict, accepted, where: str) -> None:
    for key in table:
        if key not in accepted:
            raise unknown_key(key, list(accepted), where)


RUN_KEYS = ("engine", "integrator", "dt", "dt_factor", "time", "steps", "dump_every", "thermo_every", "ranks", "scene", "full_only",
            "inherit", "set")
CHECK_KEYS = ("measure", "runs", "args", "expected", "theory", "compare", "tolerance", "allowance", "label", "source",
              "full_only")


def _tables(data: dict, path: Path, section: str, accepted):
    """(name, table, where) of each sub-table of ``section``, each a table of known keys only."""
    for name, t in data.items():
        where = _where(path, f"{section}.{name}")
        if not isinstance(t, dict):
            raise InputError(f"{where} must be a table")
        _known(t, accepted, where)
        yield name, t, where


def _runs(data: dict, path: Path) -> tuple[dict, dict]:
    runs, groups = {}, {}
    for group, t, where in _tables(data, path, "runs", RUN_KEYS):
        engine = _take(t, "engine", str, where)
        if engine not in ENGINE_NAMES:
            raise InputError(f"{where}: engine must be one of {', '.join(ENGINE_NAMES)}, got {engine!r}")
        over = {}
        for key, kind in (("integrator", str), ("time", float), ("steps", int), ("dump_every", int),
                          ("thermo_every", int)):
            if key in t:
                over[key] = _take(t, key, kind, where)
                if kind is not str and not over[key] > 0:
                    raise InputError(f"{where}: {key} must be positive, got {over[key]!r}")
        if "time" in over and "steps" in over:
            raise InputError(f"{where} sets both time and steps; keep one")
        dts = t.get("dt")
        if dts is not None:
            dts = dts if isinstance(dts, list) else [dts]
            if not dts or not all(_positive(d) for d in dts):
                raise InputError(f"{where}: dt must be a positive number or a list of them, got {t['dt']!r}")
            dts = [float(d) for d in dts]
            if len({f"{d:g}" for d in dts}) != len(dts):
                raise InputError(f"{where}: the dt values {t['dt']!r} repeat (as the run names write them, {{:g}})")
        if dts is not None and "dt_factor" in t:
            raise InputError(f"{where} sets both dt and dt_factor; keep one")
        factor = _take(t, "dt_factor", float, where, None)
        if factor is not None and not factor > 0:
            raise InputError(f"{where}: dt_factor must be positive, got {factor!r}")
        ranks = _take(t, "ranks", int, where, 1)
        if not 1 <= ranks <= MAX_RANKS:
            raise InputError(f"{where}: ranks must be from 1 to {MAX_RANKS} (the runs of a case share one "
                             f"machine), got {ranks!r}")
        if ranks > 1 and engine != "lammps":
            raise InputError(f"{where}: ranks = {ranks} applies to the lammps engine only; the {engine} engine runs "
                             "on one core")
        inherit = _strings(t, "inherit", where) if "inherit" in t else None
        common = dict(group=group, engine=engine, sets=_strings(t, "set", where), dt_factor=factor,
                      scene=_take(t, "scene", str, where, None), inherit=inherit, ranks=ranks,
                      full_only=_take(t, "full_only", bool, where, False))
        if isinstance(t.get("dt"), list):
            names = []
            for dt in dts:
                name = f"{group}, dt={dt:g}"
                runs[name] = RunSpec(name=name, overrides={**over, "dt": dt}, **common)
                names.append(name)
            groups[group] = names
        else:
            if dts:
                over["dt"] = dts[0]
            runs[group] = RunSpec(name=group, overrides=over, **common)
    return runs, groups


def _checks(data: dict, path: Path, runs: dict, groups: dict) -> tuple:
    out = []
    for name, t, where in _tables(data, path, "checks", CHECK_KEYS):
        measure = _take(t, "measure", str, where)
        if measure not in MEASUREMENTS:
            raise unknown_key(measure, list(MEASUREMENTS), f"measure in {where}")
        m = MEASUREMENTS[measure]
        args = _take(t, "args", dict, where, {})
        _known(args, m.args, f"{where} args of {measure}")
        for key, (kind, default) in m.args.items():
            if key in args:
                args[key] = _take(args, key, kind, f"{where} args")
            elif default is ...:
                raise InputError(f"{where}: measurement {measure} needs args.{key}")
        run_names = _strings(t, "runs", where)
        if not run_names:
            raise InputError(f"{where} must name the runs it measures: runs = [...]")
        for r in run_names:
            if r not in runs and r not in groups:
                raise unknown_key(r, [*groups, *runs], f"runs of {where}")
        if m.runs == "two" and (len(run_names) != 2 or any(r in groups for r in run_names)):
            raise InputError(f"{where}: measurement {measure} compares exactly two runs (not groups)")
        compare = _take(t, "compare", str, where, "absolute")
        if compare not in KINDS:
            raise InputError(f"{where}: compare must be one of {', '.join(KINDS)}, got {compare!r}")
        has_expected, theory = "expected" in t, _take(t, "theory", str, where, None)
        if has_expected == (theory is not None):
            raise InputError(f"{where} must set exactly one of expected and theory")
        if theory is not None and theory not in THEORIES:
            raise unknown_key(theory, list(THEORIES), f"theory in {where}")
        expected = None
        if has_expected:
            if compare == "range":
                expected = _take(t, "expected", list, where)
                if len(expected) != 2 or not all(_number(e) for e in expected) or not expected[0] <= expected[1]:
                    raise InputError(f"{where}: a range needs expected = [lo, hi] with lo <= hi, got {expected!r}")
                expected = [float(e) for e in expected]
            else:
                expected = _take(t, "expected", float, where)
        elif compare == "range":
            raise InputError(f"{where}: a range needs expected = [lo, hi], not a theory")
        tolerance = _take(t, "tolerance", float, where, 0.0)
        if tolerance < 0 or (compare == "range" and tolerance):
            raise InputError(f"{where}: tolerance must be >= 0 (and absent for a range), got {tolerance!r}")
        if compare in ("absolute", "relative") and tolerance == 0 and not t.get("allowance") and \
                not (theory is not None and THEORIES[theory].gives_allowance):
            raise InputError(f"{where}: {'an' if compare == 'absolute' else 'a'} {compare} comparison needs a tolerance "
                             "or an allowance")
        allowance = _take(t, "allowance", dict, where, {})
        for key, factor in allowance.items():
            factor = _take(allowance, key, float, f"{where} allowance")
            if not 0 <= factor <= ALLOWANCE_CEILING:
                raise InputError(f"{where}: allowance {key} = {factor!r} must be from 0 to {ALLOWANCE_CEILING:g} "
                                 "(a negative one narrows the band below nothing; a larger one passes anything)")
        vacuous = _vacuous(compare, expected, tolerance)
        if vacuous:
            raise InputError(f"{where}: {vacuous}: a check that cannot fail")
        full_only = _take(t, "full_only", bool, where, False)
        uses_full = [r for r in run_names
                     if any(runs[k].full_only for k in (groups[r] if r in groups else [r]))]
        if uses_full and not full_only:
            raise InputError(f"{where} uses the full_only run {uses_full[0]!r}: mark the check full_only = true")
        out.append(CheckSpec(name=name, measure=measure, runs=run_names, source=_take(t, "source", str, where),
                             full_only=full_only,
                             compare=compare, expected=expected, theory=theory, tolerance=tolerance,
                             allowance={k: float(v) for k, v in allowance.items()}, args=args,
                             label=_take(t, "label", str, where, None)))
    return tuple(out)


def _vacuous(compare: str, expected, tolerance: float) -> str:
    """Why a check's limits pass (nearly) any value, by the rules above; "" when they can fail.  ``expected``
    None: a theory gives it at run time (only the tolerance is judged here)."""
    if compare == "relative" and tolerance >= 1:
        return f"tolerance = {tolerance!r} of a relative comparison must be below 1 (at 1 the band holds 0)"
    if compare == "range":
        ends = expected
    elif expected is None:
        ends = [tolerance]
    else:
        if compare == "absolute" and expected != 0 and tolerance >= abs(expected):
            return (f"tolerance = {tolerance!r} must be below |expected| = {abs(expected)!r} (the band would hold 0 "
                    "and the opposite sign)")
        ends = {"absolute": [expected - tolerance, expected + tolerance], "relative": [expected],
                "upper": [expected + tolerance], "lower": [expected - tolerance]}[compare] + [expected]
    if any(abs(e) > LIMIT_CEILING for e in ends):
        key = "tolerance" if compare != "range" and (expected is None or abs(expected) <= LIMIT_CEILING) \
            else "expected"
        return (f"{key} = {tolerance if key == 'tolerance' else expected!r} sets a limit beyond "
                f"{LIMIT_CEILING:g} in magnitude, more than any value the check measures")
    return ""


def quick_case(case: Case) -> Case:
    """The case without its full_only runs and checks (what `--quick` runs)."""
    runs = {k: r for k, r in case.runs.items() if not r.full_only}
    groups = {g: [n for n in names if n in runs] for g, names in case.groups.items()}
    return dataclasses.replace(case, runs=runs, groups={g: n for g, n in groups.items() if n},
                               checks=tuple(c for c in case.checks if not c.full_only))


def load_case(path: Path) -> Case:
    """Read and check a validation case file."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as err:
        raise InputError(f"validation case {str(path)!r} cannot be read: {err}") from None
    _known(data, ("scene", "set", "quick", "runs", "checks"), _where(path))
    scene = _take(data, "scene", str, _where(path))
    quick = None
    if "quick" in data:
        q = _take(data, "quick", dict, _where(path))
        _known(q, ("set",), _where(path, "quick"))
        quick = _strings(q, "set", _where(path, "quick"))
    runs, groups = _runs(_take(data, "runs", dict, _where(path)), path)
    if not runs:
        raise InputError(f"{_where(path)} defines no runs")
    checks = _checks(_take(data, "checks", dict, _where(path)), path, runs, groups)
    if not checks:
        raise InputError(f"{_where(path)} defines no checks")
    return Case(scene=scene, path=path, sets=_strings(data, "set", _where(path)), quick=quick, runs=runs,
                groups=groups, checks=checks)
