"""Stand-ins for Slurm's commands in the tests of twoview's batch scripts, so that no test reaches a real Slurm
where one is installed: every Slurm command on PATH is a stub that fails loudly, unless a test puts its own fake
before it.  Real-cluster runs are tools/slurm_cluster.sh's business."""

import os
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent
SLURM_COMMANDS = ("sbatch", "srun", "salloc", "scontrol", "scancel", "squeue", "sacct", "sinfo", "sattach")


def write_exe(path: Path, text: str) -> Path:
    path.write_text(text)
    path.chmod(0o755)
    return path


@pytest.fixture(autouse=True)
def no_real_slurm(tmp_path_factory, monkeypatch):
    """A folder of stubs first on PATH: a Slurm command that a test did not fake exits 97 and says so."""
    stubs = tmp_path_factory.mktemp("slurm-stubs")
    for name in SLURM_COMMANDS:
        write_exe(stubs / name, f"#!/bin/sh\necho 'test stub: the real {name} must not be reached' >&2\nexit 97\n")
    monkeypatch.setenv("PATH", f"{stubs}{os.pathsep}{os.environ.get('PATH', '')}")
    for key in [k for k in os.environ if k.startswith(("SLURM_", "SBATCH_", "SRUN_"))]:
        monkeypatch.delenv(key)
    return stubs


# srun as twoview's deck job uses it (srun(1), lammps-facts.md "Slurm"): --mpi=pmi2 gives one N-rank MPI run (here
# the wheel's mpiexec, which the facts find bit-identical to it); --mpi=none, Slurm's MpiDefault, starts N separate
# 1-rank copies of the program; --mpi=pmix makes the wheel's MPICH abort in MPI_Init (its message and srun's as
# tools/slurm_cluster.sh printed them on Slurm 22.05.8).  Every call is logged.
FAKE_SRUN = r"""#!/bin/bash
printf '%s\n' "$*" >> "$FAKE_SRUN_LOG"
n=1; mpi=none
while [[ "$1" == --* ]]; do
    case "$1" in --ntasks=*) n=${1#--ntasks=};; --mpi=*) mpi=${1#--mpi=};; esac
    shift
done
case "$mpi" in
    pmi2) exec MPIEXEC -np "$n" "$@";;
    none) pids=(); for ((k = 0; k < n; k++)); do "$@" & pids+=($!); done
          s=0; for p in "${pids[@]}"; do wait "$p" || s=$?; done; exit "$s";;
    *) echo "Abort(874136592): Fatal error in internal_Init: Internal MPI error!, error stack:" >&2
       echo "internal_Init(70)...............: MPI_Init(argc=0x7ffe4efdb87c, argv=0x7ffe4efdb870) failed" >&2
       echo "MPIR_pmi_init(225)..............: " >&2
       echo "check_MPIR_CVAR_PMI_VERSION(167):  Runtime environment uses unsupported PMI version PMIx. Aborting." >&2
       echo "srun: error: vm: tasks 0-1: Exited with exit code 16" >&2
       exit 16;;
esac
"""


def fake_srun(folder: Path) -> Path:
    folder.mkdir(exist_ok=True)
    write_exe(folder / "srun", FAKE_SRUN.replace("MPIEXEC", shlex.quote(str(BIN / "mpiexec"))))
    return folder


def sbatch_lines(text: str) -> dict:
    """{option: value or None} of the script's `#SBATCH --option[=value]` lines, read as sbatch reads them
    (written independently of the code under test)."""
    out = {}
    for line in text.splitlines():
        if line.startswith("#SBATCH"):
            word = shlex.split(line[len("#SBATCH"):])[0]
            assert word.startswith("--"), line
            key, eq, value = word[2:].partition("=")
            assert key not in out, f"{key} given twice"
            out[key] = value if eq else None
    return out


def as_slurmd_runs(script: Path, spool: Path, env_extra=None, path_dirs=(), **kw):
    """Run ``script`` as slurmd runs a batch job: a copy in its spool folder, the working folder the #SBATCH
    --chdir (or ``cwd``), SLURM_JOB_ID set, a clean environment with the stubs' PATH."""
    spool.mkdir(exist_ok=True)
    copy = spool / "slurm_script"
    copy.write_text(script.read_text())
    cwd = kw.pop("cwd", None) or sbatch_lines(script.read_text())["chdir"]
    env = {"SLURM_JOB_ID": "4242", "SLURM_SUBMIT_DIR": "/", **(env_extra or {})}
    return run_script(copy, env, path_dirs, cwd=cwd, **kw)


def run_script(script: Path, env_extra=None, path_dirs=(), cwd="/", wait=True, timeout=180):
    env = {"PATH": os.pathsep.join([*map(str, path_dirs), os.environ["PATH"]]), "HOME": os.environ.get("HOME", "/"),
           "FAKE_SRUN_LOG": "/dev/null"}
    env.update(env_extra or {})
    p = subprocess.Popen(["bash", str(script)], cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, stdin=subprocess.DEVNULL)
    if not wait:
        return p
    out, err = p.communicate(timeout=timeout)
    return subprocess.CompletedProcess(p.args, p.returncode, out, err)
