"""Slurm batch scripts: ``twoview deck --slurm`` (one job that runs a deck) and ``twoview study ... --slurm``
(a job array with one task per study point).

The scripts are plain bash for ``sbatch``; nothing here submits or schedules anything.  Every value that lands
in a script is checked first (names by a strict pattern, the time limit by Slurm's own formats) and written
shell-quoted, so that no option text can become a command.

A deck job (``job.slurm``) runs the deck as it stands, ``srun lmp -in in.lmp`` inside an allocation (or
``mpiexec -np N lmp -in in.lmp`` where there is no ``srun``), then ``twoview collect .``, so that it ends
with a complete run directory whose status is what the run did.  Slurm's own output goes beside the deck's
folder (``../NAME-JOBID.out``): the run directory then holds only what the run wrote, which `twoview check`
verifies.  The batch shell asks for SIGUSR1 some time before the wall-time limit (``--signal``): a bare
``lmp`` deck cannot continue after it (the deck writes no restart files), so the job stops LAMMPS and
collects what it wrote, with status ``interrupted``.

A resumable deck job (``--slurm-resumable``) runs the deck in-process, ``twoview run scene.toml --engine
lammps --checkpoint-every K -o run``, where checkpoints exist (one rank, not the SPH and solid decks).  At
SIGUSR1 it stops the run at its last checkpoint (twoview keeps the staging folder of a run with checkpoints)
and requeues itself (``scontrol requeue``, ``--requeue``); the requeued job, or a later ``sbatch job.slurm``,
finds the stopped run and continues it with ``twoview resume run``.  A job that wrote no new checkpoint is
not requeued again, so a time limit too short for one checkpoint interval cannot loop.
"""

from __future__ import annotations

import re
import shlex
import sys
from dataclasses import dataclass
from pathlib import Path

from ..engines import get_engine
from ..engines.lammps.loader import executable
from ..errors import EngineUnavailable, InputError

# Slurm's time formats; fields after the first are bounded (minutes and seconds below 60, hours after days
# below 24)
_TIME_FORMATS = (
    (re.compile(r"(\d{1,6})"), ("m",)),
    (re.compile(r"(\d{1,6}):(\d{1,2})"), ("m", "s")),
    (re.compile(r"(\d{1,5}):(\d{1,2}):(\d{1,2})"), ("h", "m", "s")),
    (re.compile(r"(\d{1,4})-(\d{1,2})"), ("d", "h")),
    (re.compile(r"(\d{1,4})-(\d{1,2}):(\d{1,2})"), ("d", "h", "m")),
    (re.compile(r"(\d{1,4})-(\d{1,2}):(\d{1,2}):(\d{1,2})"), ("d", "h", "m", "s")),
)
TIME_FORMATS = "MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS"
_UNIT = {"d": 86400, "h": 3600, "m": 60, "s": 1}
_BOUND = {"h": 24, "m": 60, "s": 60}
_WORD = {"h": "hours", "m": "minutes", "s": "seconds"}

_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+-]{0,63}")  # partitions, accounts, QOS, job names
_NAME_LIST = re.compile(rf"{_NAME.pattern}(,{_NAME.pattern})*")  # Slurm accepts a list of partitions
_KEY = re.compile(r"[a-z][a-z0-9-]{0,39}")
_VALUE = re.compile(r"[A-Za-z0-9_.,:=@%+/-]{1,200}")
# keys the script sets itself or that have an option of their own
RESERVED = {"job-name": "the scene's name", "ntasks": "--np", "cpus-per-task": "--threads", "time": "--time-limit",
            "partition": "--partition", "account": "--account", "qos": "--qos", "signal": "the script's own signal",
            "array": "the number of study points", "requeue": "--slurm-resumable", "open-mode": "the script",
            "chdir": "the folder the script is submitted from"}
SIGNAL_LEAD = 60  # seconds before the wall-time limit that Slurm sends the batch shell SIGUSR1
MIN_RESUMABLE_SECONDS = 600  # a shorter limit leaves too little between the start and the warning signal


def parse_time_limit(text: str) -> int:
    """Seconds of a Slurm time limit (``--time-limit``) in one of Slurm's formats; InputError otherwise."""
    for pattern, units in _TIME_FORMATS:
        m = pattern.fullmatch(text.strip())
        if m is None:
            continue
        fields = [int(g) for g in m.groups()]
        for k, (unit, value) in enumerate(zip(units, fields)):
            if k > 0 and value >= _BOUND[unit]:
                raise InputError(f"--time-limit {text!r}: {_WORD[unit]} must be below {_BOUND[unit]} there "
                                 f"(formats: {TIME_FORMATS})")
        seconds = sum(_UNIT[u] * v for u, v in zip(units, fields))
        if seconds <= 0:
            raise InputError(f"--time-limit {text!r} is zero; give a positive limit ({TIME_FORMATS})")
        return seconds
    raise InputError(f"--time-limit {text!r} is not a Slurm time limit; accepted: {TIME_FORMATS}, e.g. 90, "
                     "02:00:00 or 1-12")


def check_name(text: str, option: str, allow_list: bool = False) -> str:
    if not (_NAME_LIST if allow_list else _NAME).fullmatch(text):
        raise InputError(f"{option} {text!r} is not accepted: use letters, digits, '_', '.', '+' and '-' "
                         f"(at most 64 characters{', names separated by commas' if allow_list else ''})")
    return text


@dataclass(frozen=True)
class SlurmRequest:
    """What the user asked of the batch system: the time limit and the pass-through options, all checked."""

    time_limit: str | None = None
    time_seconds: int | None = None
    partition: str | None = None
    account: str | None = None
    qos: str | None = None
    extra: tuple = ()  # (key, value or None) for --sbatch KEY=VALUE / --sbatch KEY


def slurm_request(time_limit=None, partition=None, account=None, qos=None, sbatch=()) -> SlurmRequest:
    """Check the Slurm options of the command line; InputError (one line naming the option) on a bad one."""
    seconds = parse_time_limit(time_limit) if time_limit is not None else None
    extra, seen = [], set()
    for item in sbatch:
        key, eq, value = item.partition("=")
        key = key.strip().removeprefix("--")
        if not _KEY.fullmatch(key):
            raise InputError(f"--sbatch {item!r}: the key must be a Slurm option name in lower case, e.g. "
                             "--sbatch mem=4G or --sbatch exclusive")
        if key in RESERVED:
            raise InputError(f"--sbatch {key}: set by {RESERVED[key]}, not through --sbatch")
        if key in seen:
            raise InputError(f"--sbatch {key} is given twice")
        if eq and not _VALUE.fullmatch(value):
            raise InputError(f"--sbatch {item!r}: the value may hold letters, digits and _ . , : = @ % + / - only "
                             "(at most 200 characters)")
        seen.add(key)
        extra.append((key, value if eq else None))
    return SlurmRequest(
        time_limit=time_limit.strip() if time_limit is not None else None, time_seconds=seconds,
        partition=check_name(partition, "--partition", allow_list=True) if partition is not None else None,
        account=check_name(account, "--account") if account is not None else None,
        qos=check_name(qos, "--qos") if qos is not None else None, extra=tuple(extra))


def signal_lead(req: SlurmRequest) -> int:
    """Seconds before the limit for the warning signal: SIGNAL_LEAD, less for short limits (a tenth of them)."""
    if req.time_seconds is None:
        return SIGNAL_LEAD
    return max(1, min(SIGNAL_LEAD, req.time_seconds // 10))


def _directives(req: SlurmRequest, job_name: str, ntasks: int, cpus: int, output: str, error: str,
                more=()) -> list[str]:
    opts = [("job-name", check_name(job_name, "the job name")), ("ntasks", str(int(ntasks))),
            ("cpus-per-task", str(int(cpus)))]
    if req.time_limit is not None:
        opts.append(("time", req.time_limit))
    keys = {k for k, _ in req.extra}
    opts += [(k, v) for k, v in (("output", output), ("error", error)) if k not in keys]
    opts += list(more)
    opts += [(k, v) for k, v in (("partition", req.partition), ("account", req.account), ("qos", req.qos)) if v]
    opts += list(req.extra)
    return [f"#SBATCH --{k}" if v is None else f"#SBATCH --{k}={shlex.quote(v)}" for k, v in opts]


def _tool(name: str) -> str:
    """The path of ``name`` beside this Python (as the engine finds lmp and mpiexec), or the bare name."""
    if name == "twoview":
        cand = Path(sys.executable).parent / "twoview"
        return str(cand) if cand.exists() else "twoview"
    try:
        return executable(name)
    except EngineUnavailable:
        return name


def _preamble(marker: str, hint: str) -> list[str]:
    """set -euo pipefail, the change to the script's folder and ``tool``: a recorded path, else PATH."""
    return [
        "set -euo pipefail",
        "",
        "# the folder of this script: where sbatch was run (Slurm runs a copy of the script), else the script's own",
        f"if [ -n \"${{SLURM_SUBMIT_DIR:-}}\" ] && [ -f \"$SLURM_SUBMIT_DIR/{marker}\" ]; then",
        "    cd \"$SLURM_SUBMIT_DIR\"",
        f"elif [ -f \"$(dirname \"${{BASH_SOURCE[0]}}\")/{marker}\" ]; then",
        "    cd \"$(dirname \"${BASH_SOURCE[0]}\")\"",
        "else",
        f"    echo {shlex.quote('twoview job: ' + hint)} >&2",
        "    exit 2",
        "fi",
        "",
        "# the executable recorded when the script was written, else the first on PATH",
        "tool() {",
        "    if [ -x \"$1\" ]; then printf '%s\\n' \"$1\"; return; fi",
        "    command -v \"$2\" || { echo \"twoview job: $2 not found (not at $1, not on PATH)\" >&2; return 1; }",
        "}",
        f"TWOVIEW=$(tool {shlex.quote(_tool('twoview'))} twoview)",
    ]


# wait for the background child; a trapped signal interrupts `wait`, so wait again for its real exit status
_WAIT = ["child_status=0",
         "wait \"$child\" || child_status=$?",
         "while kill -0 \"$child\" 2>/dev/null; do child_status=0; wait \"$child\" || child_status=$?; done"]


def deck_job_script(job_name: str, req: SlurmRequest, ranks: int = 1, threads: int = 1) -> str:
    """``job.slurm`` of a bare-``lmp`` deck: srun (or mpiexec) lmp -in in.lmp, then twoview collect ."""
    lead = signal_lead(req)
    lines = ["#!/bin/bash",
             *_directives(req, job_name, ranks, threads, "../%x-%j.out", "../%x-%j.err",
                          [("signal", f"B:USR1@{lead}")]),
             "#",
             f"# twoview deck job for scene {job_name}: submit from this folder with  sbatch job.slurm",
             "# (or run it with  bash job.slurm  outside Slurm).  A bare lmp deck writes no restart files: at the",
             "# wall-time warning (SIGUSR1) LAMMPS is stopped and the run directory is collected as interrupted.",
             "",
             *_preamble("in.lmp", "submit job.slurm from the folder it is in: cd DIR && sbatch job.slurm"),
             f"LMP=$(tool {shlex.quote(_tool('lmp'))} lmp)",
             f"export OMP_NUM_THREADS={int(threads)}",
             "",
             "stop_lammps() {",
             "    echo \"twoview job: $1: stopping LAMMPS; the run directory is collected as interrupted\" >&2",
             "    kill -TERM \"$child\" 2>/dev/null || true",
             "}",
             "trap 'stop_lammps \"wall-time limit near (SIGUSR1)\"' USR1",
             "trap 'stop_lammps \"terminated (SIGTERM)\"' TERM",
             "if command -v srun >/dev/null 2>&1; then",
             f"    srun --ntasks={int(ranks)} --cpus-per-task={int(threads)} \"$LMP\" -in in.lmp &",
             "else",
             f"    MPIEXEC=$(tool {shlex.quote(_tool('mpiexec'))} mpiexec)",
             f"    \"$MPIEXEC\" -np {int(ranks)} \"$LMP\" -in in.lmp &",
             "fi",
             "child=$!",
             *_WAIT,
             "trap '' USR1 TERM",
             "",
             "# summary.json: the status says what the run did (ok only when every step ran, every output complete)",
             "collect_status=0",
             "\"$TWOVIEW\" collect . || collect_status=$?",
             "if [ \"$collect_status\" -eq 0 ] && [ \"$child_status\" -ne 0 ]; then",
             "    echo \"twoview job: LAMMPS exited with status $child_status\" >&2",
             "    exit \"$child_status\"",
             "fi",
             "exit \"$collect_status\"",
             ""]
    return "\n".join(lines)


def resumable_job_script(job_name: str, req: SlurmRequest, checkpoint_every: int, threads: int = 1) -> str:
    """``job.slurm`` that runs the deck's scene in-process with checkpoints into ``run/`` and continues it after a
    wall-time limit: at SIGUSR1 the run stops at its last checkpoint and the job requeues itself."""
    lead = signal_lead(req)
    run = ["\"$TWOVIEW\"", "run", "scene.toml", "--engine", "lammps", "--checkpoint-every", str(int(checkpoint_every)),
           "-o", "run"]
    lines = ["#!/bin/bash",
             *_directives(req, job_name, 1, threads, "../%x-%j.out", "../%x-%j.err",
                          [("signal", f"B:USR1@{lead}"), ("requeue", None), ("open-mode", "append")]),
             "#",
             f"# twoview resumable job for scene {job_name}: submit from this folder with  sbatch job.slurm.",
             f"# Runs the scene in-process with a checkpoint every {int(checkpoint_every)} steps into run/; at the",
             "# wall-time warning (SIGUSR1) it stops at the last checkpoint and requeues itself, and the next start",
             "# continues with  twoview resume run.",
             "",
             *_preamble("scene.toml", "submit job.slurm from the folder it is in: cd DIR && sbatch job.slurm"),
             f"export OMP_NUM_THREADS={int(threads)}",
             "",
             "if [ -f run/summary.json ]; then",
             "    echo 'twoview job: run/ is complete already; verifying it'",
             "    exec \"$TWOVIEW\" check run",
             "fi",
             "checkpoint_mark() { cat .run.partial-*/checkpoint.json 2>/dev/null || true; }",
             "before=$(checkpoint_mark)",
             "if compgen -G '.run.partial-*/resume.json' >/dev/null; then",
             "    echo 'twoview job: continuing the stopped run from its last checkpoint'",
             "    command=(\"$TWOVIEW\" resume run)",
             "else",
             f"    command=({' '.join(run)})",
             "fi",
             "near_limit=0",
             "trap 'near_limit=1; kill -TERM \"$child\" 2>/dev/null || true' USR1",
             "trap 'kill -TERM \"$child\" 2>/dev/null || true' TERM",
             "\"${command[@]}\" &",
             "child=$!",
             *_WAIT,
             "trap '' USR1 TERM",
             "if [ \"$near_limit\" = 1 ] && [ \"$child_status\" -eq 143 ]; then",
             "    if [ \"$(checkpoint_mark)\" = \"$before\" ]; then",
             "        echo 'twoview job: no new checkpoint in this job, so it is not requeued: give a longer --time-limit' \\",
             "             'or a smaller --checkpoint-every, then sbatch job.slurm continues the run' >&2",
             "    elif [ -n \"${SLURM_JOB_ID:-}\" ] && command -v scontrol >/dev/null 2>&1; then",
             "        echo \"twoview job: stopped at the last checkpoint; requeueing job $SLURM_JOB_ID\" >&2",
             "        scontrol requeue \"$SLURM_JOB_ID\"",
             "    else",
             "        echo 'twoview job: stopped at the last checkpoint; continue with: sbatch job.slurm' >&2",
             "    fi",
             "fi",
             "exit \"$child_status\"",
             ""]
    return "\n".join(lines)


def array_script(job_name: str, req: SlurmRequest, n_tasks: int, plan_file: str) -> str:
    """``study.slurm``: a job array of ``n_tasks`` tasks, task i runs study point i (``twoview study run-point``)."""
    lines = ["#!/bin/bash",
             *_directives(req, job_name, 1, 1, "logs/%x-%A_%a.out", "logs/%x-%A_%a.err",
                          [("array", f"0-{int(n_tasks) - 1}")]),
             "#",
             f"# twoview study of scene {job_name}: {int(n_tasks)} points, one array task each; submit from this",
             "# folder with  sbatch study.slurm,  then  twoview study collect .  writes study.json.",
             "",
             *_preamble(plan_file, "submit study.slurm from the folder it is in: cd DIR && sbatch study.slurm"),
             "export OMP_NUM_THREADS=1",
             ": \"${SLURM_ARRAY_TASK_ID:?runs as a Slurm array task (sbatch study.slurm), or set SLURM_ARRAY_TASK_ID}\"",
             "exec \"$TWOVIEW\" -q study run-point . \"$SLURM_ARRAY_TASK_ID\"",
             ""]
    return "\n".join(lines)


def deck_job(scene, req: SlurmRequest, ranks: int = 1, resumable: bool = False,
             checkpoint_every: int | None = None) -> str:
    """The text of ``job.slurm`` for the deck of ``scene`` (already prepared for LAMMPS); InputError where the
    request cannot be met."""
    threads = int(scene.lammps.threads or 1)
    if not resumable:
        if checkpoint_every is not None:
            raise InputError("--checkpoint-every applies with --slurm-resumable (a bare lmp deck writes no "
                             "checkpoints)")
        return deck_job_script(scene.name, req, ranks, threads)
    if ranks != 1:
        raise InputError("--slurm-resumable runs the deck in-process on one rank (LAMMPS checkpoints are written "
                         "in-process): drop --np, or use --slurm without resume")
    problem = get_engine("lammps").checkpoint_problem(scene, 1)
    if problem:
        raise InputError(f"--slurm-resumable: {problem}")
    if req.time_seconds is not None and req.time_seconds < MIN_RESUMABLE_SECONDS:
        raise InputError(f"--slurm-resumable needs a --time-limit of at least {MIN_RESUMABLE_SECONDS // 60} minutes "
                         f"(the job is warned {SIGNAL_LEAD} s, and up to a minute more, before its limit)")
    steps = scene.run.steps
    every = checkpoint_every if checkpoint_every is not None else max(1, steps // 20)
    if every >= steps:
        raise InputError(f"--checkpoint-every {every} is not below the run's {steps} steps: no checkpoint would "
                         "be written")
    return resumable_job_script(scene.name, req, every, threads)
