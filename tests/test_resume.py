"""Checkpoints and resume on the reference engine: a run stopped by SIGINT, SIGTERM or SIGKILL continues with
`twoview resume` to outputs equal, bit for bit, to those of the uninterrupted run."""

import json
import signal
import subprocess
import sys
import time

import pytest

from test_faults import processes_in, staging, start, wait_for

# chain: 40000 RK4 steps (a few seconds); md-column: thermostat, release and collapse; spam: smooth particles
CASES = {
    "chain-rk4": ["chain", "--set", "mode=all", "--dt", "0.01", "--time", "160"],
    "md-column-verlet": ["md-column", "--set", "n=200", "--set", "width=10", "--set", "equilibration=8",
                         "--set", "collapse=8", "--integrator", "verlet", "--dt", "0.005"],
    "spam-verlet-viscous": ["sph-gas", "--set", "n=256", "--dt", "0.005", "--time", "10"],
}


def twoview(*args, cwd):
    return subprocess.run([sys.executable, "-m", "twoview", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=600, stdin=subprocess.DEVNULL)


def checkpointed(tmp_path):
    return any((d / "checkpoint.npz").is_file() for d in staging(tmp_path))


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL])
@pytest.mark.parametrize("case", CASES)
def test_resume_equals_the_uninterrupted_run(tmp_path, case, sig):
    args = CASES[case] + ["--engine", "reference", "-q"]
    whole = twoview("run", *args, "-o", str(tmp_path / "whole"), cwd=tmp_path)
    assert whole.returncode == 0, whole.stderr
    proc = start("run", *args, "--checkpoint-every", "50", "-o", str(tmp_path / "o"), cwd=tmp_path)
    try:
        assert wait_for(lambda: checkpointed(tmp_path), 120), "no checkpoint was written"
        time.sleep(0.05)  # stop it between checkpoints, well before the end (the md-column run takes ~0.4 s)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    if sig == signal.SIGKILL:
        assert proc.returncode == -9
    else:
        assert proc.returncode == (130 if sig == signal.SIGINT else 143), err
        assert f"continue the run with: twoview resume {tmp_path / 'o'}" in err
    assert not (tmp_path / "o").exists() and len(staging(tmp_path)) == 1
    assert wait_for(lambda: processes_in(tmp_path) == [], 10)
    # a new run to the same output would lose the stopped one: it refuses and names resume
    again = twoview("run", *args, "-o", str(tmp_path / "o"), cwd=tmp_path)
    assert again.returncode == 2 and "twoview resume" in again.stderr
    r = twoview("resume", str(tmp_path / "o"), "-q", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert staging(tmp_path) == [] and not (tmp_path / ".o.lock").exists()
    for name in ("thermo.csv", "traj.dump", "scene.toml"):
        assert (tmp_path / "o" / name).read_bytes() == (tmp_path / "whole" / name).read_bytes(), name
    a = json.loads((tmp_path / "whole" / "summary.json").read_text())
    b = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert b["status"] == "ok" and 0 < b["resumed_from_step"] < b["steps"]
    assert b["force_evaluations"] == a["force_evaluations"] and b["observables"] == a["observables"]
    assert b["energy"] == a["energy"]
    assert not (tmp_path / "o" / "checkpoint.npz").exists()
    assert twoview("check", str(tmp_path / "o"), cwd=tmp_path).returncode == 0


LAMMPS_CASES = {
    # bonds only: the restart's setup changes no sum, so the resumed run is the uninterrupted one bit for bit
    "chain": (["chain", "--set", "mode=all", "--dt", "0.04", "--time", "8000", "--thermo-every", "10",
               "--dump-every", "1000"], 0.0),
    # a pair potential: the restart's setup rebuilds the neighbour list, and the force sums change in the last
    # bit at each checkpoint; measured max |dx| 7.4e-13 after 100 steps of this fluid (Lyapunov growth ~0.3 per
    # unit time, derived in issue 3); over at most 4000 steps (t = 200) growth exp(0.35 * 200) would saturate,
    # so the run is kept to t = 40 and the bound is 1e-6
    "free-expansion": (["free-expansion", "--set", "n=1024", "--integrator", "verlet", "--dt", "0.05", "--time",
                        "40", "--dump-every", "100"], 1e-6),
}


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
@pytest.mark.parametrize("case", LAMMPS_CASES)
def test_lammps_resume(tmp_path, case, sig):
    from twoview.comparison import compare_runs

    args, bound = LAMMPS_CASES[case]
    args = args + ["--engine", "lammps", "-q"]
    whole = twoview("run", *args, "-o", str(tmp_path / "whole"), cwd=tmp_path)
    assert whole.returncode == 0, whole.stderr
    every = "2000" if case == "chain" else "100"
    proc = start("run", *args, "--checkpoint-every", every, "-o", str(tmp_path / "o"), cwd=tmp_path)
    try:
        assert wait_for(lambda: any((d / "checkpoint.json").is_file() for d in staging(tmp_path)), 120)
        time.sleep(0.2)
        proc.send_signal(sig)
        proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert not (tmp_path / "o").exists() and len(staging(tmp_path)) == 1
    r = twoview("resume", str(tmp_path / "o"), "-q", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert staging(tmp_path) == []
    b = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert b["status"] == "ok" and b["resumed_from_step"] > 0, b["message"]
    if bound == 0.0:
        for name in ("thermo.csv", "traj.dump"):
            assert (tmp_path / "o" / name).read_bytes() == (tmp_path / "whole" / name).read_bytes(), name
    else:
        rec, _ = compare_runs(tmp_path / "whole", tmp_path / "o")
        assert rec["n_frames_compared"] == 9 and rec["max_position_difference"] < bound  # frames 0, 100, .., 800
    assert twoview("check", str(tmp_path / "o"), cwd=tmp_path).returncode == 0


def test_lammps_checkpoints_are_refused_where_they_cannot_be_written(tmp_path):
    r = twoview("run", "chain", "--engine", "lammps", "--np", "2", "--checkpoint-every", "10", "-o",
                str(tmp_path / "o"), cwd=tmp_path)
    assert r.returncode == 2 and "run without --np" in r.stderr
    r = twoview("run", "sph-gas", "--engine", "lammps", "--checkpoint-every", "10", "-o", str(tmp_path / "o"),
                cwd=tmp_path)
    assert r.returncode == 2 and "not available for LAMMPS SPH decks" in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_resume_without_a_stopped_run(tmp_path):
    r = twoview("resume", str(tmp_path / "nothing"), cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.startswith("twoview: error: there is no stopped run to")
