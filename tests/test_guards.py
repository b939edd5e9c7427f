"""The stability guard on every path: each scene on each engine, one rank and mpiexec -np 2, in the
thermostat phase and without it, and the RK4 driver on LAMMPS forces where the scene allows it, at a timestep
far beyond its stability limit ends `unstable`, exit 3, within seconds.  (The limits: the chain's w dt < 2.83 for RK4 and 2 for Verlet, w = 2 for unit springs, derived in
physics.linear_theory; the fluids' dt ~ 0.1 of a collision time; here dt is 3 to 1000 times the scene's own.)"""

import json
import subprocess
import sys
import time

import pytest

CASES = {
    "chain": ["chain", "--dt", "10"],
    "free-expansion": ["free-expansion", "--set", "n=1024", "--dt", "3"],
    "md-column-thermostat": ["md-column", "--set", "n=200", "--set", "width=10", "--set", "equilibration=20",
                             "--set", "collapse=0", "--dt", "0.3"],
    # a short thermostat phase (40 steps) that holds at dt = 0.05, then the collapse blows up (step 130 on the
    # reference): the guard of the phase after the control
    "md-column-collapse": ["md-column", "--set", "n=200", "--set", "width=10", "--set", "equilibration=2",
                           "--set", "collapse=40", "--dt", "0.05"],
    "spam-free-expansion": ["spam-free-expansion", "--set", "n=1024", "--dt", "6"],
    "sph-gas": ["sph-gas", "--set", "n=256", "--dt", "2"],
}
ENGINES = {"reference-rk4": ["--engine", "reference", "--integrator", "rk4"],
           "reference-verlet": ["--engine", "reference", "--integrator", "verlet"],
           "lammps": ["--engine", "lammps"],
           "lammps-np2": ["--engine", "lammps", "--np", "2"],
           "lammps-rk4-driver": ["--engine", "lammps", "--integrator", "rk4"]}


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("case", CASES)
def test_an_unstable_timestep_ends_unstable(tmp_path, case, engine):
    args = CASES[case] + ENGINES[engine]
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "twoview", "run", *args, "-q", "-o", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=120)
    wall = time.monotonic() - t0
    if r.returncode == 2 and "cannot run scene" in r.stderr:
        pytest.skip(r.stderr.strip())  # a combination the engine cannot express (refused before running)
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert (r.returncode, s["status"]) == (3, "unstable"), r.stderr
    # the status line, with any policy notes the CLI prints once at the end of the command around it
    assert any(ln.startswith("twoview: unstable: ") for ln in r.stderr.splitlines()) and "Traceback" not in r.stderr
    assert "smaller dt" in s["message"]
    assert 0 <= s["steps_completed"] <= s["steps"]  # the bad row may be the last one LAMMPS wrote
    if case == "md-column-collapse":  # it blew up after the thermostat phase (40 steps)
        assert int(s["message"].split(" by step ")[1].split()[0]) > 40 if " by step " in s["message"] else \
            s["steps_completed"] > 40, s["message"]
    assert wall < 60


def test_a_bounded_energy_error_is_ok_with_a_warning(tmp_path):
    # Two particles through Lucy's bounded potential: RK4 at dt = 5 cannot blow up (the energy can change by at
    # most the potential's range), but it drifts by 0.3 of the scale (measured), beyond the 1% warning level
    r = subprocess.run([sys.executable, "-m", "twoview", "run", "collision", "--engine", "reference",
                        "--integrator", "rk4", "--dt", "5", "-q", "-o", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=120)
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert (r.returncode, s["status"]) == (0, "ok"), r.stderr
    assert len(s["warnings"]) == 1 and "beyond the warning level 0.01" in s["warnings"][0]
    assert r.stderr == f"twoview: warning: {s['warnings'][0]}\n"
    drift = s["energy"]["max_abs_rel_error"]
    assert 0.01 < drift < 1.0 and f"up to {drift:.3g} of its scale" in s["warnings"][0]


def test_a_well_resolved_run_has_no_warning(tmp_path):
    r = subprocess.run([sys.executable, "-m", "twoview", "run", "collision", "--engine", "reference",
                        "-q", "-o", str(tmp_path / "o")], capture_output=True, text=True, timeout=120)
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert r.returncode == 0 and r.stderr == "" and "warnings" not in s


def test_lammps_sph_runs_are_watched_inside_their_one_run(tmp_path):
    # fix sph decks run as one `run N`: fix halt checks the energy every step inside it, so the run stops at
    # the first step beyond the bound instead of going on to non-finite coordinates (measured: step 5 of 167)
    r = subprocess.run([sys.executable, "-m", "twoview", "run", "sph-gas", "--engine", "lammps", "--set", "n=256",
                        "--dt", "0.6", "--time", "100", "-q", "-o", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=120)
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert (r.returncode, s["status"]) == (3, "unstable"), r.stderr
    log = (tmp_path / "o" / "log.lammps").read_text()
    assert "Fix halt condition for fix-id twv_halt met on step" in log
    assert s["steps_completed"] < 20 < s["steps"]


def test_a_bare_lmp_sph_deck_halts_and_collects_as_unstable(tmp_path):
    from twoview.engines.lammps.loader import executable

    d = tmp_path / "deck"
    r = subprocess.run([sys.executable, "-m", "twoview", "deck", "sph-gas", "--set", "n=256", "--dt", "0.6", "--time",
                        "100", "-o", str(d)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    subprocess.run([executable("lmp"), "-in", "in.lmp"], cwd=d, capture_output=True, timeout=120, check=True)
    r = subprocess.run([sys.executable, "-m", "twoview", "collect", str(d)], capture_output=True, text=True,
                       timeout=120)
    s = json.loads((d / "summary.json").read_text())
    assert (r.returncode, s["status"]) == (3, "unstable"), r.stderr


def test_mpiexec_thermostat_phase_is_judged_with_the_energy_the_control_removed(tmp_path):
    # dt = 0.045 holds through the lateral-less equilibration only because the rescaling hides the error;
    # E + the energy fix temp/rescale removed (control.csv) leaves the bound (measured: 4.5 of the scale)
    r = subprocess.run([sys.executable, "-m", "twoview", "run", "md-column", "--engine", "lammps", "--np", "2",
                        "--set", "n=200", "--set", "width=10", "--set", "equilibration=20", "--set", "collapse=0",
                        "--dt", "0.045", "-q", "-o", str(tmp_path / "o")], capture_output=True, text=True,
                       timeout=120)
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert (r.returncode, s["status"]) == (3, "unstable"), r.stderr
    assert s["message"].endswith("(E plus the energy the kinetic-energy control removed)")
    assert (tmp_path / "o" / "control.csv").read_text().startswith("step,removed\n0,0\n")
