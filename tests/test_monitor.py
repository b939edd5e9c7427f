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


# --- first_bad_row: which row sets E0 and the scale ----------------------------------------------------------------

# E = K + Phi = 2, 4, 8 with K0 = 3, Phi0 = -1: E0 = 2 and the scale max(|E0|, |K0| + |Phi0|) = max(2, 4) = 4.
# Row 1 changes E by 2 (half the scale, fine); row 2 by 6 = 1.5 scales (beyond the bound 1).
RISING = {"step": np.array([0, 10, 20]), "time": np.array([0.0, 1.0, 2.0]), "ke": np.array([3.0, 1.0, 2.0]),
          "pe": np.array([-1.0, 3.0, 6.0]), "etotal": np.array([2.0, 4.0, 8.0])}


def test_first_bad_row_measures_from_the_first_row_and_its_scale():
    # the exact message of check_energy for step 20: jump 6/4 = 1.5, bound 1, dt 0.25.  A reading that took E0,
    # K0 or Phi0 from row 1 gives jump 4/4 = 1 (E0 = 4: at the bound, accepted), 6/2 = 3 (scale 1 + 1 from K1)
    # or 6/6 = 1 (scale 3 + 3 from Phi1: accepted): each differs from this line
    assert first_bad_row(RISING, 0.25) == ("the total energy changed by 1.5 of its scale by step 20 (bound 1): "
                                           "the integration is unstable; try a smaller dt (now 0.25)")


def test_first_bad_row_of_a_single_row_run_still_checks_that_row():
    # one row is a run: if its energy is not finite that is reported, the exact text of check_energy at step 0
    one = {"step": np.array([0]), "time": np.array([0.0]), "ke": np.array([1.0]), "pe": np.array([np.inf]),
           "etotal": np.array([np.inf])}
    assert first_bad_row(one, 0.5) == ("the total energy became non-finite at step 0: the integration is unstable; "
                                       "try a smaller dt (now 0.5)")
    # and a run without rows has nothing to report
    assert first_bad_row({k: v[:0] for k, v in RISING.items()}, 0.5) is None


# --- Progress: the line format, a terminal, and the tenths of a long run --------------------------------------------

class FakeClock:
    """A stand-in for the time module: perf_counter returns ``now``, which the test sets."""

    def __init__(self):
        self.now = 0.0

    def perf_counter(self):
        return self.now


class Terminal(io.StringIO):
    """A stream that says it is a terminal; counts flushes."""

    def __init__(self):
        super().__init__()
        self.flushes = 0

    def isatty(self):
        return True

    def flush(self):
        self.flushes += 1
        super().flush()


@pytest.fixture
def clock(monkeypatch):
    import twoview.monitor as monitor

    fake = FakeClock()
    monkeypatch.setattr(monitor, "time", fake)
    return fake


def test_progress_on_a_terminal_redraws_at_most_every_fifth_of_a_second(clock):
    out = Terminal()
    bar = Progress("bar", 10, stream=out)  # started at t = 0
    assert bar.tty  # isatty() says True: the terminal path
    expected = []
    # (time, step, drawn?): the first update always draws; later ones once 0.2 s (inclusive) have passed since
    # the last drawing, and the last step always.  Times are exact in binary where the 0.2 boundary is probed.
    for t, step, drawn in [(0.0, 0, True), (0.1, 1, False), (0.2, 2, True), (0.7, 3, True), (0.75, 4, False),
                           (0.8, 10, True)]:
        clock.now = t
        bar.update(step)
        if drawn:
            # "\r" returns to the start of the line; the format of the class docstring: label, two spaces,
            # "step i/total", the percentage in 3 columns, two spaces, the elapsed seconds to 0.1
            expected.append(f"\rbar  step {step}/10 ({10 * step:3d}%)  {t:.1f} s")
        assert out.getvalue() == "".join(expected), (t, step)  # drawn exactly when due, nothing else
    assert out.flushes == len(expected)  # each drawing is flushed at once
    bar.done()
    # done ends the redrawn line with one newline
    assert out.getvalue() == "".join(expected) + "\n"
    assert out.getvalue().endswith("\rbar  step 10/10 (100%)  0.8 s\n")  # the last drawing, written out once


def test_progress_to_a_log_prints_tenths_of_a_long_run_and_the_final_line(clock):
    out = io.StringIO()  # not a terminal
    bar = Progress("run", 100, stream=out)
    printed = []
    # a tenth is printed when the run has taken more than 2 s (exclusive) and the tenth int(10 step/total) is
    # higher than the last one printed; the final step is always printed
    for t, step, shown in [(0.0, 0, False),    # tenth 0, but only 0 s in
                           (1.0, 10, False),   # tenth 1, 1 s
                           (2.0, 15, False),   # tenth 1, exactly 2 s: not more than 2
                           (2.5, 20, True),    # tenth 2, 2.5 s: printed
                           (3.0, 25, False),   # still tenth 2: already printed
                           (3.5, 90, True),    # tenth 9
                           (3.75, 91, False),  # int(9.1) = 9 again (int(11 * 0.91) would be 10)
                           (4.0, 100, True)]:  # the end
        clock.now = t
        bar.update(step)
        if shown:
            printed.append(f"run  step {step}/100 ({step:3d}%)  {t:.1f} s\n")
        assert out.getvalue() == "".join(printed), (t, step)  # printed exactly when due, nothing else
    assert printed[0] == "run  step 20/100 ( 20%)  2.5 s\n"  # the format written out once
    bar.done()
    assert out.getvalue() == "".join(printed)  # done adds nothing to a log


def test_progress_clamps_the_fraction_and_the_total(clock):
    out = io.StringIO()
    # a step past the total (a run extended beyond its plan) reads 100%, not 150%
    Progress("x", 100, stream=out).update(150)
    # the final line (step >= total) at 0 s
    assert out.getvalue() == "x  step 150/100 (100%)  0.0 s\n"
    # a total below one is taken as one: step 1 of 1 is the end of the run
    for total in (0, 1):
        out = io.StringIO()
        Progress("y", total, stream=out).update(1)
        # total 1: the final line, 100%
        assert out.getvalue() == "y  step 1/1 (100%)  0.0 s\n"


def test_progress_done_writes_only_to_an_enabled_terminal(clock):
    term = Terminal()
    bar = Progress("off", 10, enabled=False, stream=term)
    bar.update(10)
    bar.done()
    assert term.getvalue() == ""  # disabled: silent on a terminal too
    log = io.StringIO()
    bar = Progress("log", 10, stream=log)
    bar.update(10)
    bar.done()
    assert log.getvalue() == "log  step 10/10 (100%)  0.0 s\n"  # the final line, and no extra newline


def test_progress_treats_a_stream_without_isatty_as_a_log(clock):
    class Sink:
        def __init__(self):
            self.text = ""

        def write(self, s):
            self.text += s

        def flush(self):
            pass

    sink = Sink()
    bar = Progress("s", 4, stream=sink)
    assert bar.tty is False  # no isatty method: not a terminal
    bar.update(1)  # a log prints nothing early in a short run
    bar.update(4)
    assert sink.text == "s  step 4/4 (100%)  0.0 s\n"  # only the final line


def thermo_rows(steps, ke, pe):
    steps, ke, pe = (np.asarray(a, float) for a in (steps, ke, pe))
    return {"step": steps.astype(np.int64), "ke": ke, "pe": pe, "etotal": ke + pe}


def test_energy_warning_level_and_reference_row():
    from twoview.monitor import ENERGY_WARNING_LEVEL, energy_warning

    assert ENERGY_WARNING_LEVEL == 0.01
    # E = 10, 10.1, 9.95 with K0 = 6, Phi0 = 4: scale max(|E0|, |K0| + |Phi0|) = 10, worst |E - E0| / 10 = 0.01:
    # at the level exactly, no warning (the level is exceeded only strictly)
    th = thermo_rows([0, 1, 2], [6.0, 6.1, 5.95], [4.0, 4.0, 4.0])
    assert energy_warning(th) is None
    th = thermo_rows([0, 1, 2], [6.0, 6.2, 5.95], [4.0, 4.0, 4.0])  # 0.02
    w = energy_warning(th)
    assert w == ("the total energy drifted by up to 0.02 of its scale, beyond the warning level 0.01: the results "
                 "carry that much integration error; a smaller dt reduces it")
    # a drift below E0 counts as much as one above
    assert "up to 0.03 of" in energy_warning(thermo_rows([0, 1], [6.0, 5.7], [4.0, 4.0]))
    # from_step: the rows before it (a thermostat acting) are left out and the row at it is the reference;
    # E = -4, -3.8, -3.7 from step 10 with K0 = 1, Phi0 = -5 there: scale max(|-4|, 1 + 5) = 6, worst 0.3 / 6
    th = thermo_rows([0, 5, 10, 15, 20], [50.0, 80.0, 1.0, 1.4, 1.6], [-5.0, -5.0, -5.0, -5.2, -5.3])
    w = energy_warning(th, from_step=10)
    assert w.startswith("the total energy drifted by up to 0.05 of its scale after step 10 (the kinetic-energy "
                        "control acts before it), beyond")
    assert energy_warning(th, from_step=20) is None  # one row: nothing to compare
    # reference row at 15: E -3.8, K 1.4, Phi -5.2, scale max(3.8, 1.4 + 5.2) = 6.6; worst 0.1 / 6.6 = 0.0152
    assert "up to 0.0152 of" in energy_warning(th, from_step=15)


def test_overall_estimates_the_time_left_from_the_work_done(monkeypatch):
    import io

    import twoview.monitor as monitor

    times = [100.0, 100.0, 102.0]  # construction, run 1 starts at once, run 2 after 2 s (then it stays there)
    monkeypatch.setattr(monitor.time, "perf_counter", lambda: times.pop(0) if len(times) > 1 else times[0])
    out = io.StringIO()
    bar = monitor.Overall("validate x", [1, 3], stream=out)
    bar.start(0, "a")
    bar.start(1, "b")
    first, second = out.getvalue().splitlines()
    assert first.endswith("run 1 of 2: a; the time left is known after the first run")
    # a quarter of the weight took 2 s: the other three quarters take 3 x 2 = 6 s
    assert second == "validate x [##--------] run 2 of 2: b; 2.0 s elapsed, about 6.0 s left"
    silent = io.StringIO()
    monitor.Overall("validate x", [1, 3], enabled=False, stream=silent).start(0, "a")
    monitor.Overall("validate x", [5], stream=silent).start(0, "a")  # one run: its own progress line is enough
    assert silent.getvalue() == ""
