"""Validation cases refuse checks that cannot fail (negative or vacuous tolerances and allowances, bounds beyond
any measured value) and rank counts no case needs, each with one line naming the key."""

from pathlib import Path

import pytest

import twoview.scenes  # noqa: F401  (registers the scene measurements)
from twoview.checks.kinds import passes
from twoview.checks.schema import LIMIT_CEILING, load_case
from twoview.errors import InputError

RUNS = """scene = "chain"
[runs.a]
engine = "reference"
steps = 10
[runs.l]
engine = "lammps"
steps = 10
"""


def case(tmp_path, check="", run=""):
    text = RUNS + run + '\n[checks.c]\nmeasure = "energy"\nruns = ["a"]\nargs = { key = "final" }\nsource = "s"\n' + check
    path = tmp_path / "case.toml"
    path.write_text(text)
    return load_case(path)


def refused(tmp_path, **kw) -> str:
    with pytest.raises(InputError) as err:
        case(tmp_path, **kw)
    msg = str(err.value)
    assert len(msg.splitlines()) == 1 and msg.startswith("case.toml [")
    return msg


@pytest.mark.parametrize("check,words", [
    ('expected = 1.0\ntolerance = 0.1\nallowance = { sigma = -3.0 }\n', "allowance sigma = -3.0 must be from 0"),
    ('expected = 1.0\ntolerance = 0.1\nallowance = { sigma = 1e300 }\n', "allowance sigma = 1e+300 must be from 0"),
    ('expected = 0.0\ntolerance = 1e300\n', "tolerance = 1e+300 sets a limit beyond 1e+12"),
    ('expected = 1e300\ncompare = "upper"\n', "expected = 1e+300 sets a limit beyond 1e+12"),
    ('expected = 0.5\ncompare = "lower"\ntolerance = 1e300\n', "tolerance = 1e+300 sets a limit beyond"),
    ('expected = [-1e300, 1e300]\ncompare = "range"\n', "expected = [-1e+300, 1e+300] sets a limit beyond"),
    ('expected = 2.0\ncompare = "relative"\ntolerance = 1.0\n', "tolerance = 1.0 of a relative comparison must be "
                                                               "below 1"),
    ('expected = 2.0\ntolerance = 2.0\n', "tolerance = 2.0 must be below |expected| = 2.0"),
    ('theory = "chain_verlet_max_rel_error"\ncompare = "relative"\ntolerance = 5.0\n', "relative comparison must be "
                                                                                     "below 1"),
    ('expected = 1.0\ntolerance = -0.1\n', "tolerance must be >= 0"),
])
def test_a_check_that_cannot_fail_is_refused_naming_the_key(tmp_path, check, words):
    msg = refused(tmp_path, check=check)
    assert "[checks.c]" in msg and words in msg, msg


def test_what_the_rules_refuse_would_pass_a_value_of_nothing():
    # the reason for each rule, by the comparison kinds themselves: the refused limits pass 0 (a measurement
    # that found nothing) or any value at all
    assert passes("relative", 0.0, 2.0, tolerance=1.0)
    assert passes("absolute", 0.0, 2.0, tolerance=2.0)
    assert passes("upper", 1e11, 1e300) and passes("absolute", -1e200, 0.0, tolerance=1e300)
    # ... while the tightest accepted ones do not
    assert not passes("relative", 0.0, 2.0, tolerance=0.999)
    assert not passes("absolute", 0.0, 2.0, tolerance=1.999)
    assert not passes("upper", 2 * LIMIT_CEILING, LIMIT_CEILING)


def test_limits_just_inside_the_rules_load(tmp_path):
    (c,) = case(tmp_path, check='expected = 2.0\ncompare = "relative"\ntolerance = 0.999\n').checks
    assert c.tolerance == 0.999
    (c,) = case(tmp_path, check=f'expected = {LIMIT_CEILING!r}\ncompare = "upper"\n').checks
    assert c.expected == LIMIT_CEILING
    (c,) = case(tmp_path, check='expected = 0.0\ntolerance = 0.1\nallowance = { sigma = 0.0 }\n').checks
    assert c.allowance == {"sigma": 0.0}


@pytest.mark.parametrize("run,words", [
    ('ranks = 999\n', "ranks must be from 1 to 64"),
    ('ranks = 0\n', "ranks must be from 1 to 64"),
    ('ranks = 2.0\n', "ranks must be an integer, got 2.0"),
    ('ranks = "2"\n', "ranks must be an integer, got '2'"),
    ('ranks = true\n', "ranks must be an integer, got True"),
])
def test_ranks_of_a_run_are_bounded_and_typed(tmp_path, run, words):
    msg = refused(tmp_path, check="expected = 1.0\ntolerance = 0.1\n", run="[runs.x]\nengine = \"lammps\"\n" + run)
    assert "[runs.x]" in msg and words in msg, msg


def test_ranks_of_a_reference_run_are_refused(tmp_path):
    msg = refused(tmp_path, check="expected = 1.0\ntolerance = 0.1\n", run='[runs.x]\nengine = "reference"\nranks = 2\n')
    assert "ranks = 2 applies to the lammps engine only" in msg


@pytest.mark.parametrize("key,value", [("steps", "-5"), ("steps", "0"), ("dump_every", "0"), ("thermo_every", "-1"),
                                       ("time", "-1.0"), ("steps", '"10"'), ("time", "true")])
def test_run_settings_are_positive_numbers(tmp_path, key, value):
    msg = refused(tmp_path, check="expected = 1.0\ntolerance = 0.1\n",
                  run=f'[runs.x]\nengine = "reference"\n{key} = {value}\n')
    assert f"[runs.x]: {key} must be" in msg


@pytest.mark.parametrize("key,value", [("tolerance", '"0.1"'), ("tolerance", "true"), ("expected", '"1.0"'),
                                       ("expected", "false")])
def test_check_numbers_are_never_strings_or_booleans(tmp_path, key, value):
    lines = {"expected": "1.0", "tolerance": "0.1", key: value}
    msg = refused(tmp_path, check="".join(f"{k} = {v}\n" for k, v in lines.items()))
    assert f"{key} must be a number, got" in msg


def test_every_shipped_case_loads():
    cases = sorted((Path(__file__).resolve().parents[1] / "validation").glob("*.toml"))
    assert len(cases) >= 9
    for path in cases:
        assert load_case(path).checks


def test_an_integer_beyond_the_floats_is_refused_not_a_traceback(tmp_path):
    msg = refused(tmp_path, check=f"expected = {10 ** 400}\ntolerance = 0.1\n")
    assert "expected must be a number" in msg and "characters" in msg  # shortened to one line
