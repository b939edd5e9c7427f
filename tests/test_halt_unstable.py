"""A blow-up stopped inside LAMMPS (fix halt of the SPH and solid decks, run under mpiexec) or by lost atoms in
the RK4 driver ends `unstable`, exit 3, with the step and the reason: never `interrupted` or `error`."""

import json
import re
import subprocess
import sys

import pytest

from twoview.engines.lammps.execute import halt_step


def test_halt_step_reads_lammps_fix_halt_line(tmp_path):
    # the line LAMMPS's FixHalt::end_of_step prints (src/fix_halt.cpp) with message yes
    (tmp_path / "log.lammps").write_text("Step Temp\n0 1\nFix halt condition for fix-id twv_halt met on step 7 "
                                         "with value 0\nLoop time of 0.1 on 2 procs for 7 steps\n")
    assert halt_step(tmp_path) == 7
    (tmp_path / "log.lammps").write_text("Fix halt condition for fix-id other met on step 7 with value 0\n")
    assert halt_step(tmp_path) is None  # only the deck's own energy watch
    (tmp_path / "log.lammps").unlink()
    assert halt_step(tmp_path) is None


def _run(tmp_path, *args):
    r = subprocess.run([sys.executable, "-m", "twoview", "run", *args, "-q", "-o", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=300, cwd=tmp_path)
    return r, json.loads((tmp_path / "o" / "summary.json").read_text())


# the SPH decks run under mpiexec in a fresh lmp (shock-tube always: its viscosity caveat); --np 2 for the rest
HALTED = {
    "shock-tube": ["shock-tube", "--dt", "5", "--set", "x_min=-50", "--set", "x_max=75", "--steps", "100"],
    "sph-gas-np2": ["sph-gas", "--set", "n=256", "--dt", "2", "--steps", "40", "--np", "2", "--thermo-every", "10"],
    "solid-block-np2": ["solid-block", "--set", "size=32", "--dt", "0.5", "--steps", "40", "--np", "2",
                        "--thermo-every", "10"],
}


@pytest.mark.parametrize("case", HALTED)
def test_a_run_stopped_by_fix_halt_under_mpiexec_is_unstable(tmp_path, case):
    pytest.importorskip("lammps")
    r, s = _run(tmp_path, *HALTED[case], "--engine", "lammps")
    assert (r.returncode, s["status"]) == (3, "unstable"), r.stderr
    log = (tmp_path / "o" / "log.lammps").read_text()
    at = int(re.search(r"fix-id twv_halt met on step (\d+)", log)[1])  # LAMMPS's own word on where it stopped
    assert f"stopped the run at step {at}:" in s["message"] and "smaller dt" in s["message"]


def test_lost_atoms_in_the_rk4_driver_are_unstable(tmp_path):
    pytest.importorskip("lammps")
    r, s = _run(tmp_path, "free-expansion", "--set", "n=256", "--engine", "lammps", "--integrator", "rk4",
                "--dt", "50", "--steps", "20")
    assert (r.returncode, s["status"]) == (3, "unstable"), r.stderr
    assert re.search(r"LAMMPS lost \d+ of 256 atoms during RK4 step 1", s["message"]), s["message"]
    assert "smaller dt" in s["message"]
