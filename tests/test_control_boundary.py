"""The energy after a kinetic-energy control is measured at the control's last step on every LAMMPS path,
whatever the thermo cadence: never from the first thermo row after it, which may come after a blow-up."""

import json
import subprocess
import sys

import pytest

from twoview.engines.lammps.commands import control_boundary_print
from twoview.engines.lammps.execute import ThermoWatch

HEADER = "step,time,ke,pe,etotal\n"


def _row(step, ke, pe):
    return f"{step},{step},{ke!r},{pe!r},{ke + pe!r}\n"


def _watch(tmp_path, thermo_rows, control_rows, watch_from):
    (tmp_path / "thermo.csv").write_text(HEADER + "".join(thermo_rows))
    (tmp_path / "control.csv").write_text("step,removed\n" + "".join(control_rows))
    return ThermoWatch(tmp_path / "thermo.csv", 1.0, watch_from, tmp_path / "control.csv")


def test_a_blow_up_after_the_control_is_judged_against_the_energy_at_its_last_step(tmp_path):
    # control ends at step 5 with E = 100 (K 40, Phi 60: scale 100); the next row, at step 20, holds E = 250:
    # |250 - 100| / 100 = 1.5 scales, beyond the bound 1.  Taking the reference from that row (the old watch)
    # would give 0 and miss it.
    w = _watch(tmp_path, [_row(0, 50.0, 60.0), _row(20, 190.0, 60.0)],
               ["0,0\n", "5,10,40,60,100\n"], watch_from=5)
    bad = w.poll()
    assert bad is not None and "changed by 1.5 of its scale by step 20" in bad


def test_rows_after_the_control_wait_for_its_energy_and_a_missing_one_is_said(tmp_path):
    w = _watch(tmp_path, [_row(0, 50.0, 60.0), _row(20, 190.0, 60.0)], ["0,0\n"], watch_from=5)
    assert w.poll() is None  # nothing to judge row 20 against yet
    assert "was not recorded" in w.unjudged()
    with open(tmp_path / "control.csv", "a") as fh:
        fh.write("5,10,40,60,100\n")  # the row the deck prints where the control phase's run ends
    assert "by step 20" in w.poll() and w.unjudged() is None


def test_within_the_control_e_plus_the_removed_energy_is_judged_at_its_last_step(tmp_path):
    # rows at 0 only (cadence 20), control ends at step 15 = the last step: the final control row holds
    # E = 90 and removed = 150, so E + removed = 240 against E0 = 110 (scale 110): 1.18 scales
    w = _watch(tmp_path, [_row(0, 50.0, 60.0), _row(15, 30.0, 60.0)], ["0,0\n", "15,150,30,60,90\n"],
               watch_from=30)
    bad = w.poll()
    assert bad is not None and "by step 15" in bad and "kinetic-energy control removed" in bad


def test_a_steady_control_phase_is_not_flagged(tmp_path):
    # E + removed constant (110) during the control, E constant (100) after it: nothing to report
    w = _watch(tmp_path, [_row(0, 50.0, 60.0), _row(3, 45.0, 60.0), _row(9, 40.0, 60.0)],
               ["0,0\n", "3,5\n", "5,10,40,60,100\n"], watch_from=5)
    assert w.poll() is None and w.unjudged() is None


def test_the_decks_print_the_energy_where_the_control_ends():
    from twoview.engines.lammps.deck import write_deck
    from twoview.scenes import load_scene

    scene = load_scene("md-column", sets=["n=200", "width=10", "equilibration=0.05", "collapse=0.1"],
                       overrides={"dt": 0.01, "integrator": "verlet", "thermo_every": 3})
    text = write_deck(scene).text.splitlines()
    boundary = control_boundary_print("twv_kin")
    k = text.index(boundary)
    assert text[k - 1] == "run 5" and text[k + 1] == "unfix twv_control"  # at step 5, before the control goes
    assert boundary not in text[k + 1:]
    whole = load_scene("md-column", sets=["n=200", "width=10", "equilibration=0.1", "collapse=0"],
                       overrides={"dt": 0.01, "integrator": "verlet", "thermo_every": 3})
    assert control_boundary_print("twv_kin") in write_deck(whole).after  # the run ends under the control


def _run(tmp_path, *args):
    r = subprocess.run([sys.executable, "-m", "twoview", "run", *args, "-q", "-o", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=300, cwd=tmp_path)
    return r, json.loads((tmp_path / "o" / "summary.json").read_text())


# the reproducers: E 238 -> 552745 by step 25, reported ok when judged from the row at step 20
BLOW_UPS = {
    "control-to-the-end": ["--dt", "2", "--set", "equilibration=30", "--set", "collapse=0"],
    "control-then-free": ["--dt", "1", "--set", "equilibration=5", "--set", "collapse=20"],
}


@pytest.mark.parametrize("ranks", ["1", "2"])
@pytest.mark.parametrize("case", BLOW_UPS)
def test_spam_column_blow_ups_at_the_default_cadence_are_unstable(tmp_path, case, ranks):
    pytest.importorskip("lammps")
    r, s = _run(tmp_path, "spam-column", "--engine", "lammps", "--np", ranks, *BLOW_UPS[case])
    assert (r.returncode, s["status"]) == (3, "unstable"), r.stderr
    assert s["outputs"]["thermo_every"] == 20  # rows at 0, 20 and the last: the control's end is between them


@pytest.mark.parametrize("ranks", ["1", "2"])
def test_a_stable_controlled_run_at_a_cadence_off_the_boundary_stays_ok(tmp_path, ranks):
    # the control ends at step 20 (equilibration 0.1 / dt 0.005), rows every 7: 20 is not a row
    pytest.importorskip("lammps")
    r, s = _run(tmp_path, "md-column", "--set", "n=200", "--set", "width=10", "--set", "equilibration=0.1",
                "--set", "collapse=0.2", "--dt", "0.005", "--engine", "lammps", "--np", ranks,
                "--thermo-every", "7")
    assert (r.returncode, s["status"]) == (0, "ok"), r.stderr
    assert s["energy_after_control"]["from_step"] == 20
    rows = (tmp_path / "o" / "control.csv").read_text().splitlines()
    assert any(ln.startswith("20,") and len(ln.split(",")) == 5 for ln in rows)  # the record at step 20
