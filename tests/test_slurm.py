"""`twoview deck --slurm`: the batch script's #SBATCH lines against the options, refusals of bad values, and the
script itself run here (mpiexec and a stand-in srun), stopped at a wall-time warning and continued.  No test
reaches a real Slurm: every Slurm command on PATH is a stub (slurm_fakes.no_real_slurm) unless a test fakes it."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from slurm_fakes import as_slurmd_runs, fake_srun, no_real_slurm, run_script, sbatch_lines, write_exe  # noqa: F401

from twoview.cli import main
from twoview.workflows.check import check_run
from twoview.workflows.slurm import parse_time_limit

BIN = Path(sys.executable).parent


def job(script: Path, env_extra=None, path_dirs=(), cwd="/"):
    """Run a batch script outside Slurm (bash job.slurm): a clean environment, the stubs' PATH."""
    return run_script(script, env_extra, path_dirs, cwd=cwd, wait=False)


def wait_for(cond, timeout=60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(0.02)
    return False


@pytest.mark.parametrize("text,seconds", [
    # Slurm's formats (sbatch(1), --time): minutes; minutes:seconds; hours:minutes:seconds; days-hours; ...
    ("90", 90 * 60), ("5:30", 5 * 60 + 30), ("02:00:00", 2 * 3600), ("1-12", 86400 + 12 * 3600),
    ("2-03:04", 2 * 86400 + 3 * 3600 + 4 * 60), ("1-00:00:01", 86401), ("48:00:00", 48 * 3600)])
def test_time_limits_in_slurms_formats(text, seconds):
    assert parse_time_limit(text) == seconds


def test_deck_job_script_holds_the_options(tmp_path, capsys):
    out = tmp_path / "deck"
    assert main(["deck", "chain", "--steps", "100", "--np", "3", "--threads", "2", "--slurm", "--time-limit",
                 "1-02:30", "--partition", "short,long", "--account", "proj_42", "--qos", "normal",
                 "--sbatch", "mem=4G", "--sbatch", "exclusive", "--sbatch", "mail-type=END,FAIL", "-o", str(out)]) == 0
    text = (out / "job.slurm").read_text()
    assert subprocess.run(["bash", "-n", str(out / "job.slurm")]).returncode == 0
    assert sbatch_lines(text) == {
        "job-name": "chain-deck", "ntasks": "3", "cpus-per-task": "2", "time": "1-02:30",
        "chdir": os.path.realpath(out), "output": "../%x-%j.out", "error": "../%x-%j.err", "open-mode": "append",
        "signal": "B:USR1@60", "partition": "short,long", "account": "proj_42", "qos": "normal", "mem": "4G",
        "exclusive": None, "mail-type": "END,FAIL"}
    body = text.splitlines()
    assert "set -euo pipefail" in body and "export OMP_NUM_THREADS=2" in body
    assert ('    launch=(srun "--mpi=$mpi" --ntasks=3 --cpus-per-task=2 --kill-on-bad-exit=1 "${session[@]}" "$LMP" '
            '-in in.lmp)' in body and "    mpi=${SLURM_MPI_TYPE:-pmi2}" in body)
    assert f'    launch=("$(tool {BIN / "mpiexec"} mpiexec)" -np 3 "$LMP" -in in.lmp)' in body
    assert '"$TWOVIEW" collect . --expect-ranks 3 || collect_status=$?' in body
    assert f"LMP=$(tool {BIN / 'lmp'} lmp)" in body and f"TWOVIEW=$(tool {BIN / 'twoview'} twoview)" in body
    assert "package omp 2" in (out / "in.lmp").read_text()  # the deck the script runs has the threads too
    printed = capsys.readouterr().out
    assert f"sbatch {out}/job.slurm" in printed and "srun --mpi=pmi2 --ntasks=3 --cpus-per-task=2" in printed


BAD = [
    (["--time-limit", "1:2:3:4"], "--time-limit"), (["--time-limit", "10:60"], "--time-limit"),
    (["--time-limit", "1-24"], "--time-limit"), (["--time-limit", "0"], "--time-limit"),
    (["--time-limit", "2h"], "--time-limit"), (["--time-limit", "$(reboot)"], "--time-limit"),
    (["--partition", "a b"], "--partition"), (["--partition", "x;rm -rf ~"], "--partition"),
    (["--account", "a,b"], "--account"), (["--qos", "q\nsrun evil"], "--qos"),
    (["--sbatch", "time=10"], "--sbatch time"), (["--sbatch", "ntasks=4"], "--sbatch ntasks"),
    (["--sbatch", "mem=4G`id`"], "--sbatch"), (["--sbatch", "Mem=4G"], "--sbatch"),
    (["--sbatch", "mem=1G", "--sbatch", "mem=2G"], "--sbatch mem"), (["--sbatch", "comment=a b"], "--sbatch"),
    (["--slurm-resumable", "--np", "2"], "--slurm-resumable"),
    (["--slurm-resumable", "--time-limit", "5"], "--slurm-resumable"),
    (["--slurm-resumable", "--checkpoint-every", "100"], "--checkpoint-every"),
    (["--checkpoint-every", "10"], "--checkpoint-every"),
    # sbatch options that would run something else, move the output or change the environment
    (["--sbatch", "wrap=id"], "--sbatch wrap"), (["--sbatch", "export=ALL,BASH_ENV=/tmp/x"], "--sbatch export"),
    (["--sbatch", "output=/tmp/x"], "--sbatch output"), (["--sbatch", "error=/tmp/x"], "--sbatch error"),
    (["--sbatch", "get-user-env"], "--sbatch get-user-env"), (["--sbatch", "uid=0"], "--sbatch uid"),
    # prefixes that sbatch's getopt_long takes as the reserved option (sbatch(1): long options may be abbreviated)
    (["--sbatch", "chdi=/"], "as --chdir"), (["--sbatch", "arr=0-99"], "as --array"),
    (["--sbatch", "requeu"], "as --requeue"), (["--sbatch", "wra=id"], "as --wrap"),
    (["--sbatch", "expo=ALL"], "as --export"), (["--sbatch", "outp=x"], "as --output"),
    (["--sbatch", "job-n=x"], "as --job-name"), (["--sbatch", "ti=10"], "as --time"),
    # a prefix of a permitted option is refused too: sbatch would read it as whichever option it abbreviates
    (["--sbatch", "mem-per-c=1G"], "full name"), (["--sbatch", "frobnicate=1"], "not an sbatch option"),
    # non-ASCII digits (\d would match them, and int() reads them): Arabic-Indic, fullwidth, Devanagari
    (["--time-limit", "\u0661\u0662"], "--time-limit"), (["--time-limit", "\uff11\uff10"], "--time-limit"),
    (["--time-limit", "1:\u0969\u0966"], "--time-limit"),
]


@pytest.mark.parametrize("extra,option", BAD)
def test_bad_values_are_refused_with_nothing_written(tmp_path, capsys, extra, option):
    slurm = [] if any(a.startswith("--slurm") for a in extra) or extra[0] == "--checkpoint-every" else ["--slurm"]
    assert main(["deck", "chain", "--steps", "100", *slurm, *extra, "-o", str(tmp_path / "d")]) == 2
    err = [ln for ln in capsys.readouterr().err.strip().splitlines() if not ln.startswith("twoview: note: ")]
    assert len(err) == 1 and err[0].startswith("twoview: error: ") and option in err[0], err
    assert list(tmp_path.iterdir()) == []


def test_slurm_options_need_slurm_and_sph_decks_cannot_resume(tmp_path, capsys):
    assert main(["deck", "chain", "--partition", "short", "-o", str(tmp_path / "d")]) == 2
    assert "--partition applies with --slurm" in capsys.readouterr().err
    assert main(["deck", "sph-gas", "--slurm-resumable", "-o", str(tmp_path / "d")]) == 2
    assert "SPH decks" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_job_runs_a_tiny_deck_through_mpiexec_and_collects_it(tmp_path):
    deck = tmp_path / "deck"
    assert main(["deck", "chain", "--steps", "100", "--slurm", "-q", "-o", str(deck)]) == 0
    # outside Slurm (no SLURM_JOB_ID), from another folder: the mpiexec route, in the script's own folder
    p = job(deck / "job.slurm")
    out, err = p.communicate(timeout=120)
    assert p.returncode == 0, err
    assert "twoview job: " + str(BIN / "mpiexec") + " -np 1 " in out
    s = json.loads((deck / "summary.json").read_text())
    # the request: 100 steps, every one written (thermo_every 1), LAMMPS's closing line in log.lammps
    assert s["status"] == "ok" and s["steps_completed"] == 100 and s["engine"] == "lammps", s["message"]
    assert check_run(deck)[1] == []  # the folder holds only what the run wrote (and the script)
    # the script copied out of its folder and run outside Slurm: it cannot know the deck, and says so
    spool = tmp_path / "spool"
    spool.mkdir()
    shutil.copy(deck / "job.slurm", spool / "slurm_script")
    p = job(spool / "slurm_script")
    assert p.communicate(timeout=60)[1].startswith(f"twoview job: {spool} holds no in.lmp")
    assert p.returncode == 2


def test_job_uses_srun_where_there_is_one(tmp_path):
    deck = tmp_path / "deck"
    assert main(["deck", "chain", "--steps", "100", "--np", "2", "--slurm", "-q", "-o", str(deck)]) == 0
    calls = tmp_path / "srun.calls"
    r = as_slurmd_runs(deck / "job.slurm", tmp_path / "spool", {"FAKE_SRUN_LOG": str(calls)},
                       [fake_srun(tmp_path / "bin")])
    assert r.returncode == 0, r.stderr
    # each rank in a session of its own (setsid -w), as mpiexec starts them
    assert calls.read_text().split() == ["--mpi=pmi2", "--ntasks=2", "--cpus-per-task=1", "--kill-on-bad-exit=1",
                                         "setsid", "-w", str(BIN / "lmp"), "-in", "in.lmp"]
    s = json.loads((deck / "summary.json").read_text())
    assert s["status"] == "ok" and s["steps_completed"] == 100


def test_bare_deck_job_at_the_wall_time_warning_is_collected_as_interrupted(tmp_path):
    deck = tmp_path / "deck"
    steps = 20_000_000  # tens of seconds of bare lmp: the warning comes long before the end
    assert main(["deck", "chain", "--steps", str(steps), "--thermo-every", "10000", "--dump-every", "1000000",
                 "--slurm", "-q", "-o", str(deck)]) == 0
    p = job(deck / "job.slurm")
    try:
        assert wait_for(lambda: (deck / "thermo.csv").is_file() and (deck / "thermo.csv").stat().st_size > 200)
        p.send_signal(signal.SIGUSR1)  # what #SBATCH --signal=B:USR1@60 sends the batch shell
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 4, err  # twoview collect's exit code of an interrupted run
    s = json.loads((deck / "summary.json").read_text())
    assert s["status"] == "interrupted" and 0 < s["steps_completed"] < steps


def test_resumable_job_stops_at_the_warning_requeues_and_continues(tmp_path):
    """The whole life of a --slurm-resumable job: a warning before the first checkpoint (no requeue: it would
    loop), a warning after one (stopped there, `scontrol requeue` called), the requeued start resuming to the
    end; the result equals the uninterrupted run bit for bit (bonds only: LAMMPS's restart changes no sum)."""
    deck = tmp_path / "deck"
    scene = ["chain", "--set", "mode=all", "--dt", "0.04", "--steps", "3000000", "--thermo-every", "1000",
             "--dump-every", "100000"]
    assert main(["deck", *scene, "--slurm-resumable", "--checkpoint-every", "1000000", "--time-limit", "1:00:00",
                 "-q", "-o", str(deck)]) == 0
    assert sbatch_lines((deck / "job.slurm").read_text()) == {
        "job-name": "chain-deck", "ntasks": "1", "cpus-per-task": "1", "time": "1:00:00",
        "chdir": os.path.realpath(deck), "output": "../%x-%j.out", "error": "../%x-%j.err", "signal": "B:USR1@60",
        "requeue": None, "open-mode": "append"}
    fake = tmp_path / "bin"
    fake.mkdir()
    write_exe(fake / "scontrol", f'#!/bin/bash\necho "$@" >> {tmp_path}/scontrol.calls\n')
    env = {"SLURM_JOB_ID": "4242", "SLURM_SUBMIT_DIR": "/"}
    stages = lambda name: list(deck.glob(f".run.partial-*/{name}"))  # noqa: E731

    # 1. warned as soon as the run has started: no checkpoint yet, so not requeued
    p = job(deck / "job.slurm", env, [fake], cwd=deck)
    assert wait_for(lambda: stages("resume.json"))
    p.send_signal(signal.SIGUSR1)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 143 and "no new checkpoint in this job" in err, err
    assert not (tmp_path / "scontrol.calls").exists() and not stages("checkpoint.json")
    # 2. the next start continues it (from step 0), warned after its first checkpoint: stopped, requeued
    p = job(deck / "job.slurm", env, [fake], cwd=deck)
    assert wait_for(lambda: stages("checkpoint.json"))
    p.send_signal(signal.SIGUSR1)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 143 and "requeueing job 4242" in err, err
    assert (tmp_path / "scontrol.calls").read_text() == "requeue 4242\n"
    # 3. the requeued job resumes from that checkpoint to the end
    p = job(deck / "job.slurm", env, [fake], cwd=deck)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 0, err
    s = json.loads((deck / "run" / "summary.json").read_text())
    assert s["status"] == "ok" and s["resumed_from_step"] > 0 and s["resumed_from_step"] % 1000000 == 0
    assert check_run(deck / "run")[1] == [] and not list(deck.glob(".run.*"))
    # the uninterrupted run of the same scene
    assert main(["run", str(deck / "scene.toml"), "--engine", "lammps", "-q", "-o", str(tmp_path / "whole")]) == 0
    for name in ("thermo.csv", "traj.dump"):
        assert (deck / "run" / name).read_bytes() == (tmp_path / "whole" / name).read_bytes(), name
