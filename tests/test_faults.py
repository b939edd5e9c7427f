"""Process control: SIGINT, SIGTERM and SIGKILL of twoview during a run leave no process behind and nothing
under the output name; a second run to the same output refuses at once; --np is bounded by the cores."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

LONG = ["--integrator", "verlet", "--dt", "0.01", "--time", "1e5"]  # 10^7 steps: minutes, never finishes here


def _as_from_a_terminal():
    # a process started with SIGINT ignored (a background job of a script, a test runner) keeps ignoring it,
    # as Python and the shell convention have it; a terminal's foreground job has the default action
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start(*args, cwd):
    return subprocess.Popen([sys.executable, "-m", "twoview", *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL,
                            preexec_fn=_as_from_a_terminal)


def wait_for(cond, timeout=60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(0.05)
    return False


def staging(tmp_path, name="o"):
    return list(tmp_path.glob(f".{name}.partial-*"))


def running(tmp_path, name="o"):
    """The run has written thermo rows into its staging folder."""
    return any((d / "thermo.csv").is_file() and (d / "thermo.csv").stat().st_size > 200
               for d in staging(tmp_path, name))


def processes_in(path: Path) -> list[int]:
    """Live processes whose working directory lies under ``path`` (also a deleted one)."""
    out = []
    for p in Path("/proc").iterdir():
        if not p.name.isdigit():
            continue
        try:
            cwd = os.readlink(p / "cwd")
            state = (p / "stat").read_text().split(") ")[1].split()[0]
        except OSError:
            continue
        if cwd.startswith(str(path)) and state != "Z":
            out.append(int(p.name))
    return out


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
@pytest.mark.parametrize("engine", ["reference", "lammps", "lammps-np2"])
def test_a_signal_stops_the_run_and_leaves_nothing(tmp_path, sig, code, engine):
    extra = {"reference": ["--engine", "reference"], "lammps": ["--engine", "lammps"],
             "lammps-np2": ["--engine", "lammps", "--np", "2"]}[engine]
    proc = start("run", "chain", *extra, *LONG, "-q", "-o", str(tmp_path / "o"), cwd=tmp_path)
    try:
        assert wait_for(lambda: running(tmp_path)), "the run did not start"
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == code, err
    assert "nothing was written under the output name" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists() and staging(tmp_path) == [] and not (tmp_path / ".o.lock").exists()
    assert wait_for(lambda: processes_in(tmp_path) == [], 10), processes_in(tmp_path)


@pytest.mark.parametrize("engine", ["reference", "lammps", "lammps-np2"])
def test_sigkill_leaves_no_rank_and_the_next_run_clears_the_staging(tmp_path, engine):
    extra = {"reference": ["--engine", "reference"], "lammps": ["--engine", "lammps"],
             "lammps-np2": ["--engine", "lammps", "--np", "2"]}[engine]
    proc = start("run", "chain", *extra, *LONG, "-q", "-o", str(tmp_path / "o"), cwd=tmp_path)
    try:
        assert wait_for(lambda: running(tmp_path)), "the run did not start"
        if engine == "lammps-np2":
            assert len(processes_in(tmp_path)) >= 3  # mpiexec (hydra) and two lmp ranks
        proc.kill()
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    # mpiexec gets the parent-death signal; its ranks end with it
    assert wait_for(lambda: processes_in(tmp_path) == [], 15), processes_in(tmp_path)
    assert len(staging(tmp_path)) == 1 and not (tmp_path / "o").exists()
    r = subprocess.run([sys.executable, "-m", "twoview", "run", "chain", "--engine", "reference", "--time", "1",
                        "-q", "-o", str(tmp_path / "o")], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert staging(tmp_path) == [] and not (tmp_path / ".o.lock").exists()
    assert (tmp_path / "o" / "summary.json").is_file()


def test_a_second_run_to_the_same_output_refuses_at_once(tmp_path):
    first = start("run", "chain", "--engine", "reference", *LONG, "-q", "-o", str(tmp_path / "o"), cwd=tmp_path)
    try:
        assert wait_for(lambda: running(tmp_path)), "the first run did not start"
        t0 = time.monotonic()
        r = subprocess.run([sys.executable, "-m", "twoview", "run", "chain", "--engine", "reference", "-q",
                            "-o", str(tmp_path / "o")], cwd=tmp_path, capture_output=True, text=True, timeout=60)
        assert r.returncode == 2
        assert r.stderr.startswith(f"twoview: error: another twoview run (pid {first.pid}) is writing")
        assert len(r.stderr.strip().splitlines()) == 1
        assert time.monotonic() - t0 < 20  # refused before computing anything (the run takes minutes)
    finally:
        first.send_signal(signal.SIGINT)
        first.communicate(timeout=30)
    assert not (tmp_path / "o").exists() and staging(tmp_path) == []


def test_more_ranks_than_cores_need_oversubscribe(tmp_path):
    n = (os.cpu_count() or 1) + 1
    r = subprocess.run([sys.executable, "-m", "twoview", "run", "chain", "--engine", "lammps", "--np", str(n),
                        "-o", str(tmp_path / "o")], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert r.stderr == (f"twoview: error: --np {n} is more ranks than the {n - 1} cores of this machine; "
                        "add --oversubscribe to run them anyway\n")
    assert not (tmp_path / "o").exists() and list(tmp_path.iterdir()) == []
