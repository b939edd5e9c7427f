"""Unit tests of twoview.checks: comparison kinds, the validation-case schema, the generic measurements and
the evaluation of check specifications into verdicts.

No engine is run: runs are hand-built ``Run`` objects over fake scenes (``types.SimpleNamespace`` with the
attributes ``run_context`` reads) and, where a measurement reads thermo.csv, tiny run directories written
into ``tmp_path``.  Expected values are derived from the definitions in the module docstrings; the numbers
are chosen dyadic (exact in binary) so that boundaries can be probed with ``math.nextafter``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import twoview.scenes  # noqa: F401  (registers the scene measurements)
from twoview.checks import evaluate as evaluate_mod
from twoview.checks import measures
from twoview.checks.evaluate import evaluate_check, evaluate_checks
from twoview.checks.kinds import KINDS, Check, limits, passes, report_record
from twoview.checks.measures import Context, Measured, Measurement, NotApplicable, Run
from twoview.checks.schema import CheckSpec, load_case
from twoview.errors import InputError
from twoview.physics import lucy_fluid, theory
from twoview.scenes import load_scene
from twoview.trajio import write_frame

VALIDATION_DIR = Path(__file__).resolve().parents[1] / "validation"
INF, NAN = math.inf, math.nan


def below(x: float) -> float:
    return math.nextafter(x, -INF)


def above(x: float) -> float:
    return math.nextafter(x, INF)


# ---------------------------------------------------------------------------------------------------------------
# 1. kinds.py
# ---------------------------------------------------------------------------------------------------------------

# (kind, expected, tolerance, allowance, lo, hi): the pass interval written out from the module docstring.
BOUNDARIES = [
    # |v - 1| <= 0.25 + 0.5  ->  [0.25, 1.75]
    ("absolute", 1.0, 0.25, 0.5, 0.25, 1.75),
    # |v - 8| <= 0.25 * |8| + 0.5 = 2.5  ->  [5.5, 10.5]
    ("relative", 8.0, 0.25, 0.5, 5.5, 10.5),
    # negative expected: the width scales with |expected| = 8, not with -8 (which would make it negative)
    ("relative", -8.0, 0.25, 0.5, -10.5, -5.5),
    # v <= 1 + 0.25 + 0.5 = 1.75, no lower limit
    ("upper", 1.0, 0.25, 0.5, -INF, 1.75),
    # v >= 1 - 0.25 - 0.5 = 0.25, no upper limit
    ("lower", 1.0, 0.25, 0.5, 0.25, INF),
    # expected[0] <= v <= expected[1]
    ("range", [-1.0, 2.0], 0.0, 0.0, -1.0, 2.0),
]


@pytest.mark.parametrize("kind, expected, tol, allow, lo, hi", BOUNDARIES)
def test_pass_condition_is_inclusive_at_both_limits(kind, expected, tol, allow, lo, hi):
    # the limits themselves are derived above from the docstring's formulas
    assert limits(kind, expected, tol, allow) == (lo, hi)
    for edge in (lo, hi):
        if math.isfinite(edge):
            # "<=": a value exactly on the limit passes ...
            assert passes(kind, edge, expected, tol, allow)
    if math.isfinite(lo):
        # ... and the next float outside it does not
        assert not passes(kind, below(lo), expected, tol, allow)
        assert passes(kind, above(lo), expected, tol, allow)
    else:
        # an upper bound has no lower limit: a hugely negative value passes
        assert passes(kind, -1e300, expected, tol, allow)
    if math.isfinite(hi):
        assert not passes(kind, above(hi), expected, tol, allow)
        assert passes(kind, below(hi), expected, tol, allow)
    else:
        # a lower bound has no upper limit
        assert passes(kind, 1e300, expected, tol, allow)


@pytest.mark.parametrize("kind", ["absolute", "relative", "upper", "lower"])
def test_allowance_widens_the_limit(kind):
    # without the allowance the limit is tighter: 1.75 (absolute/upper, with allowance 0.5) is outside
    # |v - 1| <= 0.25, and for relative (expected 1): |v - 1| <= 0.25 * 1 too
    edge = 0.25 if kind == "lower" else 1.75
    assert passes(kind, edge, 1.0, 0.25, 0.5)
    assert not passes(kind, edge, 1.0, 0.25, 0.0)


def test_relative_scales_tolerance_by_expected_magnitude():
    # |v - 100| <= 0.01 * 100 = 1: 101 passes, and would fail an unscaled |v - 100| <= 0.01
    assert passes("relative", 101.0, 100.0, 0.01)
    assert not passes("relative", 101.5, 100.0, 0.01)
    assert not passes("absolute", 101.0, 100.0, 0.01)


def test_range_ignores_tolerance_and_allowance():
    # the docstring's range condition is expected[0] <= v <= expected[1], with no tolerance or allowance term
    assert not passes("range", 2.5, [-1.0, 2.0], 1.0, 1.0)
    assert limits("range", [-1.0, 2.0], 1.0, 1.0) == (-1.0, 2.0)


@pytest.mark.parametrize("kind, expected", [("absolute", 1.0), ("relative", 1.0), ("upper", 1.0), ("lower", 1.0),
                                            ("range", [-1.0, 2.0])])
@pytest.mark.parametrize("value", [None, NAN, INF, -INF])
def test_missing_or_non_finite_value_never_passes(kind, expected, value):
    # "A value that is missing or not finite never passes", even against the widest limits (an upper bound of
    # 1e300 would otherwise accept -inf, a lower bound +inf)
    assert not passes(kind, value, expected, 1e300, 1e300)
    assert not Check("c", value, expected, 0.0 if kind == "range" else 1e300, "s", kind=kind).passed


@pytest.mark.parametrize("kind", ["absolute", "relative", "upper", "lower"])
@pytest.mark.parametrize("bad", [NAN, INF, -INF, None])
def test_non_finite_expected_tolerance_or_allowance_never_passes(kind, bad):
    # a comparison against a non-finite number has no meaning: value 1 equals expected 1 yet must not pass
    assert not passes(kind, 1.0, bad, 0.5, 0.0)
    if bad is not None:
        assert not passes(kind, 1.0, 1.0, bad, 0.0)
        assert not passes(kind, 1.0, 1.0, 0.5, bad)


@pytest.mark.parametrize("bounds", [[NAN, 2.0], [-1.0, NAN], [-INF, 2.0], [-1.0, INF]])
def test_range_with_non_finite_bound_never_passes(bounds):
    # same rule for the bounds of a range: 0 lies between any of these bounds but must not pass
    assert not passes("range", 0.0, bounds)


def test_range_with_reversed_bounds_passes_nothing():
    # [2, -1] is the empty interval: no value v has 2 <= v <= -1
    for v in (-1.0, 0.0, 2.0):
        assert not passes("range", v, [2.0, -1.0])


@pytest.mark.parametrize("value", [np.int64(1), np.float32(1.0)])
def test_finite_numpy_scalar_value_passes(value):
    # 1 lies within |v - 1| <= 0.5; the docstring only refuses values that are missing or not finite
    assert passes("absolute", value, 1.0, 0.5)


def test_numpy_float64_value_passes():
    # np.float64 is a float: |1 - 1| <= 0.5
    assert passes("absolute", np.float64(1.0), 1.0, 0.5)


@pytest.mark.parametrize("kind, expected, tol, allow, text", [
    ("absolute", 1.0, 0.25, 0.5, "|value - 1| <= 0.75"),       # width tolerance + allowance
    ("relative", -8.0, 0.25, 0.5, "|value - -8| <= 2.5"),      # width 0.25 * |-8| + 0.5
    ("upper", 1.0, 0.25, 0.5, "value <= 1.75"),                 # 1 + 0.25 + 0.5
    ("lower", 1.0, 0.25, 0.5, "value >= 0.25"),                 # 1 - 0.25 - 0.5
    ("range", [-1.0, 2.0], 0.0, 0.0, "-1 <= value <= 2"),
])
def test_check_condition_text(kind, expected, tol, allow, text):
    assert Check("c", 0.0, expected, tol, "s", kind=kind, allowance=allow).condition == text


def test_check_condition_falls_back_when_expected_is_unusable():
    # an absolute check without a number to compare with cannot write |value - e|; it says what it had
    c = Check("c", 1.0, None, 0.1, "s")
    assert c.condition == "absolute: expected None"
    assert not c.passed


def test_check_passed_is_computed_not_taken():
    # passed is derived from the other fields: 5 is outside |v - 1| <= 0.1 whatever the caller says
    assert not Check("c", 5.0, 1.0, 0.1, "s", passed=True).passed
    assert Check("c", 1.05, 1.0, 0.1, "s", passed=False).passed


def test_check_as_dict_records_kind_condition_and_makes_non_finite_numbers_strings():
    c = Check("name[x]", NAN, INF, INF, "the source", kind="upper", allowance=-INF, note="n")
    d = c.as_dict()
    # JSON has no nan/inf: every non-finite float becomes its string
    assert d["value"] == "nan" and d["expected"] == "inf" and d["tolerance"] == "inf" and d["allowance"] == "-inf"
    # the comparison kind and the condition text are recorded with the verdict
    assert d["compare"] == "upper"
    assert d["condition"] == c.condition
    assert d["passed"] is False  # a NaN value never passes
    assert (d["name"], d["source"], d["note"]) == ("name[x]", "the source", "n")
    json.dumps(d, allow_nan=False)  # strict JSON: would raise if a nan/inf float were left


def test_check_as_dict_range_list_and_finite_values():
    c = Check("r", None, [-INF, 2.0], 0.0, "s", kind="range")
    d = c.as_dict()
    assert d["expected"] == ["-inf", 2.0]  # each bound converted on its own; finite ones stay numbers
    assert d["value"] is None  # missing stays missing (null), not the string "None"
    assert d["compare"] == "range" and d["condition"] == "-inf <= value <= 2"
    d = Check("a", 1.5, 1.0, 0.25, "s", allowance=0.25).as_dict()
    assert (d["value"], d["expected"], d["tolerance"], d["allowance"]) == (1.5, 1.0, 0.25, 0.25)
    assert d["passed"] is True  # |1.5 - 1| <= 0.25 + 0.25, on the boundary
    assert d["condition"] == "|value - 1| <= 0.5"


def test_unknown_kind_raises():
    with pytest.raises(ValueError, match="'within'"):
        Check("c", 1.0, 1.0, 0.1, "s", kind="within")
    with pytest.raises(ValueError, match="'within'"):
        limits("within", 1.0, 0.1, 0.0)
    assert KINDS == ("absolute", "relative", "upper", "lower", "range")


def test_report_record_needs_at_least_one_check_and_all_passed():
    ok = Check("ok", 1.0, 1.0, 0.1, "s")
    bad = Check("bad", 2.0, 1.0, 0.1, "s")
    empty = report_record("chain", [])
    # no check is no evidence: not passed
    assert (empty["passed"], empty["n_checks"], empty["n_failed"], empty["checks"]) == (False, 0, 0, [])
    good = report_record("chain", [ok, ok], quick=True)
    assert (good["passed"], good["n_checks"], good["n_failed"]) == (True, 2, 0)
    assert good["quick"] is True and good["scene"] == "chain"  # extra fields are merged in
    mixed = report_record("chain", [ok, bad, bad])
    # one failure is enough to fail the validation; the two failures are counted
    assert (mixed["passed"], mixed["n_checks"], mixed["n_failed"]) == (False, 3, 2)
    assert [c["name"] for c in mixed["checks"]] == ["ok", "bad", "bad"]
    assert mixed["checks"][1] == bad.as_dict()


# ---------------------------------------------------------------------------------------------------------------
# 2. schema.py
# ---------------------------------------------------------------------------------------------------------------

BASE_RUNS = """
[runs.sweep]
engine = "reference"
integrator = "rk4"
dt = [1.0, 0.5, 0.01]
time = 2
dump_every = 4

[runs.one]
engine = "lammps"
dt = 0.04
steps = 50
ranks = 2
scene = "free-expansion"
inherit = ["n"]
set = ["potential=exact"]

[runs.two]
engine = "reference"
dt_factor = 0.5
thermo_every = 3
"""

BASE_CHECK = {"measure": '"energy"', "runs": '["sweep"]', "args": '{ key = "final" }', "expected": "1.0",
              "tolerance": "0.1", "source": '"a source"'}


def check_table(name="c", **changes) -> str:
    """A [checks.NAME] table: BASE_CHECK with keys changed (raw TOML values) or removed (None)."""
    t = {**BASE_CHECK, **changes}
    return f"\n[checks.{name}]\n" + "".join(f"{k} = {v}\n" for k, v in t.items() if v is not None)


def case_text(top: str = 'scene = "chain"\n', runs: str = BASE_RUNS, checks: str | None = None) -> str:
    return top + runs + (check_table() if checks is None else checks)


def load_text(tmp_path, text: str):
    path = tmp_path / "case.toml"
    path.write_text(text)
    return load_case(path)


def refused(tmp_path, text: str) -> str:
    with pytest.raises(InputError) as err:
        load_text(tmp_path, text)
    return str(err.value)


def test_minimal_valid_case_loads(tmp_path):
    text = ('scene = "chain"\nset = ["n=8"]\n[quick]\nset = ["n=4", "dump_every=2"]\n' + BASE_RUNS
            + check_table("first") + check_table("second", measure='"ratio"', runs='["one", "two"]', args=None,
                                                 compare='"upper"', tolerance=None))
    case = load_text(tmp_path, text)
    assert case.scene == "chain" and case.sets == ("n=8",) and case.quick == ("n=4", "dump_every=2")
    # file order; a dt list expands to "<group>, dt=<dt:g>" (1.0 -> "1", not "1.0")
    assert list(case.runs) == ["sweep, dt=1", "sweep, dt=0.5", "sweep, dt=0.01", "one", "two"]
    assert case.groups == {"sweep": ["sweep, dt=1", "sweep, dt=0.5", "sweep, dt=0.01"]}
    r = case.runs["sweep, dt=0.5"]
    assert r.group == "sweep" and r.name == "sweep, dt=0.5" and r.engine == "reference"
    # overrides are typed: time = 2 in TOML is the float 2.0; dump_every an int
    assert r.overrides == {"integrator": "rk4", "time": 2.0, "dump_every": 4, "dt": 0.5}
    assert type(r.overrides["time"]) is float and type(r.overrides["dump_every"]) is int
    assert r.ranks == 1 and r.sets == () and r.dt_factor is None and r.scene is None and r.inherit is None
    one = case.runs["one"]
    assert one.group == "one" and one.engine == "lammps" and one.overrides == {"dt": 0.04, "steps": 50}
    assert (one.ranks, one.scene, one.inherit, one.sets) == (2, "free-expansion", ("n",), ("potential=exact",))
    two = case.runs["two"]
    assert two.dt_factor == 0.5 and two.overrides == {"thermo_every": 3}
    first, second = case.checks
    assert (first.name, first.measure, first.runs, first.source) == ("first", "energy", ("sweep",), "a source")
    # defaults: compare absolute, no theory, no allowance, no label
    assert (first.compare, first.expected, first.tolerance, first.theory, first.allowance, first.label) == \
        ("absolute", 1.0, 0.1, None, {}, None)
    assert first.args == {"key": "final"}
    # an upper bound needs no tolerance (tolerance defaults to 0)
    assert (second.compare, second.tolerance, second.runs) == ("upper", 0.0, ("one", "two"))


def test_case_check_fields_typed(tmp_path):
    case = load_text(tmp_path, case_text(checks=check_table(
        expected="2", tolerance="0", allowance="{ steps = 1, sigma = 2.5 }", label='"L"', compare='"relative"')))
    (c,) = case.checks
    # integers in TOML become floats where a number is expected
    assert type(c.expected) is float and c.expected == 2.0 and type(c.tolerance) is float
    assert c.allowance == {"steps": 1.0, "sigma": 2.5} and all(type(v) is float for v in c.allowance.values())
    assert c.label == "L" and c.compare == "relative"


def test_range_and_theory_cases_load(tmp_path):
    checks = (check_table("r", compare='"range"', expected="[1, 2.5]", tolerance=None)
              + check_table("t", expected=None, theory='"chain_verlet_max_rel_error"', tolerance=None))
    r, t = load_text(tmp_path, case_text(checks=checks)).checks
    assert r.expected == [1.0, 2.5] and r.tolerance == 0.0
    # a theory check may omit the tolerance: the theory supplies the allowance
    assert t.theory == "chain_verlet_max_rel_error" and t.expected is None and t.tolerance == 0.0


def test_two_run_measurement_accepts_two_named_runs_including_sweep_members(tmp_path):
    case = load_text(tmp_path, case_text(checks=check_table(
        measure='"order"', runs='["sweep, dt=1", "sweep, dt=0.5"]', args=None)))
    assert case.checks[0].runs == ("sweep, dt=1", "sweep, dt=0.5")


def test_absolute_needs_tolerance_or_allowance_but_either_suffices(tmp_path):
    (c,) = load_text(tmp_path, case_text(checks=check_table(tolerance=None, allowance="{ steps = 1e-15 }"))).checks
    assert c.tolerance == 0.0 and c.allowance == {"steps": 1e-15}


E = "case.toml [checks.c]"  # where a check's error is located
R = "case.toml [runs.x]"    # where an extra run's error is located


def run_table(**kv) -> str:
    return "\n[runs.x]\n" + "".join(f"{k} = {v}\n" for k, v in kv.items())


REFUSALS = {
    "unknown top-level key": (case_text(top='scene = "chain"\nscenery = 1\n'), ["'scenery'", "case.toml"]),
    "top-level scene missing": (case_text(top=""), ["must set scene"]),
    "unknown run key": (case_text(runs=BASE_RUNS + run_table(engine='"reference"', integrater='"rk4"')),
                        [R, "'integrater'", "did you mean 'integrator'"]),
    "run not a table": (case_text(runs=BASE_RUNS.replace("[runs.one]", "[runs]\nx = 3\n[runs.one]")),
                        [R, "must be a table"]),
    "run engine missing": (case_text(runs=BASE_RUNS + run_table(dt="0.1")), [R, "must set engine"]),
    "engine other than reference/lammps": (case_text(runs=BASE_RUNS + run_table(engine='"gromacs"')),
                                           [R, "engine", "'gromacs'"]),
    "wrong run type": (case_text(runs=BASE_RUNS + run_table(engine='"reference"', steps="1.5")),
                       [R, "steps must be an integer, got 1.5"]),
    "both time and steps": (case_text(runs=BASE_RUNS + run_table(engine='"reference"', time="1.0", steps="5")),
                            [R, "both time and steps"]),
    "both dt and dt_factor": (case_text(runs=BASE_RUNS + run_table(engine='"reference"', dt="0.1",
                                                                   dt_factor="0.5")),
                              [R, "both dt and dt_factor"]),
    "both dt list and dt_factor": (case_text(runs=BASE_RUNS + run_table(engine='"reference"', dt="[0.1, 0.2]",
                                                                        dt_factor="0.5")),
                                   [R, "both dt and dt_factor"]),
    "dt list with a non-positive entry": (case_text(runs=BASE_RUNS + run_table(engine='"reference"',
                                                                               dt="[0.1, -0.2]")),
                                          [R, "dt must be a positive number", "[0.1, -0.2]"]),
    "empty dt list": (case_text(runs=BASE_RUNS + run_table(engine='"reference"', dt="[]")), [R, "dt", "[]"]),
    "no runs": (case_text(runs="\n[runs]\n"), ["case.toml defines no runs"]),
    "runs missing": (case_text(runs=""), ["must set runs"]),
    "no checks": (case_text(checks="\n[checks]\n"), ["case.toml defines no checks"]),
    "checks missing": (case_text(checks=""), ["must set checks"]),
    "unknown check key": (case_text(checks=check_table(tolerence="0.1")),
                          [E, "'tolerence'", "did you mean 'tolerance'"]),
    "unknown measurement, close": (case_text(checks=check_table(measure='"enrgy"')),
                                   ["'enrgy'", "measure in " + E, "did you mean 'energy'"]),
    "measure missing": (case_text(checks=check_table(measure=None)), [E, "must set measure"]),
    "unknown args key": (case_text(checks=check_table(args='{ key = "final", bogus = 1 }')),
                         ["'bogus'", E + " args of energy"]),
    "missing required arg": (case_text(checks=check_table(args="{}")), [E, "measurement energy needs args.key"]),
    "wrong arg type (string)": (case_text(checks=check_table(args="{ key = 3 }")),
                                [E, "key must be a string, got 3"]),
    "wrong arg type (bool)": (case_text(checks=check_table(measure='"observable_difference"', runs='["one", "two"]',
                                                           args='{ key = "h", relative = "yes" }')),
                              [E, "relative must be true or false, got 'yes'"]),
    "runs not given": (case_text(checks=check_table(runs=None)), [E, "must name the runs"]),
    "runs naming an unknown run": (case_text(checks=check_table(runs='["sweeep"]')),
                                   ["'sweeep'", "runs of " + E, "did you mean 'sweep'"]),
    "runs not strings": (case_text(checks=check_table(runs="[1]")), [E, "runs must be a list of strings"]),
    "two-run measurement given a group": (case_text(checks=check_table(measure='"ratio"', runs='["sweep", "one"]',
                                                                       args=None)),
                                          [E, "measurement ratio compares exactly two runs"]),
    "two-run measurement given three runs": (case_text(checks=check_table(
        measure='"ratio"', runs='["one", "two", "sweep, dt=1"]', args=None)), [E, "ratio compares exactly two"]),
    "two-run measurement given one run": (case_text(checks=check_table(measure='"order"', runs='["one"]',
                                                                       args=None)), [E, "order compares exactly two"]),
    "unknown compare kind": (case_text(checks=check_table(compare='"within"')), [E, "compare", "'within'"]),
    "both expected and theory": (case_text(checks=check_table(theory='"rpa_ke_per_particle"')),
                                 [E, "exactly one of expected and theory"]),
    "neither expected nor theory": (case_text(checks=check_table(expected=None)),
                                    [E, "exactly one of expected and theory"]),
    "unknown theory": (case_text(checks=check_table(expected=None, theory='"rpa_ke_per_particl"')),
                       ["'rpa_ke_per_particl'", "theory in " + E, "did you mean 'rpa_ke_per_particle'"]),
    "range with one bound": (case_text(checks=check_table(compare='"range"', expected="[1.0]", tolerance=None)),
                             [E, "a range needs expected = [lo, hi]", "[1.0]"]),
    "range with lo > hi": (case_text(checks=check_table(compare='"range"', expected="[2.0, 1.0]", tolerance=None)),
                           [E, "lo <= hi", "[2.0, 1.0]"]),
    "range with strings": (case_text(checks=check_table(compare='"range"', expected='["a", "b"]', tolerance=None)),
                           [E, "a range needs", "['a', 'b']"]),
    "range with a scalar": (case_text(checks=check_table(compare='"range"', expected="1.0", tolerance=None)),
                            [E, "expected must be a list, got 1.0"]),
    "range from a theory": (case_text(checks=check_table(compare='"range"', expected=None, tolerance=None,
                                                         theory='"rpa_ke_per_particle"')),
                            [E, "a range needs expected = [lo, hi], not a theory"]),
    "range with a tolerance": (case_text(checks=check_table(compare='"range"', expected="[1.0, 2.0]")),
                               [E, "tolerance", "absent for a range"]),
    "scalar expected not a number": (case_text(checks=check_table(expected='"one"')),
                                     [E, "expected must be a number, got 'one'"]),
    "non-finite expected": (case_text(checks=check_table(expected="inf")), [E, "expected must be a number, got inf"]),
    "negative tolerance": (case_text(checks=check_table(tolerance="-0.1")), [E, "tolerance must be >= 0", "-0.1"]),
    "absolute without tolerance or allowance": (case_text(checks=check_table(tolerance=None)),
                                                [E, "an absolute comparison needs a tolerance or an allowance"]),
    "absolute with zero tolerance and empty allowance": (case_text(checks=check_table(tolerance="0.0",
                                                                                      allowance="{}")),
                                                         [E, "absolute comparison needs a tolerance"]),
    "relative without tolerance or allowance": (case_text(checks=check_table(tolerance=None, compare='"relative"')),
                                                [E, "relative comparison needs a tolerance or an allowance"]),
    "allowance not a number": (case_text(checks=check_table(allowance='{ sigma = "x" }')),
                               [E + " allowance", "sigma must be a number, got 'x'"]),
    "source missing": (case_text(checks=check_table(source=None)), [E, "must set source"]),
    "invalid TOML": ('scene = "chain"\n[runs.a\nengine = 1\n', ["case.toml", "cannot be read"]),
}


@pytest.mark.parametrize("text, words", list(REFUSALS.values()), ids=list(REFUSALS))
def test_load_case_refuses_with_input_error_naming_the_offender(tmp_path, text, words):
    message = refused(tmp_path, text)
    for w in words:
        assert w in message, f"{w!r} not in {message!r}"


def test_unknown_measurement_far_from_any_gives_no_hint(tmp_path):
    message = refused(tmp_path, case_text(checks=check_table(measure='"zzzzzz"')))
    # nothing is close to "zzzzzz": the message lists what is accepted instead of guessing
    assert "'zzzzzz'" in message and "did you mean" not in message and "accepted:" in message


def test_missing_case_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="cannot be read"):
        load_case(tmp_path / "absent.toml")


def test_input_error_exit_code_is_2():
    # errors.py: InputError - the user asked for something invalid (exit 2)
    assert InputError.exit_code == 2
    assert InputError("x").exit_code == 2


@pytest.mark.parametrize("dt", ["-0.01", "0.0", "[inf]"])
def test_non_positive_or_infinite_dt_is_refused_on_load(tmp_path, dt):
    refused(tmp_path, case_text(runs=BASE_RUNS + run_table(engine='"reference"', dt=dt)))


@pytest.mark.parametrize("dts", ["[0.01, 0.01]", "[0.01, 0.010000001]"])
def test_sweep_with_colliding_run_names_is_refused(tmp_path, dts):
    refused(tmp_path, case_text(runs=BASE_RUNS + run_table(engine='"reference"', dt=dts)))


@pytest.mark.parametrize("bounds", ["[-inf, 1.0]", "[0.0, inf]", "[false, true]"])
def test_range_with_non_finite_or_boolean_bound_is_refused(tmp_path, bounds):
    refused(tmp_path, case_text(checks=check_table(compare='"range"', expected=bounds, tolerance=None)))


def test_absolute_theory_without_allowance_needs_a_tolerance(tmp_path):
    refused(tmp_path, case_text(checks=check_table(expected=None, tolerance=None, theory='"rpa_ke_per_particle"')))


REAL_CASES = sorted(VALIDATION_DIR.glob("*.toml"))


def test_there_are_real_cases():
    assert len(REAL_CASES) >= 5  # chain, free-expansion, md-column, spam-free-expansion, sph-gas


@pytest.mark.parametrize("path", REAL_CASES, ids=[p.stem for p in REAL_CASES])
def test_real_case_files_load(path):
    case = load_case(path)
    # workflows.validate.case_for reads validation/<builder>.toml and requires scene == builder
    assert case.scene == path.stem
    assert case.runs and case.checks
    for c in case.checks:
        assert c.source.strip(), f"{path.name} [checks.{c.name}] has an empty source"
        assert c.measure in measures.MEASUREMENTS
        for r in c.runs:
            assert r in case.runs or r in case.groups
    for group, names in case.groups.items():
        assert all(case.runs[n].group == group for n in names)


# ---------------------------------------------------------------------------------------------------------------
# 3. measures.py through evaluate.evaluate_check
# ---------------------------------------------------------------------------------------------------------------

def fake_scene(dt=0.1, steps=10, n=4, **parameters):
    """The attributes run_context reads: parameters, run.dt/steps/time, particles.n."""
    return SimpleNamespace(parameters=parameters, run=SimpleNamespace(dt=dt, steps=steps, time=dt * steps),
                           particles=SimpleNamespace(n=n))


def energy_summary(initial=10.0, final=10.0, final_rel_error=0.0, max_abs_rel_error=0.0, n=4, **extra):
    return {"energy": {"initial": initial, "final": final, "final_rel_error": final_rel_error,
                       "max_abs_rel_error": max_abs_rel_error}, "n_particles": n, **extra}


def make_run(name, summary=None, scene=None, group=None, dir=Path("."), **scene_kw):
    return Run(name=name, group=group or name, scene=scene or fake_scene(**scene_kw), dir=Path(dir),
               summary=energy_summary() if summary is None else summary)


def context(runs, groups=None, stage=Path(".")):
    return Context({r.name: r for r in runs}, groups or {}, stage)


def spec(measure, runs, expected=0.0, tolerance=1.0, compare="absolute", name="chk", **kw) -> CheckSpec:
    return CheckSpec(name=name, measure=measure, runs=tuple(runs), source="test source", compare=compare,
                     expected=expected, tolerance=tolerance, **kw)


def one(spec_, ctx) -> Check:
    checks, skipped = evaluate_check(spec_, ctx)
    assert len(checks) == 1 and skipped == []
    return checks[0]


# --- energy ----------------------------------------------------------------------------------------------------

def test_energy_initial_per_particle_is_initial_over_n():
    a = make_run("a", energy_summary(initial=10.0, n=4))
    b = make_run("b", energy_summary(initial=-6.0, n=4))
    checks, _ = evaluate_check(spec("energy", ["a", "b"], expected=2.5, tolerance=0.0, compare="upper",
                                    args={"key": "initial_per_particle"}), context([a, b]))
    # one item per run, labelled by the run: 10/4 = 2.5 and -6/4 = -1.5
    assert [(c.name, c.value) for c in checks] == [("chk[a]", 2.5), ("chk[b]", -1.5)]
    assert all(c.passed for c in checks)  # both <= 2.5 (the bound is inclusive)
    assert checks[0].source == "test source" and checks[0].kind == "upper"


@pytest.mark.parametrize("key", ["initial", "final", "final_rel_error", "max_abs_rel_error"])
def test_energy_entries_pass_through(key):
    s = energy_summary(initial=1.0, final=2.0, final_rel_error=-0.5, max_abs_rel_error=0.75)
    c = one(spec("energy", ["a"], args={"key": key}), context([make_run("a", s)]))
    assert c.value == s["energy"][key]  # the summary's entry itself


def test_energy_missing_initial_fails_the_check():
    # a run that wrote no thermo row has initial None: initial/N is None, and a missing value never passes
    s = energy_summary(initial=None)
    c = one(spec("energy", ["a"], expected=0.0, tolerance=1e300, args={"key": "initial_per_particle"}),
            context([make_run("a", s)]))
    assert c.value is None and not c.passed


def test_energy_unknown_key_is_an_input_error():
    with pytest.raises(InputError, match="'finale'"):
        evaluate_check(spec("energy", ["a"], args={"key": "finale"}), context([make_run("a")]))


# --- observable --------------------------------------------------------------------------------------------------

def obs_run(name, observables, **kw):
    return make_run(name, {"observables": observables, "n_particles": 4}, **kw)


def test_observable_value_and_ratio_over_another():
    r = obs_run("a", {"front_speed": 3.0, "sound": 2.0})
    assert one(spec("observable", ["a"], expected=3.0, tolerance=1e-300, args={"key": "front_speed"}),
               context([r])).value == 3.0
    c = one(spec("observable", ["a"], expected=1.5, tolerance=1e-300, args={"key": "front_speed", "over": "sound"}),
            context([r]))
    assert c.value == 1.5 and c.passed  # 3 / 2
    assert c.name == "chk[a]"


@pytest.mark.parametrize("observables, args", [
    ({}, {"key": "front_speed"}),                                          # missing observable
    ({"front_speed": None}, {"key": "front_speed"}),                       # recorded as null
    ({"front_speed": 3.0}, {"key": "front_speed", "over": "sound"}),        # missing denominator
    ({"front_speed": 3.0, "sound": 0.0}, {"key": "front_speed", "over": "sound"}),  # zero denominator
    ({"sound": 2.0}, {"key": "front_speed", "over": "sound"}),              # missing numerator
    (None, {"key": "front_speed"}),                                         # observables null
])
@pytest.mark.parametrize("compare, expected", [("upper", 1e300), ("lower", -1e300), ("absolute", 0.0)])
def test_missing_observable_fails_never_passes(observables, args, compare, expected):
    # the limits accept every finite number; only "missing never passes" can fail these
    r = obs_run("a", observables)
    c = one(spec("observable", ["a"], expected=expected, tolerance=1e300, compare=compare, args=args), context([r]))
    assert c.value is None and c.passed is False


def test_observable_of_a_summary_without_observables_fails():
    r = make_run("a", {"n_particles": 4, "status": "error"})
    c = one(spec("observable", ["a"], expected=1e300, compare="upper", args={"key": "h"}), context([r]))
    assert c.value is None and not c.passed


# --- observable_difference -------------------------------------------------------------------------------------

def test_observable_difference_absolute_and_relative():
    a, b = obs_run("a", {"h": 5.0}), obs_run("b", {"h": 4.0})
    ctx = context([a, b])
    c = one(spec("observable_difference", ["a", "b"], args={"key": "h"}), ctx)
    assert c.value == 1.0 and c.name == "chk"  # |5 - 4|; a two-run item has no label
    c = one(spec("observable_difference", ["a", "b"], args={"key": "h", "relative": True}), ctx)
    assert c.value == 0.25  # |5 - 4| / |4|: divided by the second run's value
    c = one(spec("observable_difference", ["b", "a"], args={"key": "h", "relative": True}), ctx)
    assert c.value == 0.2  # |4 - 5| / |5|
    n = obs_run("n", {"h": -4.0})
    c = one(spec("observable_difference", ["a", "n"], args={"key": "h", "relative": True}), context([a, n]))
    assert c.value == 2.25  # |5 - (-4)| / |-4| = 9/4: the magnitude of b, not b


def test_observable_difference_missing_fails_and_says_which():
    a, b = obs_run("a", {"h": 5.0}), obs_run("b", {})
    c = one(spec("observable_difference", ["a", "b"], expected=1e300, compare="upper", args={"key": "h"}),
            context([a, b]))
    assert c.value is None and not c.passed
    assert "h missing" in c.note and "b None" in c.note


def test_observable_difference_relative_to_zero_is_a_failed_check():
    a, b = obs_run("a", {"h": 1.0}), obs_run("b", {"h": 0.0})
    c = one(spec("observable_difference", ["a", "b"], expected=1e300, compare="upper",
                 args={"key": "h", "relative": True}), context([a, b]))
    assert c.value is None and not c.passed  # 1/0 has no finite value


# --- slope -------------------------------------------------------------------------------------------------------

def sweep(points, of="final_rel_error"):
    """Runs of group 's' with (dt, error, steps) per run."""
    runs = [make_run(f"s, dt={dt:g}", energy_summary(**{of: err}), group="s", dt=dt, steps=steps)
            for dt, err, steps in points]
    return runs, {"s": [r.name for r in runs]}


def test_slope_recovers_an_exact_power_law_and_skips_points_below_the_floor():
    law = [(0.5, -0.5**5, 100), (0.25, 0.25**5, 100), (0.125, -0.125**5, 100)]  # |err| = dt^5, signs mixed
    # off-law points the fit must leave out: below the floor 1e-15 * steps (1e-9 for a million steps), and
    # exactly on it (the floor is "> 1e-15 steps", so a point at the floor is rounding, not signal)
    floor = [(0.0625, 5e-10, 10**6), (0.03125, 1e-15 * 4000, 4000)]
    runs, groups = sweep(law + floor)
    c = one(spec("slope", ["s"], expected=5.0, tolerance=1e-9, args={"of": "final_rel_error"}),
            context(runs, groups))
    # log|err| = 5 log dt exactly; polyfit is exact to rounding
    assert c.value == pytest.approx(5.0, abs=1e-12) and c.passed
    assert "[0.5, 0.25, 0.125]" in c.note  # the dts used
    # with the floor points included the slope would be far from 5 (steeper): the check bites
    assert abs(np.polyfit(np.log10([0.5, 0.25, 0.125, 0.0625, 0.03125]),
                          np.log10([0.5**5, 0.25**5, 0.125**5, 5e-10, 4e-12]), 1)[0] - 5.0) > 0.1


def test_slope_of_too_few_points_fails():
    runs, groups = sweep([(0.5, 0.5**2, 10), (0.25, 1e-20, 10)])  # one usable point: no line through it
    c = one(spec("slope", ["s"], expected=2.0, tolerance=1e300, args={"of": "final_rel_error"}),
            context(runs, groups))
    assert c.value is None and not c.passed


# --- order, ratio ----------------------------------------------------------------------------------------------

def test_order_is_the_log_ratio_for_any_dt_ratio():
    # dt and dt/3 with e = C dt^2: log(e_a/e_b) / log(dt_a/dt_b) = log 9 / log 3 = 2 (a log2-of-ratio shortcut
    # assuming halving would give log2 9 = 3.17); the error's sign does not matter (|e|)
    a = make_run("a", energy_summary(max_abs_rel_error=9 * 2.0**-10), dt=0.75)
    b = make_run("b", energy_summary(max_abs_rel_error=-(2.0**-10)), dt=0.25)
    c = one(spec("order", ["a", "b"], expected=2.0, tolerance=1e-9), context([a, b]))
    assert c.value == pytest.approx(2.0, abs=1e-14) and c.passed and c.name == "chk"
    c = one(spec("order", ["b", "a"], expected=2.0, tolerance=1e-9), context([a, b]))
    assert c.value == pytest.approx(2.0, abs=1e-14)  # the same order read the other way round


def test_order_uses_the_named_energy_entry():
    a = make_run("a", energy_summary(final_rel_error=2.0**-2, max_abs_rel_error=1.0), dt=0.5)
    b = make_run("b", energy_summary(final_rel_error=2.0**-12, max_abs_rel_error=1.0), dt=0.125)
    c = one(spec("order", ["a", "b"], expected=5.0, tolerance=1e-9, args={"of": "final_rel_error"}),
            context([a, b]))
    assert c.value == pytest.approx(5.0, abs=1e-14)  # log(2^10)/log(2^2) = 5


@pytest.mark.parametrize("ea, eb, dt_b", [(0.0, 1.0, 0.25), (1.0, None, 0.25), (1.0, 0.5, 0.5)])
def test_order_undefined_fails(ea, eb, dt_b):
    # a zero or missing error has no logarithm; equal dts give 0/0
    a = make_run("a", energy_summary(max_abs_rel_error=ea), dt=0.5)
    b = make_run("b", energy_summary(max_abs_rel_error=eb), dt=dt_b)
    c = one(spec("order", ["a", "b"], expected=2.0, tolerance=1e300), context([a, b]))
    assert c.value is None and not c.passed


def test_ratio_of_energy_errors():
    a = make_run("a", energy_summary(max_abs_rel_error=3.0))
    b = make_run("b", energy_summary(max_abs_rel_error=12.0))
    c = one(spec("ratio", ["a", "b"], expected=0.25, compare="upper", tolerance=0.0), context([a, b]))
    assert c.value == 0.25 and c.passed  # a/b = 3/12, on the inclusive bound
    c = one(spec("ratio", ["b", "a"], expected=0.25, compare="upper", tolerance=0.0), context([a, b]))
    assert c.value == 4.0 and not c.passed  # b/a: the order of the runs matters


@pytest.mark.parametrize("ea, eb", [(1.0, 0.0), (None, 1.0), (1.0, None)])
def test_ratio_undefined_fails(ea, eb):
    a = make_run("a", energy_summary(max_abs_rel_error=ea))
    b = make_run("b", energy_summary(max_abs_rel_error=eb))
    c = one(spec("ratio", ["a", "b"], expected=1e300, compare="upper", tolerance=0.0), context([a, b]))
    assert c.value is None and not c.passed


# --- plateau, plateau_difference ---------------------------------------------------------------------------------

def thermo_run(tmp_path, name, ke_per_particle, pe_per_particle, n=2, **scene_kw):
    """A run directory with thermo.csv at t = 0..4 (the plateau window of the last quarter is t >= 3)."""
    folder = tmp_path / name
    folder.mkdir()
    rows = ["step,time,ke,pe,etotal"]
    for step, (k, p) in enumerate(zip(ke_per_particle, pe_per_particle)):
        rows.append(f"{step},{float(step)!r},{k * n!r},{p * n!r},{(k + p) * n!r}")
    (folder / "thermo.csv").write_text("\n".join(rows) + "\n")
    return make_run(name, {"n_particles": n}, dir=folder, **scene_kw)


@pytest.fixture
def plateau_runs(tmp_path):
    # window t >= 0 + (1 - 1/4)(4 - 0) = 3: rows t = 3 and 4 only (t = 3 on the boundary is inside)
    # a: K/N 1, 7 -> mean 4, std 3 (population std: sqrt(((1-4)^2 + (7-4)^2)/2) = 3)
    #    Phi/N 2, 0 -> mean 1, std 1; E/N 3, 7 -> mean 5, std 2
    # b: K/N 2, 10 -> mean 6, std 4
    a = thermo_run(tmp_path, "a", [100.0, 100.0, 100.0, 1.0, 7.0], [-50.0, -50.0, -50.0, 2.0, 0.0])
    b = thermo_run(tmp_path, "b", [100.0, 100.0, 100.0, 2.0, 10.0], [0.0, 0.0, 0.0, 0.0, 0.0])
    return a, b, context([a, b], stage=tmp_path)


@pytest.mark.parametrize("key, mean, std", [("ke_per_particle", 4.0, 3.0), ("pe_per_particle", 1.0, 1.0),
                                            ("e_per_particle", 5.0, 2.0)])
def test_plateau_mean_and_sigma_allowance(plateau_runs, key, mean, std):
    a, b, ctx = plateau_runs
    checks, _ = evaluate_check(spec("plateau", ["a"], expected=mean, tolerance=0.0, allowance={"sigma": 3.0},
                                    args={"key": key}), ctx)
    (c,) = checks
    assert c.name == "chk[a]" and c.value == mean
    assert c.allowance == 3.0 * std  # 3 sigma, sigma the plateau's standard deviation from the item's context
    assert c.passed


def test_plateau_difference_and_hypot_sigma(plateau_runs):
    a, b, ctx = plateau_runs
    c = one(spec("plateau_difference", ["a", "b"], compare="upper", tolerance=0.0, allowance={"sigma": 0.5},
                 args={"key": "ke_per_particle"}), ctx)
    assert c.value == 2.0  # |4 - 6|
    assert c.allowance == 2.5  # 0.5 * sqrt(3^2 + 4^2) = 0.5 * 5
    assert c.condition == "value <= 2.5" and c.passed
    c = one(spec("plateau_difference", ["a", "b"], compare="upper", tolerance=0.0, allowance={"sigma": 0.375},
                 args={"key": "ke_per_particle"}), ctx)
    assert c.allowance == 1.875 and not c.passed  # 0.375 * 5 < 2


def test_plateau_with_patched_thermo(monkeypatch):
    # the Context's thermo reader is the one seam: patch it instead of writing a file
    cols = {"step": np.arange(5), "time": np.arange(5.0), "ke": np.array([0, 0, 0, 4.0, 8.0]),
            "pe": np.zeros(5), "etotal": np.array([0, 0, 0, 4.0, 8.0])}
    monkeypatch.setattr(Context, "thermo", lambda self, run: cols)
    r = make_run("a", {"n_particles": 4})
    c = one(spec("plateau", ["a"], expected=1.5, tolerance=0.0, allowance={"sigma": 1.0},
                 args={"key": "ke_per_particle"}), context([r]))
    assert c.value == 1.5 and c.allowance == 0.5  # K/N 1, 2 over t >= 3: mean 1.5, std 0.5


def test_plateau_unknown_key_is_an_input_error(plateau_runs):
    _, _, ctx = plateau_runs
    with pytest.raises(InputError, match="'ke'"):
        evaluate_check(spec("plateau", ["a"], args={"key": "ke"}), ctx)
    with pytest.raises(InputError, match="'ke'"):
        evaluate_check(spec("plateau_difference", ["a", "b"], args={"key": "ke"}), ctx)


# --- allowance, labels, names ----------------------------------------------------------------------------------

def test_allowance_terms_from_run_context():
    # allowance = { steps = 1e-15 } adds 1e-15 per step; n_particles and dt are in every item's context too
    r = make_run("a", energy_summary(final_rel_error=0.0), dt=0.5, steps=1000, n=8)
    c = one(spec("energy", ["a"], tolerance=0.0, allowance={"steps": 1e-15, "n_particles": 0.25, "dt": 2.0},
                 args={"key": "final_rel_error"}), context([r]))
    assert c.allowance == 1e-15 * 1000 + 0.25 * 8 + 2.0 * 0.5


def test_allowance_term_not_provided_is_an_error_naming_it():
    r = make_run("a")
    with pytest.raises(InputError) as err:
        evaluate_check(spec("energy", ["a"], allowance={"sigma": 3.0}, args={"key": "final"}), context([r]))
    # energy carries no sigma (only plateaus do); the message names the term, the measurement and what it has
    assert "'sigma'" in str(err.value) and "energy" in str(err.value) and "steps" in str(err.value)
    assert "check chk" in str(err.value)


def test_label_overrides_a_one_item_check_only():
    a, b = make_run("a"), make_run("b")
    ctx = context([a, b])
    c = one(spec("energy", ["a"], args={"key": "final"}, label="dt=0.04"), ctx)
    assert c.name == "chk[dt=0.04]"  # the case's label replaces the run name of the single item
    checks, _ = evaluate_check(spec("energy", ["a", "b"], args={"key": "final"}, label="L"), ctx)
    assert [c.name for c in checks] == ["chk[a]", "chk[b]"]  # two items keep their own labels
    c = one(spec("ratio", ["a", "b"], label="same dt", expected=1.0), ctx)
    assert c.name == "chk[same dt]"  # a two-run item has no label of its own: the case's is used
    c = one(spec("ratio", ["a", "b"], expected=1.0), ctx)
    assert c.name == "chk"  # and without one the check keeps its bare name


def test_groups_select_their_runs_in_sweep_order():
    runs, groups = sweep([(0.5, 1.0, 1), (0.25, 2.0, 1), (0.125, 3.0, 1)])
    ctx = context(runs, groups)
    checks, _ = evaluate_check(spec("energy", ["s"], args={"key": "final_rel_error"}), ctx)
    assert [(c.name, c.value) for c in checks] == [("chk[s, dt=0.5]", 1.0), ("chk[s, dt=0.25]", 2.0),
                                                  ("chk[s, dt=0.125]", 3.0)]


# --- theories ----------------------------------------------------------------------------------------------------

def chain_run(mode):
    # n = 4: w_q = 2 sqrt(k/m) |sin(pi q / 4)|; mode 2 has w = 2 exactly
    scene = load_scene("chain", sets=["n=4", f"mode={mode}", "amplitude=0.1"], overrides={"dt": 0.125,
                                                                                         "steps": 1000})
    return make_run("a", energy_summary(), scene=scene)


def test_chain_verlet_theory_gives_expected_and_adds_its_allowance():
    r = chain_run("2")
    # (w dt)^2/4 with w dt = 2 * 0.125 = 1/4: 1/64; allowance: expected (w dt / 2)^2 + 1e-15 steps
    # = 2^-6 * 2^-6 + 1e-15 * 1000, plus the case's own allowance terms (here 1e-15 per step once more)
    expected, theory_allowance = 2.0**-6, 2.0**-12 + 1e-15 * 1000
    spec_allowance = 1e-15 * 1000
    sp = spec("energy", ["a"], expected=None, theory="chain_verlet_max_rel_error", tolerance=0.0,
              allowance={"steps": 1e-15}, args={"key": "max_abs_rel_error"})
    c = one(sp, context([r]))
    assert c.expected == expected
    assert c.allowance == pytest.approx(spec_allowance + theory_allowance, rel=1e-15)
    assert c.kind == "absolute" and c.name == "chk[a]"
    # value on the edge expected + allowance passes; the next float beyond does not
    edge = expected + c.allowance
    for value, ok in ((edge, True), (above(edge), False), (expected - c.allowance, True),
                      (below(expected - c.allowance), False)):
        r2 = make_run("a", energy_summary(max_abs_rel_error=value), scene=r.scene)
        assert one(sp, context([r2])).passed is ok


def test_chain_verlet_theory_not_applicable_for_all_modes():
    checks, skipped = evaluate_check(spec("energy", ["a"], expected=None, theory="chain_verlet_max_rel_error",
                                          args={"key": "max_abs_rel_error"}), context([chain_run("all")]))
    # the single-mode bound does not hold for mode = "all": no verdict, a note naming the item instead
    assert checks == []
    assert len(skipped) == 1 and skipped[0].startswith("chk[a]: not applicable (")


def test_theory_evaluate_returns_pair():
    ctx = {"n": 4, "mode": "2", "spring": 1.0, "mass": 1.0, "dt": 0.125, "steps": 1000}
    assert theory.evaluate("chain_verlet_max_rel_error", ctx) == (2.0**-6, 2.0**-12 + 1e-15 * 1000)
    with pytest.raises(NotApplicable):
        theory.evaluate("chain_verlet_max_rel_error", {**ctx, "mode": "all"})
    with pytest.raises(KeyError):
        theory.evaluate("no_such_theory", ctx)


@pytest.fixture(scope="module")
def rpa_real():
    # the real RPA partition at rho0 = 4, E/N = 2, h = 3 (one root solve, ~2 s)
    return lucy_fluid.expanded_rpa_partition(4.0, 2.0, 3.0)


def test_rpa_partition_splits_the_given_energy(rpa_real):
    # the RPA solves K/N + Phi/N(T) = E/N with K/N = T: the two parts sum to E/N = 2
    assert rpa_real["ke_per_particle"] + rpa_real["pe_per_particle"] == pytest.approx(2.0, abs=1e-9)
    assert rpa_real["ke_per_particle"] > 0


@pytest.mark.parametrize("name, key", [("rpa_ke_per_particle", "ke_per_particle"),
                                       ("rpa_pe_per_particle", "pe_per_particle")])
def test_rpa_theory_through_a_plateau_check(tmp_path, monkeypatch, rpa_real, name, key):
    calls = []

    def recorder(rho0, energy_per_particle, h):
        calls.append((rho0, energy_per_particle, h))
        return rpa_real

    monkeypatch.setattr(lucy_fluid, "expanded_rpa_partition", recorder)
    r = thermo_run(tmp_path, "a", [0, 0, 0, 1.0, 7.0], [0, 0, 0, 2.0, 0.0], rho0=4.0, energy_per_particle=2.0,
                   h=3.0)
    c = one(spec("plateau", ["a"], expected=None, theory=name, tolerance=0.005, allowance={"sigma": 3.0},
                 args={"key": key}), context([r], stage=tmp_path))
    # the theory reads rho0, E/N and h from the item's context (the scene parameters) and picks its own entry
    assert calls == [(4.0, 2.0, 3.0)]
    assert c.expected == rpa_real[key]
    # the RPA has no allowance of its own: only the case's 3 sigma (sigma 3 for K/N, 1 for Phi/N; see above)
    assert c.allowance == 3.0 * (3.0 if key == "ke_per_particle" else 1.0)
    assert c.tolerance == 0.005


def test_theory_missing_context_key_is_an_input_error():
    with pytest.raises(InputError, match="rho0"):
        evaluate_check(spec("energy", ["a"], expected=None, theory="rpa_ke_per_particle", args={"key": "final"}),
                       context([chain_run("2")]))


# --- measurements that return nothing or do not apply ----------------------------------------------------------

def test_measurement_returning_nothing_is_an_input_error(monkeypatch):
    monkeypatch.setitem(measures.MEASUREMENTS, "test.nothing",
                        Measurement("test.nothing", lambda ctx, runs: [], {}, "any", "returns nothing"))
    with pytest.raises(InputError, match="check chk: measurement test.nothing measured nothing"):
        evaluate_check(spec("test.nothing", ["a"]), context([make_run("a")]))


def test_measurement_not_applicable_is_a_note(monkeypatch):
    def na(ctx, runs):
        raise NotApplicable("single mode only")

    monkeypatch.setitem(measures.MEASUREMENTS, "test.na", Measurement("test.na", na, {}, "any", "never applies"))
    assert evaluate_check(spec("test.na", ["a"]), context([make_run("a")])) == \
        ([], ["chk: not applicable (single mode only)"])


def test_measured_item_note_and_context_reach_the_check(monkeypatch):
    def m(ctx, runs):
        return [Measured("x", 1.0, {"spread": 0.25}, note="hello")]

    monkeypatch.setitem(measures.MEASUREMENTS, "test.m", Measurement("test.m", m, {}, "any", ""))
    c = one(spec("test.m", ["a"], expected=0.0, tolerance=0.0, allowance={"spread": 4.0}), context([make_run("a")]))
    assert (c.name, c.note, c.allowance) == ("chk[x]", "hello", 1.0)  # 4 * 0.25
    assert c.passed  # |1 - 0| <= 0 + 1, on the boundary


def test_unknown_run_in_context_is_an_input_error():
    with pytest.raises(InputError, match="'zz'"):
        evaluate_check(spec("energy", ["zz"], args={"key": "final"}), context([make_run("a")]))


def test_evaluate_checks_in_case_order_and_stores_them():
    a, b = make_run("a", energy_summary(final=1.0)), make_run("b", energy_summary(max_abs_rel_error=2.0))
    ctx = context([a, b])
    specs = [spec("energy", ["a", "b"], args={"key": "final"}, name="first", expected=1.0, tolerance=0.0),
             spec("ratio", ["b", "a"], name="second", expected=0.0)]
    checks, skipped = evaluate_checks(specs, ctx)
    assert [c.name for c in checks] == ["first[a]", "first[b]", "second"] and skipped == []
    # first[b]: b's final is the default 10, not 1; second: b's 2.0 / a's 0.0 is undefined -> None
    assert [c.passed for c in checks] == [True, False, False]
    assert ctx.checks is checks
    assert evaluate_mod.MEASUREMENTS is measures.MEASUREMENTS


# ---------------------------------------------------------------------------------------------------------------
# 4. exact messages and defaults (kinds, schema, evaluate)
# ---------------------------------------------------------------------------------------------------------------

def test_unknown_kind_message_lists_the_kinds():
    # the message names the kind and every accepted one, comma-separated, in KINDS order
    text = "unknown comparison kind 'within'; accepted: absolute, relative, upper, lower, range"
    with pytest.raises(ValueError) as err:
        limits("within", 1.0, 0.1, 0.0)
    assert str(err.value) == text  # limits refuses it ...
    with pytest.raises(ValueError) as err:
        Check("c", 1.0, 1.0, 0.1, "s", kind="within")
    assert str(err.value) == text  # ... and so does a Check, with the same words


def test_passes_defaults_to_no_tolerance_and_no_allowance():
    # passes(kind, value, expected) alone is |v - e| <= 0: only the expected value itself passes
    assert passes("absolute", 1.0, 1.0)  # |1 - 1| <= 0
    assert not passes("absolute", 1.5, 1.0)  # |0.5| > 0 (a default tolerance of 1 would accept it)
    assert not passes("upper", above(1.0), 1.0)  # v <= 1 + 0 + 0: the next float above 1 fails
    assert passes("absolute", 1.5, 1.0, allowance=0.5)  # the allowance alone widens it to |v - 1| <= 0.5


SCHEMA_MESSAGES = {
    # (case text, the exact InputError message, written out from schema.py's format strings)
    "check not a table": (case_text(checks="\n[checks]\nc = 3\n"), "case.toml [checks.c] must be a table"),
    "args not a table": (case_text(checks=check_table(args="3")), "case.toml [checks.c]: args must be a table, got 3"),
    "compare not a string": (case_text(checks=check_table(compare="3")),
                             "case.toml [checks.c]: compare must be a string, got 3"),
    "compare unknown": (case_text(checks=check_table(compare='"within"')),
                        "case.toml [checks.c]: compare must be one of absolute, relative, upper, lower, range, "
                        "got 'within'"),
    "theory not a string": (case_text(checks=check_table(theory="3")),
                            "case.toml [checks.c]: theory must be a string, got 3"),
    "tolerance not a number": (case_text(checks=check_table(tolerance='"x"')),
                               "case.toml [checks.c]: tolerance must be a number, got 'x'"),
    "absolute without a tolerance": (case_text(checks=check_table(tolerance=None)),
                                     "case.toml [checks.c]: an absolute comparison needs a tolerance or an allowance"),
    "relative without a tolerance": (case_text(checks=check_table(tolerance=None, compare='"relative"')),
                                     "case.toml [checks.c]: a relative comparison needs a tolerance or an allowance"),
    "allowance not a table": (case_text(checks=check_table(allowance="3")),
                              "case.toml [checks.c]: allowance must be a table, got 3"),
    "label not a string": (case_text(checks=check_table(label="3")),
                           "case.toml [checks.c]: label must be a string, got 3"),
    "runs not a list": (case_text(checks=check_table(runs='"sweep"')),
                        "case.toml [checks.c]: runs must be a list, got 'sweep'"),
    "engine unknown": (case_text(runs=BASE_RUNS + run_table(engine='"gromacs"')),
                       "case.toml [runs.x]: engine must be one of reference, lammps, got 'gromacs'"),
    "dt repeated": (case_text(runs=BASE_RUNS + run_table(engine='"reference"', dt="[0.01, 0.01]")),
                    "case.toml [runs.x]: the dt values [0.01, 0.01] repeat (as the run names write them, {:g})"),
    "dt_factor not a number": (case_text(runs=BASE_RUNS + run_table(engine='"reference"', dt_factor='"x"')),
                               "case.toml [runs.x]: dt_factor must be a number, got 'x'"),
    "dt_factor zero": (case_text(runs=BASE_RUNS + run_table(engine='"reference"', dt_factor="0")),
                       "case.toml [runs.x]: dt_factor must be positive, got 0.0"),
    "dt_factor negative": (case_text(runs=BASE_RUNS + run_table(engine='"reference"', dt_factor="-0.5")),
                           "case.toml [runs.x]: dt_factor must be positive, got -0.5"),
    "ranks not an integer": (case_text(runs=BASE_RUNS + run_table(engine='"reference"', ranks='"x"')),
                             "case.toml [runs.x]: ranks must be an integer, got 'x'"),
    "ranks zero": (case_text(runs=BASE_RUNS + run_table(engine='"reference"', ranks="0")),
                   "case.toml [runs.x]: ranks must be from 1 to 64 (the runs of a case share one machine), got 0"),
    "inherit not a list": (case_text(runs=BASE_RUNS + run_table(engine='"reference"', inherit="3")),
                           "case.toml [runs.x]: inherit must be a list, got 3"),
    "run set not a list": (case_text(runs=BASE_RUNS + run_table(engine='"reference"', set="3")),
                           "case.toml [runs.x]: set must be a list, got 3"),
    "run scene not a string": (case_text(runs=BASE_RUNS + run_table(engine='"reference"', scene="3")),
                               "case.toml [runs.x]: scene must be a string, got 3"),
    "scene not a string": (case_text(top="scene = 3\n"), "case.toml: scene must be a string, got 3"),
    "quick not a table": (case_text(top='scene = "chain"\nquick = 3\n'), "case.toml: quick must be a table, got 3"),
    "quick with an unknown key": (case_text(top='scene = "chain"\n[quick]\nsets = ["n=4"]\n'),
                                  "unknown key 'sets' for case.toml [quick] (did you mean 'set'?); accepted: set"),
    "quick set not a list": (case_text(top='scene = "chain"\n[quick]\nset = 3\n'),
                             "case.toml [quick]: set must be a list, got 3"),
    "runs not a table": (case_text(top='scene = "chain"\nruns = 3\n', runs=""),
                         "case.toml: runs must be a table, got 3"),
    "checks not a table": (case_text(top='scene = "chain"\nchecks = 3\n', checks=""),
                           "case.toml: checks must be a table, got 3"),
    "set not a list": (case_text(top='scene = "chain"\nset = 3\n'), "case.toml: set must be a list, got 3"),
}


@pytest.mark.parametrize("text, message", list(SCHEMA_MESSAGES.values()), ids=list(SCHEMA_MESSAGES))
def test_load_case_refusal_messages_exactly(tmp_path, text, message):
    # the whole message: where (file and table), which key, what it must be, and what it got
    assert refused(tmp_path, text) == message


def test_range_with_equal_bounds_loads(tmp_path):
    # "lo <= hi": a range of one point is allowed (e.g. an exact count)
    (c,) = load_text(tmp_path, case_text(checks=check_table(compare='"range"', expected="[1.5, 1.5]",
                                                            tolerance=None))).checks
    assert c.expected == [1.5, 1.5]  # loaded, not refused as lo > hi


def test_single_run_spec_is_named_by_its_table_and_a_case_without_quick_has_none(tmp_path):
    case = load_text(tmp_path, case_text())
    # a run table without a dt list is one run named by the table
    assert case.runs["one"].name == "one" and case.runs["two"].name == "two"
    assert case.quick is None  # no [quick] table: None, not an empty tuple or string


def test_allowance_term_missing_message_lists_what_the_item_provides():
    r = make_run("a", dt=0.5, steps=4, n=2, rho0=1.0)
    with pytest.raises(InputError) as err:
        evaluate_check(spec("energy", ["a"], allowance={"sigma": 3.0}, args={"key": "final"}), context([r]))
    # the item's context is run_context: rho0, dt, steps, time, n_particles, listed sorted and comma-separated
    assert str(err.value) == ("check chk: allowance term 'sigma' is not provided by measurement energy; it provides "
                              "dt, n_particles, rho0, steps, time")


def test_a_not_applicable_theory_skips_its_item_only():
    # two runs of one check: mode "all" has no single-mode bound, mode "2" has; the first item's skip must not
    # drop the second
    a, b = chain_run("all"), chain_run("2")
    b = Run("b", "b", b.scene, b.dir, b.summary)
    checks, skipped = evaluate_check(spec("energy", ["a", "b"], expected=None, theory="chain_verlet_max_rel_error",
                                          args={"key": "max_abs_rel_error"}), context([a, b]))
    assert [c.name for c in checks] == ["chk[b]"]  # b, after the skipped a, is still measured
    assert skipped == ["chk[a]: not applicable (the (w dt)^2/4 bound holds for a chain started in a single mode)"]


def test_evaluate_checks_collects_the_notes_of_every_check(monkeypatch):
    def na(ctx, runs, why="x"):
        raise NotApplicable(why)

    monkeypatch.setitem(measures.MEASUREMENTS, "test.na2", Measurement("test.na2", na, {"why": (str, "x")}, "any", ""))
    ctx = context([make_run("a")])
    checks, skipped = evaluate_checks([spec("test.na2", ["a"], name="one", args={"why": "first"}),
                                       spec("test.na2", ["a"], name="two", args={"why": "second"})], ctx)
    # the notes of both checks, in case order
    assert checks == [] and skipped == ["one: not applicable (first)", "two: not applicable (second)"]


# ---------------------------------------------------------------------------------------------------------------
# 5. measures.py: registration, the context, run_context, cached readers
# ---------------------------------------------------------------------------------------------------------------

def test_measurement_decorator_registers_and_refuses_a_second_registration(monkeypatch):
    registry = {}
    monkeypatch.setattr(measures, "MEASUREMENTS", registry)  # a throw-away table for this test

    def f(ctx, runs, key, scale=2.0):
        return []

    def g(ctx, runs):
        return []

    # the decorator returns the function itself and records name, function, args, runs (default "any") and doc
    assert measures.measurement("test.f", "doc of f", key=(str, ...), scale=(float, 2.0))(f) is f
    assert registry == {"test.f": Measurement("test.f", f, {"key": (str, ...), "scale": (float, 2.0)}, "any",
                                              "doc of f")}
    assert measures.measurement("test.g", "doc of g", runs="two")(g) is g
    assert registry["test.g"] == Measurement("test.g", g, {}, "two", "doc of g")  # runs given: "two", no args
    with pytest.raises(ValueError) as err:
        measures.measurement("test.f", "again")(g)
    assert str(err.value) == "measurement 'test.f' is registered twice"  # a name is registered once
    assert registry["test.f"].function is f  # the first registration stays


def test_run_context_is_parameters_dt_steps_time_and_particle_count():
    r = make_run("a", dt=0.25, steps=8, n=3, rho0=2.0, h=1.5)
    # fake_scene's time is dt * steps = 2
    assert measures.run_context(r) == {"rho0": 2.0, "h": 1.5, "dt": 0.25, "steps": 8, "time": 2.0, "n_particles": 3}


def test_energy_key_and_two_run_messages():
    with pytest.raises(InputError) as err:
        measures._energy(make_run("a"), "finale")
    # the unknown key and every accepted one, in ENERGY_KEYS order
    assert str(err.value) == ("energy key 'finale' is not one of initial, final, final_rel_error, max_abs_rel_error, "
                              "initial_per_particle")
    with pytest.raises(InputError) as err:
        measures._two([make_run("a")])
    assert str(err.value) == "this measurement compares exactly two runs; got 1"  # says how many it got


def test_context_starts_with_no_checks_and_a_figures_folder(tmp_path):
    ctx = Context({}, {}, tmp_path)
    # no check evaluated yet (an empty list, which evaluate_checks replaces); figures go to <stage>/figures
    assert ctx.checks == [] and ctx.figures_dir == tmp_path / "figures" and ctx.case is None


def test_select_keeps_runs_named_before_a_group_and_group_is_select_of_one():
    runs, groups = sweep([(0.5, 1.0, 1), (0.25, 2.0, 1)])
    a = make_run("a")
    ctx = context([a, *runs], groups)
    # names in the order given; a group contributes its members in sweep order after what came before
    assert ctx.select(["a", "s"]) == [a, *runs]
    assert ctx.select(["s", "a"]) == [*runs, a]
    assert ctx.group("s") == runs  # a group alone: its members
    with pytest.raises(InputError) as err:
        ctx.group("zz")
    # groups first, then runs, as the case holds them
    assert str(err.value) == "no run or run group 'zz'; the case has: s, a, s, dt=0.5, s, dt=0.25"


def test_check_runs_are_the_runs_of_the_named_check():
    a, b = make_run("a"), make_run("b")
    ctx = Context({"a": a, "b": b}, {}, Path("."),
                  case=SimpleNamespace(checks=[spec("energy", ["a"], name="first"), spec("ratio", ["b", "a"],
                                                                                          name="second")]))
    assert ctx.check_runs("first") == [a]  # the runs of the check of that name, not of another
    assert ctx.check_runs("second") == [b, a]  # the second check's runs, in its order
    with pytest.raises(InputError) as err:
        ctx.check_runs("third")
    assert str(err.value) == "the case has no check 'third'"  # an unknown check is an input error naming it


def test_thermo_and_partition_are_read_once_per_run(tmp_path, monkeypatch):
    a = thermo_run(tmp_path, "a", [1.0, 1.0, 1.0, 1.0, 3.0], [0.0] * 5, n=2)
    b = thermo_run(tmp_path, "b", [2.0] * 5, [0.0] * 5, n=2)
    ctx = context([a, b], stage=tmp_path)
    reads = []
    real = measures.read_thermo
    monkeypatch.setattr(measures, "read_thermo", lambda d: reads.append(Path(d).name) or real(d))
    ta = ctx.thermo(a)
    # thermo.csv columns as written by thermo_run: K = (K/N) n
    assert ta["ke"].tolist() == [2.0, 2.0, 2.0, 2.0, 6.0]
    assert ctx.thermo(a) is ta and ctx.thermo(b)["ke"].tolist() == [4.0] * 5  # a cached, b its own file
    assert reads == ["a", "b"]  # one read per run
    pa = measures.partition(ctx, a)
    # plateau over t >= 3: K/N 1, 3 -> mean 2; b: K/N 2
    assert pa["plateau"]["ke_per_particle"]["mean"] == 2.0
    # cached per run: a's again, and b's (K/N 2 throughout) a partition of its own
    assert measures.partition(ctx, a) is pa and measures.partition(ctx, b)["plateau"]["ke_per_particle"]["mean"] == 2.0
    assert measures.partition(ctx, b) is not pa
    assert reads == ["a", "b"]  # the partition reuses the cached thermo


# --- Context.compare over two tiny run directories -------------------------------------------------------------

def compare_run(tmp_path, name, scene_name, x, dt=0.5, n_frames=2):
    """A run directory with summary.json, thermo.csv and traj.dump: two particles in a 10 x 10 periodic box, frames
    at steps 0 and 1 with positions ``x`` (2, 2) and zero velocities, energy 1 per row."""
    folder = tmp_path / name
    folder.mkdir()
    summary = {"scene": scene_name, "n_particles": 2, "dt": dt, "engine": "reference", "integrator": "verlet",
               "steps": n_frames - 1, "status": "ok", "energy": {"scale": 1.0}}
    (folder / "summary.json").write_text(json.dumps(summary))
    rows = ["step,time,ke,pe,etotal"] + [f"{s},{s * dt!r},0.5,0.5,1.0" for s in range(n_frames)]
    (folder / "thermo.csv").write_text("\n".join(rows) + "\n")
    with (folder / "traj.dump").open("w") as fh:
        for s in range(n_frames):
            write_frame(fh, s, (0.0, 0.0, -5.0), (10.0, 10.0, 5.0), (True, True, True), [1, 2], [1, 1],
                        np.asarray(x, float), np.zeros((2, 2)))
    return make_run(name, summary, dir=folder)


def test_compare_is_cached_per_pair_and_same_scene_flag(tmp_path, monkeypatch):
    base = [[1.0, 1.0], [5.0, 5.0]]
    a = compare_run(tmp_path, "a", "chain", base)
    b = compare_run(tmp_path, "b", "chain", [[1.0, 1.0], [5.0, 5.25]])   # particle 2 moved by 0.25
    c = compare_run(tmp_path, "c", "chain", [[1.0, 1.0], [5.0, 5.5]])    # by 0.5
    d = compare_run(tmp_path, "d", "other", [[9.5, 1.0], [5.0, 5.0]])   # particle 1 by 1.5 through the boundary
    ctx = context([a, b, c, d], stage=tmp_path)
    calls = []
    real = measures.compare_runs
    monkeypatch.setattr(measures, "compare_runs", lambda da, db, same: calls.append((Path(da).name, Path(db).name,
                                                                                     same)) or real(da, db, same))
    rec_ab, _ = ctx.compare(a, b)
    # the largest |dx| is particle 2's 0.25, over both frames (steps 0 and 1 at the same dt)
    assert rec_ab["max_position_difference"] == 0.25 and rec_ab["n_frames_compared"] == 2
    assert ctx.compare(a, b) is ctx.compare(a, b)  # cached: one comparison of the pair
    assert ctx.compare(a, c)[0]["max_position_difference"] == 0.5  # another pair is compared anew
    # default same_scene=True: runs of two scenes are refused
    with pytest.raises(InputError, match="different scenes"):
        ctx.compare(a, d)
    # with same_scene=False they are compared; |9.5 - 1| = 8.5 in a box of 10 is 1.5 by minimum image
    assert ctx.compare(a, d, same_scene=False)[0]["max_position_difference"] == 1.5
    # one comparison per (pair, same_scene), the flag passed on as given
    assert calls == [("a", "b", True), ("a", "c", True), ("a", "d", True), ("a", "d", False)]


# ---------------------------------------------------------------------------------------------------------------
# 6. physics/theory.py: each entry adapts the context to a physics function
# ---------------------------------------------------------------------------------------------------------------

def test_chain_rk4_theory_is_the_amplification_factor_of_the_single_mode():
    # n = 4, mode 2: w = 2 sqrt(k/m) |sin(pi/2)| = 2 sqrt(2/0.5) = 4; w dt = 1/2.  Started in that mode alone, the
    # energy is multiplied by |R(i z)|^2 = 1 - z^6/72 + z^8/576 per step (R the RK4 polynomial), so after 8 steps
    # (E_n - E_0)/E_0 = (1 - z^6/72 + z^8/576)^8 - 1, whatever the amplitude
    z = 0.5
    expected = (1 - z**6 / 72 + z**8 / 576) ** 8 - 1
    ctx = {"n": 4, "mode": "2", "amplitude": 0.3, "spring": 2.0, "mass": 0.5, "dt": 0.125, "steps": 8}
    value, allowance = theory.evaluate("chain_rk4_final_rel_error", ctx)
    assert value == pytest.approx(expected, rel=1e-9) and value < 0  # RK4 loses energy
    assert allowance == 0.0  # no allowance of its own
    assert theory._chain_rk4(ctx) == pytest.approx(expected, rel=1e-9)  # the entry's function itself


def test_chain_rk4_theory_names_a_missing_input():
    ctx = {"n": 4, "mode": "2", "spring": 2.0, "mass": 0.5, "dt": 0.125, "steps": 8}
    with pytest.raises(ValueError) as err:
        theory.evaluate("chain_rk4_final_rel_error", ctx)
    # the exact message: the theory, the missing key, and what the item provides (sorted, comma-separated)
    assert str(err.value) == ("theory chain_rk4_final_rel_error needs 'amplitude', which the measured item does not "
                              "provide (it provides dt, mass, mode, n, spring, steps)")


def test_chain_verlet_theory_message_for_all_modes():
    with pytest.raises(NotApplicable) as err:
        theory._chain_verlet({"n": 4, "mode": "all", "spring": 1.0, "mass": 1.0, "dt": 0.1, "steps": 10})
    # the note a skipped check carries says why the bound does not apply
    assert str(err.value) == "the (w dt)^2/4 bound holds for a chain started in a single mode"


def test_rpa_factory_reads_rho0_energy_and_h_and_picks_its_entry(monkeypatch):
    calls = []

    def recorder(rho0, energy_per_particle, h):
        calls.append((rho0, energy_per_particle, h))
        return {"ke_per_particle": 1.25, "pe_per_particle": 0.75}

    monkeypatch.setattr(lucy_fluid, "expanded_rpa_partition", recorder)
    ke, pe = theory._rpa("ke_per_particle"), theory._rpa("pe_per_particle")
    ctx = {"rho0": 4.0, "energy_per_particle": 2.0, "h": 3.0, "dt": 0.05}
    # each function returns its own entry of the partition at the context's rho0, E/N and h
    assert (ke(ctx), pe(ctx)) == (1.25, 0.75)
    assert calls == [(4.0, 2.0, 3.0)] * 2  # rho0, E/N, h in that order, once per call


def test_hydrostatic_height_theory_passes_mass_per_width_and_g(monkeypatch):
    from twoview.physics import column

    calls = []

    def recorder(mass_per_width, g):
        calls.append((mass_per_width, g))
        return {"height": 7.5, "bottom_density": 1.2, "bottom_pressure": 3.0, "uncompressed_height": 7.0}

    monkeypatch.setattr(column, "hydrostatic_height", recorder)
    # n / width = 48 / 16 = 3 particles per unit width; the theory returns the height entry
    assert theory.evaluate("hydrostatic_height", {"n": 48, "width": 16.0, "g": 0.5}) == (7.5, 0.0)
    assert calls == [(3.0, 0.5)]  # mass per width n/width (unit masses), then g


def test_hydrostatic_height_of_a_light_column_is_its_uncompressed_height():
    from twoview.physics import column

    # a column of 2 particles per unit width in a weak field g = 1e-4 has bottom pressure M g = 2e-4, far below
    # the lattice's stiffness rho c^2 ~ 1.15 * 81: it is compressed by a relative ~1e-6, so its height is M / rho_s
    # with rho_s = 2/sqrt(3) the stress-free density of the module docstring
    height = theory._hydrostatic_height({"n": 8, "width": 4.0, "g": 1e-4})
    assert height == pytest.approx(2.0 / (2.0 / math.sqrt(3.0)), rel=1e-5)
    assert column.RHO_STRESS_FREE == 2.0 / math.sqrt(3.0)  # the density used above is the module's


def test_full_only_runs_and_checks_leave_quick_and_must_be_marked(tmp_path):
    from twoview.checks.schema import quick_case
    runs = BASE_RUNS + '\n[runs.big]\nengine = "reference"\nfull_only = true\n'
    text = case_text(runs=runs, checks=check_table("small") + check_table("large", runs='["big"]',
                                                                       full_only="true"))
    case = load_text(tmp_path, text)
    assert case.runs["big"].full_only and not case.runs["one"].full_only
    assert [c.full_only for c in case.checks] == [False, True]
    short = quick_case(case)
    assert "big" not in short.runs and [c.name for c in short.checks] == ["small"]
    assert short.groups == case.groups  # the sweep has no full_only member
    # a check that measures a full_only run must say so, or --quick would run it without its run
    msg = refused(tmp_path, case_text(runs=runs, checks=check_table("large", runs='["big"]')))
    assert "full_only" in msg and "big" in msg
    assert "full_only" in refused(tmp_path, case_text(runs=BASE_RUNS.replace('engine = "lammps"',
                                                                            'engine = "lammps"\nfull_only = 1', 1)))
