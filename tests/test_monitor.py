"""The stability watch and the one energy-error definition (twoview.monitor), and the progress line."""

import io
import math

import numpy as np
import pytest

from twoview.monitor import (ENERGY_JUMP_BOUND, Progress, check_energy, energy_scale, first_bad_row,
                             relative_energy_error)
from twoview.rundir import energy_record


def test_energy_scale_is_the_larger_of_e0_and_the_parts():
    # max(|E0|, |K0| + |Phi0|): |E0| when both parts are positive (the chain), the parts' sum when they cancel.
    assert energy_scale(3.0, 1.0, 2.0) == 3.0
    assert energy_scale(0.1, 5.0, -4.9) == pytest.approx(9.9, rel=1e-15)
    assert energy_scale(-7.0, 1.0, -8.0) == 9.0
    assert energy_scale(0.0, 0.0, 0.0) == 1.0  # nothing to compare with: absolute errors
    assert relative_energy_error(10.5, 10.0, 2.0) == 0.25


def test_the_guard_measures_jumps_against_that_scale():
    assert ENERGY_JUMP_BOUND == 1.0
    # E0 = 0.1 from K0 = 5 and Phi0 = -4.9: a change of 5 is 50 times |E0| but half the scale, so not a blow-up ...
    scale = energy_scale(0.1, 5.0, -4.9)
    assert check_energy(10, 5.1, 0.1, scale, 0.01) is None
    # ... while a change just beyond the scale is, and the message says where and what to try.
    bad = check_energy(10, 0.1 + 9.9 * (1 + 1e-9), 0.1, scale, 0.01)
    assert bad is not None and "step 10" in bad and "smaller dt" in bad and "(now 0.01)" in bad
    assert check_energy(10, 0.1 + 9.9, 0.1, scale, 0.01) is None  # exactly at the bound: still accepted
    assert check_energy(10, 0.1 - 9.9 * 1.01, 0.1, scale, 0.01) is not None  # losses count as much as gains
    for x in (math.nan, math.inf, -math.inf):
        assert "non-finite" in check_energy(3, x, 0.1, scale, 0.01)


def test_first_bad_row_and_the_energy_record_use_the_same_definition():
    thermo = {"step": np.array([0, 1, 2, 3]), "time": np.array([0.0, 0.1, 0.2, 0.3]),
              "ke": np.array([5.0, 5.0, 5.0, 5.0]), "pe": np.array([-4.9, -4.0, 20.0, 30.0])}
    thermo["etotal"] = thermo["ke"] + thermo["pe"]
    # Scale 9.9: row 1 changes E by 0.9 (fine), row 2 by 24.9 (> 9.9): the first bad row is step 2.
    assert "step 2" in first_bad_row(thermo, 0.1)
    rec = energy_record(thermo)
    assert rec["scale"] == pytest.approx(9.9) and rec["final_rel_error"] == pytest.approx(34.9 / 9.9)
    assert rec["max_abs_rel_error"] == pytest.approx(34.9 / 9.9)
    calm = {k: v[:2] for k, v in thermo.items()}
    assert first_bad_row(calm, 0.1) is None and energy_record(calm)["max_abs_rel_error"] == pytest.approx(0.9 / 9.9)


def test_progress_prints_the_final_line_to_a_log():
    out = io.StringIO()
    bar = Progress("reference/rk4 chain", 100, stream=out)
    bar.update(50)  # quick run, not a terminal: nothing until the end
    assert out.getvalue() == ""
    bar.update(100)
    bar.done()
    assert out.getvalue().startswith("reference/rk4 chain  step 100/100 (100%)")
    quiet = io.StringIO()
    Progress("x", 10, enabled=False, stream=quiet).update(10)
    assert quiet.getvalue() == ""
