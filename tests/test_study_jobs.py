"""Studies fanned out: `--jobs N` on a local process pool and a timestep study as a Slurm job array (its tasks
run here by hand), both giving the numbers of the sequential study."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
from slurm_fakes import no_real_slurm, sbatch_lines  # noqa: F401  (no_real_slurm: Slurm's commands are stubs)

from twoview.cli import main
from twoview.workflows.stability_study import run_stability_study
from twoview.workflows.timestep_study import TIMING_FIELDS, run_study

CHAIN = ("chain", [], [0.04, 0.08], 10.24)  # 8 runs: 2 converged, 3 pairs x 2 dts; t a whole number of steps


def without_timings(study: dict) -> dict:
    """The study with its timing fields (TIMING_FIELDS: the rows' wall_seconds, also in pareto, and advice,
    which picks and quotes the fastest run) removed."""
    assert TIMING_FIELDS == ("rows[].wall_seconds", "pareto.*[].wall_seconds", "advice")
    s = json.loads(json.dumps(study))
    for r in s["rows"]:
        del r["wall_seconds"]
    for front in s["pareto"].values():
        for r in front:
            del r["wall_seconds"]
    del s["advice"]
    return s


@pytest.fixture(scope="module")
def sequential(tmp_path_factory):
    out = tmp_path_factory.mktemp("seq") / "t"
    spec, sets, dts, t = CHAIN
    run_study(spec, sets, dts, out, time=t, progress=False)
    return json.loads((out / "study.json").read_text())


def test_sequential_study_agrees_with_the_exact_energy_errors(sequential):
    # Chain mode 1 (n = 8, k = m = 1): omega = 2 sin(pi/8).  RK4 multiplies the amplitude by |R| with
    # |R|^2 = 1 - (omega dt)^6 / 72 a step, so after t/dt steps E/E0 - 1 = -(t/dt)(omega dt)^6/72.  Velocity
    # Verlet conserves the shadow energy; E itself oscillates with relative amplitude (omega dt)^2 / 4, reached
    # within t = 10.24 (omega t = 7.8 > pi/2).
    w = 2 * math.sin(math.pi / 8)
    for r in sequential["rows"]:
        exact = (CHAIN[3] / r["dt"]) * (w * r["dt"]) ** 6 / 72 if r["integrator"] == "rk4" else (w * r["dt"]) ** 2 / 4
        assert r["max_abs_rel_error"] == pytest.approx(exact, rel=2e-3), r


def test_jobs_2_gives_the_sequential_numbers(sequential, tmp_path, capsys):
    spec, sets, dts, t = CHAIN
    assert main(["study", "timestep", spec, "--dt", ",".join(map(str, dts)), "--time", str(t), "--jobs", "2",
                 "-o", str(tmp_path / "t")]) == 0
    parallel = json.loads((tmp_path / "t" / "study.json").read_text())
    # every run is deterministic: every field but the timings equal, floats bit for bit
    assert without_timings(parallel) == without_timings(sequential)
    assert [r["run_dir"] for r in parallel["rows"]] == [r["run_dir"] for r in sequential["rows"]]
    err = capsys.readouterr().err.splitlines()
    lines = [ln for ln in err if ln.startswith("timestep study chain [")]
    assert len(lines) == 8 and lines[-1].startswith("timestep study chain [8/8]") and "all done" in lines[-1]
    assert all("left" in ln for ln in lines[:-1])


def test_quiet_jobs_print_no_progress(tmp_path, capsys):
    assert main(["-q", "study", "stability", "chain", "--steps", "200", "--runs", "2", "--jobs", "2",
                 "-o", str(tmp_path / "s")]) == 0
    assert capsys.readouterr().err == ""


def test_stability_pairs_side_by_side_give_the_sequential_numbers(tmp_path):
    a = run_stability_study("chain", [], tmp_path / "a", steps=500, max_runs=6, progress=False)
    b = run_stability_study("chain", [], tmp_path / "b", steps=500, max_runs=6, progress=False, jobs=2)
    assert a == b  # no timings in this study


@pytest.mark.parametrize("args,message", [
    (["--jobs", "0"], "--jobs 0: give at least 1"),
    (["--jobs", str((os.cpu_count() or 1) + 1)], "add --oversubscribe"),
    (["--jobs", "2", "--slurm"], "--jobs runs the points here"),
    (["--time-limit", "10"], "--time-limit applies with --slurm"),
    (["--slurm", "--qos", "a b"], "--qos"),
])
def test_bad_fan_out_options_are_refused(tmp_path, capsys, args, message):
    assert main(["study", "timestep", "chain", "--dt", "0.04", "--time", "1", *args, "-o", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert list(tmp_path.iterdir()) == []


def test_slurm_array_tasks_run_by_hand_give_the_direct_numbers(sequential, tmp_path, capsys):
    spec, sets, dts, t = CHAIN
    d = tmp_path / "arr"
    assert main(["study", "timestep", spec, "--dt", ",".join(map(str, dts)), "--time", str(t), "--slurm",
                 "--time-limit", "30", "--partition", "short", "-o", str(d)]) == 0
    script = (d / "study.slurm").read_text()
    assert subprocess.run(["bash", "-n", str(d / "study.slurm")]).returncode == 0
    # 2 converged runs + 3 pairs x 2 dts = 8 tasks
    assert sbatch_lines(script) == {"job-name": "chain-arr", "ntasks": "1", "cpus-per-task": "1", "time": "30",
                                    "chdir": os.path.realpath(d), "output": "logs/%x-%A_%a.out",
                                    "error": "logs/%x-%A_%a.err", "open-mode": "append", "array": "0-7",
                                    "partition": "short"}
    assert sorted(p.name for p in d.iterdir()) == ["logs", "runs", "study-plan.json", "study.slurm"]
    capsys.readouterr()
    env = {"PATH": os.environ["PATH"], "HOME": os.environ.get("HOME", "/")}  # outside Slurm: its own folder
    for task in range(8):
        if task == 3:
            continue  # left out: collect must name it
        r = subprocess.run(["bash", str(d / "study.slurm")], env={**env, "SLURM_ARRAY_TASK_ID": str(task)}, cwd="/",
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
    assert main(["study", "collect", str(d)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "1 of 8 study points are not finished: 3 (reference-rk4-dt0.08) missing" in err[0]
    assert f"sbatch --array=3 --chdir={d} {d}/study.slurm" in err[0] and not (d / "study.json").exists()
    assert main(["-q", "study", "run-point", str(d), "3"]) == 0
    assert main(["study", "run-point", str(d), "8"]) == 2  # no such point
    assert main(["study", "run-point", str(d), "3"]) == 2  # ran already: its run directory is kept
    # a point whose run failed is named too
    summary = d / "runs" / "lammps-verlet-dt0.04" / "summary.json"
    good = summary.read_text()
    summary.write_text(good.replace('"status": "ok"', '"status": "error"'))
    capsys.readouterr()
    assert main(["study", "collect", str(d)]) == 2
    assert "6 (lammps-verlet-dt0.04) failed: status error" in capsys.readouterr().err
    summary.write_text(good)
    assert main(["study", "collect", str(d)]) == 0
    collected = json.loads((d / "study.json").read_text())
    assert without_timings(collected) == without_timings(sequential)
    assert all((d / f).is_file() for f in ("error_vs_dt.png", "error_vs_cost.png", "advice.txt"))
    assert not list(d.glob(".collect-*"))
    assert main(["study", "collect", str(d)]) == 2  # study.json is not overwritten


def test_help_of_the_new_study_commands():
    for cmd in (["study", "run-point"], ["study", "collect"]):
        r = subprocess.run([sys.executable, "-m", "twoview", *cmd, "--help"], capture_output=True, text=True)
        assert r.returncode == 0 and "usage: twoview study" in r.stdout
    assert Path(sys.executable).parent.joinpath("twoview").exists()


def test_sigterm_ends_every_worker_and_leaves_nothing(tmp_path):
    from test_faults import processes_in, start, wait_for

    # long enough (the converged runs: 655360 steps) that the workers are inside their runs when the signal comes
    proc = start("study", "timestep", "chain", "--dt", "0.01,0.02", "--time", "409.6", "--jobs", "2", "-o", "t",
                 cwd=tmp_path)
    try:
        assert wait_for(lambda: len(list(tmp_path.glob(".t.partial-*/runs/.*.partial-*"))) == 2, 60)
        proc.send_signal(15)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143 and "nothing was written under the output name" in err, err
    assert wait_for(lambda: processes_in(tmp_path) == [], 10)  # the workers ran in the study's folders
    assert sorted(p.name for p in tmp_path.iterdir()) == []
