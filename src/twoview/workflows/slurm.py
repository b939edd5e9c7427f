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
# below 24).  [0-9], not \d: \d matches every Unicode digit, which int() reads but sbatch does not.
_TIME_FORMATS = (
    (re.compile(r"([0-9]{1,6})"), ("m",)),
    (re.compile(r"([0-9]{1,6}):([0-9]{1,2})"), ("m", "s")),
    (re.compile(r"([0-9]{1,5}):([0-9]{1,2}):([0-9]{1,2})"), ("h", "m", "s")),
    (re.compile(r"([0-9]{1,4})-([0-9]{1,2})"), ("d", "h")),
    (re.compile(r"([0-9]{1,4})-([0-9]{1,2}):([0-9]{1,2})"), ("d", "h", "m")),
    (re.compile(r"([0-9]{1,4})-([0-9]{1,2}):([0-9]{1,2}):([0-9]{1,2})"), ("d", "h", "m", "s")),
)
TIME_FORMATS = "MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS"
_UNIT = {"d": 86400, "h": 3600, "m": 60, "s": 1}
_BOUND = {"h": 24, "m": 60, "s": 60}
_WORD = {"h": "hours", "m": "minutes", "s": "seconds"}

_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+-]{0,63}", re.ASCII)  # partitions, accounts, QOS, job names
_NAME_LIST = re.compile(rf"{_NAME.pattern}(,{_NAME.pattern})*", re.ASCII)  # Slurm accepts a list of partitions
_KEY = re.compile(r"[a-z][a-z0-9-]{0,39}", re.ASCII)
_VALUE = re.compile(r"[A-Za-z0-9_.,:=@%+/-]{1,200}", re.ASCII)
# a folder written into #SBATCH --chdir: no spaces or quotes (sbatch splits its lines on them), no % (a filename
# pattern there)
_FOLDER = re.compile(r"/[A-Za-z0-9_.,+=@:~/-]{0,3000}", re.ASCII)

# sbatch options that --sbatch passes on: resources, placement, mail and scheduling, nothing that changes what
# runs, where its output goes or its environment (sbatch(1), Slurm 22.05).  sbatch's parser (getopt_long) takes
# any unambiguous prefix of a long option as the option itself, so a key must be one of these names exactly.
ALLOWED = frozenset("""
    acctg-freq begin cluster-constraint clusters comment constraint contiguous core-spec cores-per-socket cpu-freq
    cpus-per-gpu deadline delay-boot dependency distribution exclude exclusive gpu-bind gpu-freq gpus gpus-per-node
    gpus-per-socket gpus-per-task gres gres-flags hint hold kill-on-invalid-dep licenses mail-type mail-user
    mcs-label mem mem-bind mem-per-cpu mem-per-gpu mincpus network nice no-kill nodelist nodes ntasks-per-core
    ntasks-per-gpu ntasks-per-node ntasks-per-socket overcommit oversubscribe priority profile propagate
    reservation sockets-per-node spread-job switches thread-spec threads-per-core time-min tmp use-min-nodes
    wait-all-nodes wckey""".split())
# options the script sets itself, or that have an option of their own, or that would run something else, send
# the output elsewhere or change the job's environment
RESERVED = {"job-name": "the deck's or study's folder name", "ntasks": "--np", "cpus-per-task": "--threads",
            "time": "--time-limit", "partition": "--partition", "account": "--account", "qos": "--qos",
            "signal": "the script's own signal", "array": "the number of study points",
            "requeue": "the script", "no-requeue": "the script", "open-mode": "the script",
            "chdir": "the script (the folder it was written in)", "output": "the script", "error": "the script",
            "input": "the script", "wrap": "the script (it would replace the job)",
            "export": "the script (the job's environment)", "export-file": "the script (the job's environment)",
            "get-user-env": "the script (the job's environment)", "uid": "the script", "gid": "the script",
            "container": "the script", "batch": "the script", "nodefile": "the script"}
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
        if key not in ALLOWED:
            raise InputError(_unknown_option(key))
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


def _unknown_option(key: str) -> str:
    """The refusal of an --sbatch key outside the allow-list; sbatch would read a prefix as the full option."""
    longer = sorted(name for name in {*RESERVED, *ALLOWED} if name.startswith(key))
    reserved = [name for name in longer if name in RESERVED]
    if reserved:
        return (f"--sbatch {key}: sbatch would read the abbreviation as --{reserved[0]}, which is set by "
                f"{RESERVED[reserved[0]]}, not through --sbatch")
    if longer:
        return f"--sbatch {key}: give the option's full name ({', '.join('--' + n for n in longer)})"
    return (f"--sbatch {key} is not an sbatch option that twoview passes on (resources, placement, mail and "
            "scheduling options are, e.g. mem, exclusive, constraint, gres, mail-type, dependency)")


def job_name(*parts: str) -> str:
    """A job name from the scene and the folder: Slurm's job-name characters only, at most 64 of them."""
    words = [re.sub(r"[^A-Za-z0-9_.+-]", "_", p, flags=re.ASCII) for p in parts if p]
    if len(words) == 2 and words[0] in words[1]:  # the folder named after the scene says both
        words = words[1:]
    name = "-".join(words).lstrip(".+-") or "twoview"
    return name[:64]


def job_folder(folder) -> str:
    """The absolute folder a script is written in, for its #SBATCH --chdir; InputError if sbatch cannot hold it."""
    text = str(Path(folder).resolve())
    if not _FOLDER.fullmatch(text):
        raise InputError(f"the folder {text!r} cannot be written into a batch script (#SBATCH --chdir): use a path "
                         "of letters, digits and _ . , + = @ : ~ - / (no spaces, quotes or %)")
    return text


def signal_lead(req: SlurmRequest) -> int:
    """Seconds before the limit for the warning signal: SIGNAL_LEAD, less for short limits (a tenth of them)."""
    if req.time_seconds is None:
        return SIGNAL_LEAD
    return max(1, min(SIGNAL_LEAD, req.time_seconds // 10))


def _directives(req: SlurmRequest, name: str, ntasks: int, cpus: int, folder: str, output: str, error: str,
                more=()) -> list[str]:
    """#SBATCH lines; ``folder`` (absolute) is the job's working folder, the outputs are relative to it."""
    opts = [("job-name", check_name(name, "the job name")), ("ntasks", str(int(ntasks))),
            ("cpus-per-task", str(int(cpus)))]
    if req.time_limit is not None:
        opts.append(("time", req.time_limit))
    opts += [("chdir", folder), ("output", output), ("error", error), ("open-mode", "append")]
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


def _preamble(marker: str, script: str) -> list[str]:
    """set -euo pipefail, the change to the job's folder and ``tool``: a recorded path, else PATH."""
    hint = (f"twoview job: $here holds no {marker}: submit the {script} of a twoview folder (sbatch DIR/{script}); "
            f"after moving the folder, sbatch --chdir=NEWDIR NEWDIR/{script}")
    return [
        "set -euo pipefail",
        "",
        "# the job's folder: under Slurm the working folder (#SBATCH --chdir above, or sbatch --chdir=DIR), since",
        "# slurmd runs a copy of this script; outside Slurm (bash job.slurm) the folder this script is in",
        "if [ -n \"${SLURM_JOB_ID:-}\" ]; then here=$PWD; else here=$(cd \"$(dirname \"${BASH_SOURCE[0]}\")\" && pwd); fi",
        f"if [ ! -f \"$here/{marker}\" ]; then",
        f"    echo \"{hint}\" >&2",
        "    exit 2",
        "fi",
        "cd \"$here\"",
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

# the status of summary.json, empty when it is not a JSON object with a status string
_READ_STATUS = ('import json\ntry:\n    s = json.load(open("summary.json"))\nexcept Exception:\n    s = None\n'
                'print(s["status"] if isinstance(s, dict) and isinstance(s.get("status"), str) else "")')

# what LAMMPS and `twoview collect` write in a deck's folder: removed before a deck runs again from step 0
RUN_OUTPUTS = ("summary.json", "thermo.csv", "traj.dump", "control.csv", "log.lammps")


def deck_job_script(name: str, req: SlurmRequest, folder: str, ranks: int = 1, threads: int = 1) -> str:
    """``job.slurm`` of a bare-``lmp`` deck: srun --mpi=pmi2 (or mpiexec) lmp -in in.lmp, then twoview collect .
    with the rank count checked."""
    lead = signal_lead(req)
    n, t = int(ranks), int(threads)
    python = shlex.quote(sys.executable)
    lines = ["#!/bin/bash",
             *_directives(req, name, n, t, folder, "../%x-%j.out", "../%x-%j.err",
                          [("signal", f"B:USR1@{lead}")]),
             "#",
             f"# twoview deck job {name}: sbatch job.slurm (from any folder: sbatch {folder}/job.slurm), or",
             "# bash job.slurm outside Slurm.  A bare lmp deck writes no restart files: at the wall-time warning",
             "# (SIGUSR1) LAMMPS is stopped and the run directory is collected as interrupted; a job started again",
             "# (scontrol requeue, sbatch once more) keeps a finished run and runs an unfinished one from step 0.",
             "",
             *_preamble("in.lmp", "job.slurm"),
             f"LMP=$(tool {shlex.quote(_tool('lmp'))} lmp)",
             f"export OMP_NUM_THREADS={t}",
             f"READ_STATUS={shlex.quote(_READ_STATUS)}",
             "",
             "# a finished run (status ok or unstable) is kept and verified; what an unfinished attempt wrote goes",
             "status=''",
             "if [ -f summary.json ]; then",
             f"    PYTHON=$(tool {python} python3)",
             "    status=$(\"$PYTHON\" -c \"$READ_STATUS\" 2>/dev/null || true)",
             "fi",
             "case \"$status\" in ok|unstable)",
             "    echo \"twoview job: the run in $here is finished already (status $status); verifying it\"",
             "    exec \"$TWOVIEW\" check . ;;",
             "esac",
             "stale=()",
             f"for f in {' '.join(RUN_OUTPUTS)}; do if [ -e \"$f\" ]; then stale+=(\"$f\"); fi; done",
             "if [ \"${#stale[@]}\" -gt 0 ]; then",
             "    echo \"twoview job: an earlier attempt left ${stale[*]} without a finished run: removed; the deck "
             "runs from step 0\" >&2",
             "    rm -f -- \"${stale[@]}\"",
             "fi",
             "",
             "# srun --mpi=pmi2: the wheel's MPICH speaks PMI-1/PMI-2 only; under Slurm's default MpiDefault=none a",
             "# bare srun starts N separate 1-rank copies of LAMMPS.  SLURM_MPI_TYPE, where set, is the user's choice.",
             "# --kill-on-bad-exit: a rank that fails (MPI_Init) ends the step, instead of the others waiting for it.",
             "if [ -n \"${SLURM_JOB_ID:-}\" ] && command -v srun >/dev/null 2>&1; then",
             "    mpi=${SLURM_MPI_TYPE:-pmi2}",
             "    if [ \"$mpi\" != pmi2 ]; then",
             "        echo \"twoview job: SLURM_MPI_TYPE=$mpi: the MPI of the lammps wheel speaks PMI-1/PMI-2 only "
             "(srun --mpi=pmi2); unset SLURM_MPI_TYPE if LAMMPS fails to start\" >&2",
             "    fi",
             "    # a session of its own for each rank (setsid), as mpiexec gives them: srun starts a step's tasks in one",
             "    # session, and where the kernel shares CPU time per session (CFS autogroup) the ranks then share one",
             "    # share of a busy node, and MPICH's busy-polling ranks wait for each other 4-6x longer",
             "    session=(); if command -v setsid >/dev/null 2>&1; then session=(setsid -w); fi",
             f"    launch=(srun \"--mpi=$mpi\" --ntasks={n} --cpus-per-task={t} --kill-on-bad-exit=1 \"${{session[@]}}\" "
             "\"$LMP\" -in in.lmp)",
             "    # MPICH names its shared-memory segment after the job and step ids, and a rank killed in an earlier",
             "    # attempt of this job (scontrol requeue) leaves it behind: MPI_Init then fails on the stale one.  A",
             "    # restarted job therefore runs LAMMPS as a step number no earlier attempt used.",
             "    for ((k = 0; k < ${SLURM_RESTART_COUNT:-0}; k++)); do srun --ntasks=1 --cpus-per-task=1 true; done",
             "else",
             f"    launch=(\"$(tool {shlex.quote(_tool('mpiexec'))} mpiexec)\" -np {n} \"$LMP\" -in in.lmp)",
             "fi",
             "echo \"twoview job: ${launch[*]}\"",
             "errors=$(mktemp \"${TMPDIR:-/tmp}/twoview-job.XXXXXX\")",
             "trap 'rm -f \"$errors\"' EXIT",
             "stopped=0",
             "stop_lammps() {",
             "    stopped=1",
             "    echo \"twoview job: $1: stopping LAMMPS; the run directory is collected as interrupted\" >&2",
             "    kill -TERM \"$child\" 2>/dev/null || true",
             "}",
             "trap 'stop_lammps \"wall-time limit near (SIGUSR1)\"' USR1",
             "trap 'stop_lammps \"terminated (SIGTERM)\"' TERM",
             "\"${launch[@]}\" 2>\"$errors\" &",
             "child=$!",
             *_WAIT,
             "trap '' USR1 TERM",
             "cat \"$errors\" >&2",
             "",
             "# LAMMPS's own failure: its exit status and last ERROR line (log.lammps), else the last line on stderr",
             "# that is not srun's (an MPI that cannot start writes no log: the end of MPICH's error stack), else srun's",
             "failure=''",
             "if [ \"$child_status\" -ne 0 ] && [ \"$stopped\" = 0 ]; then",
             "    last=$(grep -h '^ERROR' log.lammps 2>/dev/null | tail -n 1 || true)",
             "    if [ -z \"$last\" ]; then",
             "        last=$(grep -Ev '^[[:space:]]*$|^(srun|slurmstepd)' \"$errors\" | tail -n 1 || true)",
             "    fi",
             "    if [ -z \"$last\" ]; then last=$(grep -v '^[[:space:]]*$' \"$errors\" | tail -n 1 || true); fi",
             "    failure=\"LAMMPS (${launch[*]}) exited with status $child_status${last:+: $last}\"",
             "fi",
             "if [ -n \"$failure\" ] && [ ! -f thermo.csv ]; then",
             "    echo \"twoview job: $failure; it wrote no thermo.csv, so there is nothing to collect\" >&2",
             "    exit \"$child_status\"",
             "fi",
             "",
             f"# summary.json: the status says what the run did; collect checks that LAMMPS ran as one {n}-rank run",
             "collect_status=0",
             f"\"$TWOVIEW\" collect . --expect-ranks {n} || collect_status=$?",
             "if [ -n \"$failure\" ]; then",
             "    echo \"twoview job: $failure\" >&2",
             "    if [ \"$collect_status\" -ne 0 ]; then exit \"$collect_status\"; fi",
             "    exit \"$child_status\"",
             "fi",
             "exit \"$collect_status\"",
             ""]
    return "\n".join(lines)


def resumable_job_script(name: str, req: SlurmRequest, folder: str, checkpoint_every: int, threads: int = 1) -> str:
    """``job.slurm`` that runs the deck's scene in-process with checkpoints into ``run/`` and continues it after a
    wall-time limit: at SIGUSR1 the run stops at its last checkpoint and the job requeues itself."""
    lead = signal_lead(req)
    run = ["\"$TWOVIEW\"", "run", "scene.toml", "--engine", "lammps", "--checkpoint-every", str(int(checkpoint_every)),
           "-o", "run"]
    lines = ["#!/bin/bash",
             *_directives(req, name, 1, threads, folder, "../%x-%j.out", "../%x-%j.err",
                          [("signal", f"B:USR1@{lead}"), ("requeue", None)]),
             "#",
             f"# twoview resumable job {name}: sbatch job.slurm (from any folder: sbatch {folder}/job.slurm).",
             f"# Runs the scene in-process with a checkpoint every {int(checkpoint_every)} steps into run/; at the",
             "# wall-time warning (SIGUSR1) it stops at the last checkpoint and requeues itself, and the next start",
             "# continues with  twoview resume run.",
             "",
             *_preamble("scene.toml", "job.slurm"),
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


def array_script(name: str, req: SlurmRequest, folder: str, n_tasks: int, plan_file: str, tags) -> str:
    """``study.slurm``: a job array of ``n_tasks`` tasks, task i runs study point i (``twoview study run-point``);
    each task renames itself after its point (``tags[i]``) where Slurm lets it."""
    names = [job_name(name, tag) for tag in tags]
    for tag in names:
        check_name(tag, "a study point's job name")
    lines = ["#!/bin/bash",
             *_directives(req, name, 1, 1, folder, "logs/%x-%A_%a.out", "logs/%x-%A_%a.err",
                          [("array", f"0-{int(n_tasks) - 1}")]),
             "#",
             f"# twoview study {name}: {int(n_tasks)} points, one array task each; sbatch study.slurm (from any",
             f"# folder: sbatch {folder}/study.slurm), then in this folder  twoview study collect .  writes study.json.",
             "",
             *_preamble(plan_file, "study.slurm"),
             "export OMP_NUM_THREADS=1",
             ": \"${SLURM_ARRAY_TASK_ID:?runs as a Slurm array task (sbatch study.slurm), or set SLURM_ARRAY_TASK_ID}\"",
             f"points=({' '.join(names)})",
             "if [ \"$SLURM_ARRAY_TASK_ID\" -ge 0 ] 2>/dev/null && [ \"$SLURM_ARRAY_TASK_ID\" -lt \"${#points[@]}\" ]; then",
             "    point=${points[$SLURM_ARRAY_TASK_ID]}",
             "    echo \"twoview study task $SLURM_ARRAY_TASK_ID: point $point\"",
             "    # the task's job name says its point (squeue, sacct); Slurm may refuse it, which changes nothing else",
             "    if [ -n \"${SLURM_JOB_ID:-}\" ] && command -v scontrol >/dev/null 2>&1; then",
             "        scontrol update JobId=\"$SLURM_JOB_ID\" JobName=\"$point\" >/dev/null 2>&1 || true",
             "    fi",
             "fi",
             "exec \"$TWOVIEW\" -q study run-point . \"$SLURM_ARRAY_TASK_ID\"",
             ""]
    return "\n".join(lines)


def deck_job(scene, req: SlurmRequest, folder, ranks: int = 1, resumable: bool = False,
             checkpoint_every: int | None = None) -> str:
    """The text of ``job.slurm`` for the deck of ``scene`` (already prepared for LAMMPS) to be written in
    ``folder``; InputError where the request cannot be met."""
    threads = int(scene.lammps.threads or 1)
    where = job_folder(folder)
    name = job_name(scene.name, Path(where).name)
    if not resumable:
        if checkpoint_every is not None:
            raise InputError("--checkpoint-every applies with --slurm-resumable (a bare lmp deck writes no "
                             "checkpoints)")
        return deck_job_script(name, req, where, ranks, threads)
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
    return resumable_job_script(name, req, where, every, threads)
