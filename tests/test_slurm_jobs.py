"""Slurm job scripts as Slurm runs them, with stand-ins for srun, sbatch and scontrol (slurm_fakes): the rank
count checked, LAMMPS's own failure surfaced, any submit folder and --chdir, requeues, job names, the printed
commands; study files read as evidence; pool workers that die with their study.  tools/slurm_cluster.sh runs the
same paths on a real one-node cluster."""

import json
import os
import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from slurm_fakes import BIN, as_slurmd_runs, fake_srun, no_real_slurm, run_script, sbatch_lines, write_exe  # noqa: F401

from twoview.cli import main


def deck(tmp_path, *extra, name="deck"):
    out = tmp_path / name
    assert main(["-q", "deck", "chain", "--steps", "100", "--slurm", *extra, "-o", str(out)]) == 0
    return out


def summary(folder):
    return json.loads((folder / "summary.json").read_text())


def test_no_test_can_reach_a_real_slurm():
    for name in ("sbatch", "srun", "scontrol", "salloc"):
        r = subprocess.run([name, "--version"], capture_output=True, text=True)
        assert r.returncode == 97 and "must not be reached" in r.stderr


def test_srun_with_pmi2_gives_one_run_on_the_jobs_ranks(tmp_path):
    d = deck(tmp_path, "--np", "2")
    calls = tmp_path / "srun.calls"
    r = as_slurmd_runs(d / "job.slurm", tmp_path / "spool", {"FAKE_SRUN_LOG": str(calls)}, [fake_srun(tmp_path / "b")])
    assert r.returncode == 0, r.stderr
    assert calls.read_text().startswith("--mpi=pmi2 --ntasks=2 ")
    s = summary(d)
    # one 2-rank MPI run: LAMMPS's log says "2 by 1 by 1 MPI processor grid" and "on 2 procs" once
    assert s["status"] == "ok" and s["ranks"] == 2, s["message"]


def test_separate_copies_under_a_bare_srun_are_an_error_naming_them(tmp_path):
    """srun --mpi=none (Slurm's MpiDefault) starts each task as its own 1-rank LAMMPS (lammps-facts.md): never ok."""
    d = deck(tmp_path, "--np", "2")
    r = as_slurmd_runs(d / "job.slurm", tmp_path / "spool", {"SLURM_MPI_TYPE": "none"}, [fake_srun(tmp_path / "b")])
    assert r.returncode != 0
    s = summary(d)
    assert s["status"] == "error" and re.search(r"cop(y|ies)|1-rank", s["message"]), s["message"]
    assert "SLURM_MPI_TYPE=none: the MPI of the lammps wheel speaks PMI-1/PMI-2 only" in r.stderr


def test_an_mpi_that_cannot_start_ends_the_job_with_its_own_message(tmp_path):
    """Under SLURM_MPI_TYPE=pmix the wheel's MPICH aborts in MPI_Init (exit 16, no log): the job says so and exits
    16, not with collect's complaint about a missing thermo.csv."""
    d = deck(tmp_path, "--np", "2")
    r = as_slurmd_runs(d / "job.slurm", tmp_path / "spool", {"SLURM_MPI_TYPE": "pmix"}, [fake_srun(tmp_path / "b")])
    last = r.stderr.strip().splitlines()[-1]
    assert r.returncode == 16, r.stderr
    assert last.startswith("twoview job: LAMMPS (srun --mpi=pmix --ntasks=2 ") and "exited with status 16" in last
    assert "unsupported PMI version PMIx" in last and "lacks thermo.csv" not in r.stderr
    assert not (d / "summary.json").exists()


def test_a_lammps_error_is_named_after_collect(tmp_path):
    """LAMMPS stops with an ERROR after writing some rows: the job ends non-zero with LAMMPS's ERROR line last."""
    d = deck(tmp_path)
    fake = tmp_path / "b"
    fake.mkdir()
    # an mpiexec that runs LAMMPS on a deck that fails at its run command (a copy, so that the deck stays as written)
    write_exe(fake / "mpiexec", f"""#!/bin/bash
sed 's/^run .*/run 10\\nvelocity all set 0 0 0 units nonsense/' in.lmp > .bad.lmp
shift 2; "$1" -in .bad.lmp; s=$?; rm -f .bad.lmp; exit $s
""")
    text = (d / "job.slurm").read_text().replace(str(BIN / "mpiexec"), str(fake / "mpiexec"))
    (d / "job.slurm").write_text(text)
    r = run_script(d / "job.slurm")
    assert r.returncode != 0
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith("twoview job: LAMMPS (") and ": ERROR" in last, r.stderr
    assert summary(d)["status"] != "ok"


def test_output_paths_work_from_any_submit_folder_and_with_chdir(tmp_path):
    d = deck(tmp_path, "--np", "2")
    lines = sbatch_lines((d / "job.slurm").read_text())
    # sbatch(1): --output is relative to the job's working folder, which --chdir sets; written absolute here
    assert lines["chdir"] == os.path.realpath(d) and lines["output"] == "../%x-%j.out"
    assert Path(os.path.normpath(os.path.join(lines["chdir"], lines["output"]))).parent.is_dir()
    # submitted from elsewhere (SLURM_SUBMIT_DIR another folder): slurmd runs the copy in the --chdir folder
    fake = fake_srun(tmp_path / "b")
    r = as_slurmd_runs(d / "job.slurm", tmp_path / "spool", {"SLURM_SUBMIT_DIR": str(tmp_path)}, [fake])
    assert r.returncode == 0 and summary(d)["status"] == "ok", r.stderr
    # the folder moved, then  sbatch --chdir=NEW NEW/job.slurm
    moved = tmp_path / "moved"
    d2 = deck(tmp_path, "--np", "2", name="second")
    d2.rename(moved)
    r = as_slurmd_runs(moved / "job.slurm", tmp_path / "spool", path_dirs=[fake], cwd=moved)
    assert r.returncode == 0 and summary(moved)["status"] == "ok", r.stderr
    # a working folder that is not a deck (sbatch --chdir=/ ...): refused, naming it
    r = as_slurmd_runs(d / "job.slurm", tmp_path / "spool", path_dirs=[fake], cwd=tmp_path / "spool")
    assert r.returncode == 2 and f"{tmp_path / 'spool'} holds no in.lmp" in r.stderr


def test_a_folder_sbatch_cannot_hold_is_refused_before_writing(tmp_path, capsys):
    for name in ("a b", "x%j"):
        assert main(["deck", "chain", "--slurm", "-o", str(tmp_path / name)]) == 2
        err = [ln for ln in capsys.readouterr().err.splitlines() if "error" in ln]
        assert len(err) == 1 and "#SBATCH --chdir" in err[0]
    assert list(tmp_path.iterdir()) == []


def test_a_requeued_deck_job_starts_clean_and_a_finished_one_is_kept(tmp_path):
    d = tmp_path / "deck"
    assert main(["-q", "deck", "chain", "--steps", "3000000", "--thermo-every", "10000", "--dump-every", "1000000",
                 "--slurm", "-o", str(d)]) == 0
    assert sbatch_lines((d / "job.slurm").read_text())["open-mode"] == "append"  # a requeue keeps the first output
    # the first attempt, stopped (as scontrol requeue stops it: SIGTERM to the batch shell): collected interrupted
    p = run_script(d / "job.slurm", wait=False)
    try:
        deadline = __import__("time").monotonic() + 60
        while not ((d / "thermo.csv").is_file() and (d / "thermo.csv").stat().st_size > 200):
            assert __import__("time").monotonic() < deadline
            __import__("time").sleep(0.02)
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert summary(d)["status"] != "ok" and p.returncode != 0, err
    # the requeued start (restart count 1, under srun): removes that attempt's files and runs from step 0, as a
    # step number the first attempt did not use
    calls = tmp_path / "srun.calls"
    r = as_slurmd_runs(d / "job.slurm", tmp_path / "spool", {"SLURM_RESTART_COUNT": "1", "FAKE_SRUN_LOG": str(calls)},
                       [fake_srun(tmp_path / "b")], timeout=600)
    assert r.returncode == 0, r.stderr
    assert "removed; the deck runs from step 0" in r.stderr
    assert calls.read_text().splitlines()[0] == "--ntasks=1 --cpus-per-task=1 true"
    s = summary(d)
    assert s["status"] == "ok" and s["steps_completed"] == 3000000
    # started again once more: the finished run is kept and verified, not run again
    before = {f.name: f.read_bytes() for f in d.iterdir()}
    r = as_slurmd_runs(d / "job.slurm", tmp_path / "spool", {"SLURM_RESTART_COUNT": "2"}, [fake_srun(tmp_path / "b")])
    assert r.returncode == 0 and "finished already (status ok); verifying it" in r.stdout, r.stderr
    assert {f.name: f.read_bytes() for f in d.iterdir()} == before


def test_job_names_and_printed_hints(tmp_path, capsys, monkeypatch):
    assert main(["deck", "chain", "--np", "2", "--slurm", "-o", str(tmp_path / "long-run")]) == 0
    printed = capsys.readouterr().out
    assert "srun --mpi=pmi2 --ntasks=2" in printed and "runs mpiexec" not in printed
    assert sbatch_lines((tmp_path / "long-run" / "job.slurm").read_text())["job-name"] == "chain-long-run"
    assert main(["deck", "chain", "--slurm", "-o", str(tmp_path / "chain-a")]) == 0  # the folder says the scene
    assert sbatch_lines((tmp_path / "chain-a" / "job.slurm").read_text())["job-name"] == "chain-a"
    capsys.readouterr()
    assert main(["study", "timestep", "chain", "--dt", "0.08", "--time", "10.24", "--slurm", "-o",
                 str(tmp_path / "arr1")]) == 0
    printed = capsys.readouterr().out
    m = re.search(r"cd (\S+) && sbatch study.slurm,\s+then, in that folder:\s+twoview (study collect \S+)", printed)
    assert m and m[1] == str(tmp_path / "arr1"), printed
    monkeypatch.chdir(m[1])
    assert main(m[2].split()) == 2  # the printed command, run there: it reads the study (no point has run)
    assert "5 of 5 study points are not finished" in capsys.readouterr().err


# ---------------------------------------------------------------- studies as job arrays

PLAN = ["chain", "--dt", "0.08", "--time", "10.24"]  # 2 converged runs + 3 pairs at one dt = 5 points


@pytest.fixture(scope="module")
def finished_study(tmp_path_factory):
    d = tmp_path_factory.mktemp("study") / "arr"
    assert main(["-q", "study", "timestep", *PLAN, "--slurm", "-o", str(d)]) == 0
    for task in range(5):
        r = subprocess.run(["bash", str(d / "study.slurm")], env={**os.environ, "SLURM_ARRAY_TASK_ID": str(task)},
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
    return d


def study_copy(finished_study, tmp_path):
    d = tmp_path / "arr"
    shutil.copytree(finished_study, d)
    return d


FAKE_SBATCH = r"""#!/bin/bash
# sbatch as far as a job array goes (sbatch(1)): --array=LIST and --chdir=DIR (over the script's #SBATCH --chdir),
# then the script; runs each task as slurmd would (a copy of the script in the working folder, with SLURM_JOB_ID
# and SLURM_ARRAY_TASK_ID)
array=''; dir=''
while [[ "$1" == --* ]]; do
    case "$1" in --array=*) array=${1#--array=};; --chdir=*) dir=${1#--chdir=};; *) exit 2;; esac
    shift
done
script=$1
[ -n "$dir" ] || dir=$(sed -n 's/^#SBATCH --chdir=//p' "$script")
cp "$script" "$SPOOL/slurm_script"
IFS=, read -ra parts <<< "$array"
for part in "${parts[@]}"; do
    for ((i = ${part%-*}; i <= ${part#*-}; i++)); do
        (cd "$dir" && SLURM_JOB_ID=77 SLURM_ARRAY_TASK_ID=$i bash "$SPOOL/slurm_script") || exit 1
    done
done
echo "Submitted batch job 77"
"""


def test_a_failed_points_printed_rerun_command_works(finished_study, tmp_path, capsys):
    d = study_copy(finished_study, tmp_path)
    point = d / "runs" / "lammps-verlet-dt0.08" / "summary.json"
    s = json.loads(point.read_text())
    s["status"] = "error"  # the run failed
    point.write_text(json.dumps(s))
    capsys.readouterr()
    assert main(["study", "collect", str(d)]) == 2
    err = capsys.readouterr().err
    assert "4 (lammps-verlet-dt0.08) failed: status error" in err
    command = re.search(r"run them again with: (sbatch --array=\S+ --chdir=\S+ \S+)", err)[1]
    # the study is a copy (its #SBATCH --chdir names the original): the printed --chdir points the tasks here
    assert command == f"sbatch --array=4 --chdir={d} {d}/study.slurm"
    fake = tmp_path / "b"
    fake.mkdir()
    write_exe(fake / "sbatch", FAKE_SBATCH)
    write_exe(fake / "scontrol", f"#!/bin/bash\necho \"$@\" >> {tmp_path}/scontrol.calls\n")
    (tmp_path / "spool").mkdir()
    env = {**os.environ, "PATH": f"{fake}{os.pathsep}{os.environ['PATH']}", "SPOOL": str(tmp_path / "spool")}
    r = subprocess.run(command.split(), cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "failed before (status error): running it again" in r.stdout
    # the task named itself after its point
    assert (tmp_path / "scontrol.calls").read_text() == "update JobId=77 JobName=chain-arr-lammps-verlet-dt0.08\n"
    assert json.loads(point.read_text())["status"] == "ok"
    assert main(["-q", "study", "collect", str(d)]) == 0
    assert main(["study", "run-point", str(d), "4"]) == 2  # a point that ran as planned is kept


@pytest.mark.parametrize("tag", ["../../../outside", "/ABS/outside", "runs/../../x", ".hidden", "a/b"])
def test_a_plans_tag_never_leads_outside_the_study(tmp_path, capsys, tag):
    d = tmp_path / "s" / "arr"
    assert main(["-q", "study", "timestep", *PLAN, "--slurm", "-o", str(d)]) == 0
    tag = tag.replace("/ABS", str(tmp_path))
    plan = json.loads((d / "study-plan.json").read_text())
    plan["points"][2]["tag"] = tag
    (d / "study-plan.json").write_text(json.dumps(plan))
    before = sorted(str(p) for p in tmp_path.rglob("*"))
    capsys.readouterr()
    assert main(["study", "run-point", str(d), "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is not a plain folder name" in err[0], err
    assert sorted(str(p) for p in tmp_path.rglob("*")) == before


def _replace_with_reference_run(d):
    shutil.rmtree(d / "runs" / "lammps-verlet-dt0.08")
    shutil.copytree(d / "runs" / "reference-verlet-dt0.08", d / "runs" / "lammps-verlet-dt0.08")


def _edit(key, value):
    def edit(d):
        p = d / "runs" / "lammps-verlet-dt0.08" / "summary.json"
        s = json.loads(p.read_text())
        s[key] = value
        p.write_text(json.dumps(s))
    return edit


def _write(data: bytes):
    return lambda d: (d / "runs" / "lammps-verlet-dt0.08" / "summary.json").write_bytes(data)


@pytest.mark.parametrize("damage,words", [
    (_replace_with_reference_run, "engine 'reference', the plan 'lammps'"),
    (_write(b"[1, 2, 3]"), "a JSON list"),
    (_write(bytes(range(256)) * 4), "unreadable summary.json"),
    (_edit("dt", -1), "dt -1"),
    (_edit("engine", "foo"), "engine 'foo'"),
    (_edit("scene", "spam-column"), "scene 'spam-column'"),
    (_edit("steps", 64), "64 steps"),
    (_edit("wall_seconds", "fast"), "wall_seconds 'fast'"),
    (_edit("energy", [0]), "energy record"),
], ids=["reference-run", "json-list", "binary", "dt", "engine", "scene", "steps", "wall", "energy"])
def test_study_collect_refuses_a_point_that_is_not_the_planned_run(finished_study, tmp_path, capsys, damage, words):
    d = study_copy(finished_study, tmp_path)
    damage(d)
    capsys.readouterr()
    assert main(["study", "collect", str(d)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "4 (lammps-verlet-dt0.08) failed: " in err[0] and words in err[0], err
    assert not (d / "study.json").exists()


def test_study_collect_refuses_a_run_whose_files_changed(finished_study, tmp_path, capsys):
    d = study_copy(finished_study, tmp_path)
    with open(d / "runs" / "reference-rk4-dt0.08" / "thermo.csv", "a") as f:
        f.write("\n")
    capsys.readouterr()
    assert main(["study", "collect", str(d)]) == 2
    assert "2 (reference-rk4-dt0.08) failed: its files do not verify" in capsys.readouterr().err


def test_study_collect_of_the_untouched_study_is_fine(finished_study, tmp_path):
    """The control of the refusals above: the same copy, undamaged, collects."""
    d = study_copy(finished_study, tmp_path)
    assert main(["-q", "study", "collect", str(d)]) == 0 and (d / "study.json").is_file()


# ---------------------------------------------------------------- pool workers

def test_sigkill_of_a_study_with_jobs_leaves_no_worker(tmp_path):
    from test_faults import processes_in, start, wait_for

    # long enough (the converged runs: 655360 steps) that the workers are inside their runs when the kill comes
    proc = start("study", "timestep", "chain", "--dt", "0.01,0.02", "--time", "409.6", "--jobs", "2", "-o", "t",
                 cwd=tmp_path)
    try:
        assert wait_for(lambda: len(list(tmp_path.glob(".t.partial-*/runs/.*.partial-*"))) == 2, 60)
        workers = [p for p in processes_in(tmp_path) if p != proc.pid]
        assert len(workers) >= 2
        proc.send_signal(signal.SIGKILL)  # no handler runs: only the kernel's parent-death signal ends them
        proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert wait_for(lambda: processes_in(tmp_path) == [], 15), processes_in(tmp_path)


def test_each_rank_runs_in_a_session_of_its_own(tmp_path):
    """srun starts a step's tasks in one session (as this stand-in does); where the kernel shares CPU time per
    session (CFS autogroup) the ranks would share one share of a busy node: the job gives each its own."""
    d = deck(tmp_path, "--np", "2")
    fake = tmp_path / "b"
    fake.mkdir()
    write_exe(fake / "srun", """#!/bin/bash
while [[ "$1" == --* ]]; do shift; done
exec setsid bash -c 'for k in 1 2; do "$@" & done; wait' tasks "$@"
""")
    write_exe(fake / "lmp", f"#!/bin/bash\nps -o sid= -p $$ >> {tmp_path}/sessions\n")
    text = (d / "job.slurm").read_text().replace(str(BIN / "lmp"), str(fake / "lmp"))
    (d / "job.slurm").write_text(text)
    as_slurmd_runs(d / "job.slurm", tmp_path / "spool", path_dirs=[fake])
    sessions = (tmp_path / "sessions").read_text().split()
    assert len(sessions) == 2 and len(set(sessions)) == 2, sessions


@pytest.mark.parametrize("stale", [b"[1, 2]", b'{"status": 5}', bytes(range(256)), b'{"status": "interrupted"}'])
def test_a_summary_that_does_not_say_finished_is_not_believed(tmp_path, stale):
    """A deck folder whose summary.json is not a finished run's (a JSON list, a status that is not a text, binary,
    interrupted) is run again from step 0, never kept and never a failure of the job itself."""
    d = deck(tmp_path)
    (d / "summary.json").write_bytes(stale)
    (d / "thermo.csv").write_text("step,time,ke,pe,etotal\n0,0,1,1,2\n")
    r = run_script(d / "job.slurm")
    assert r.returncode == 0, r.stderr
    assert "left summary.json thermo.csv without a finished run: removed" in r.stderr
    assert summary(d)["status"] == "ok" and summary(d)["steps_completed"] == 100
