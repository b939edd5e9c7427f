"""What ran, read back from ``log.lammps``: MPI ranks, OpenMP threads, loop times, LAMMPS's errors.

A deck run outside twoview (bare ``lmp``, ``mpiexec``, ``srun``) leaves only its log to say how it ran.  The
lines read here, as LAMMPS 22 Jul 2025 writes them (the banner in ``src/lammps.cpp``, the processor grid in
``src/comm.cpp``, the loop summary in ``src/finish.cpp``):

- ``LAMMPS (22 Jul 2025 - Update 4)``: the banner, once per LAMMPS process that writes the log;
- ``  2 by 1 by 1 MPI processor grid``: the ranks of the run (the product), each time a box is set up;
- ``Loop time of 0.367672 on 2 procs for 10240 steps with 8 atoms``: one per ``run`` command, "procs" being
  ranks times threads, the time in seconds as a float;
- ``45.8% CPU use with 2 MPI tasks x 1 OpenMP threads``: after each loop time, ranks and threads apart;
- ``  using 1 OpenMP thread(s) per MPI task`` / ``set 2 OpenMP thread(s) per MPI task`` (``package omp``);
- ``ERROR: ...`` / ``ERROR on proc 1: ...``: why LAMMPS stopped;
- ``Total wall time: 0:00:00``: the last line of a LAMMPS that finished (whole seconds).

Two independent 1-rank copies started by a launcher that does not speak the MPI library's process-management
interface (``srun`` without ``--mpi=pmi2`` for the mpich wheel) write the same log: it then shows 1 rank where
2 were asked, and, where their writes do not overlap exactly, two banners and twice the loop summaries.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

_BANNER = re.compile(r"^LAMMPS \(", re.M)
_GRID = re.compile(r"^\s*(\d+) by (\d+) by (\d+) MPI processor grid", re.M)
_LOOP = re.compile(r"^Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps", re.M)
_TASKS = re.compile(r"CPU use with (\d+) MPI tasks x (\d+) OpenMP threads", re.M)
_THREADS = re.compile(r"^\s*(?:using|set) (\d+) OpenMP thread\(s\) per MPI task", re.M)
_ERROR = re.compile(r"^ERROR(?: on proc \d+)?: (.*)$", re.M)
_TOTAL = re.compile(r"^Total wall time: ", re.M)


@dataclass(frozen=True)
class LogRecord:
    banners: int  # LAMMPS processes that wrote the log (their banners)
    ranks: set  # every rank count the log states (grids and CPU-use lines); one element for a sound run
    threads: set  # every OpenMP thread count per rank stated by a loop summary (else by the package lines)
    loop_seconds: list = field(default_factory=list)  # one per completed run command
    loop_steps: list = field(default_factory=list)
    errors: list = field(default_factory=list)  # LAMMPS's error texts, without the source location
    finished: int = 0  # "Total wall time" lines

    @property
    def rank_count(self) -> int | None:
        return next(iter(self.ranks)) if len(self.ranks) == 1 else None

    @property
    def thread_count(self) -> int | None:
        return next(iter(self.threads)) if len(self.threads) == 1 else None


def _without_source(text: str) -> str:
    """An error text without LAMMPS's trailing "(src/...cpp:123)"."""
    return re.sub(r"\s*\((?:\S*/)?src/[^)]*\)\s*$", "", text.strip())


def read_log(path: Path) -> LogRecord | None:
    """The record of ``log.lammps`` at ``path``; None when there is no such file."""
    path = Path(path)
    if not path.is_file():
        return None
    text = path.read_text(errors="replace")
    ranks = {int(a) * int(b) * int(c) for a, b, c in _GRID.findall(text)}
    tasks = _TASKS.findall(text)
    ranks |= {int(n) for n, _ in tasks}
    threads = {int(t) for _, t in tasks} or {int(t) for t in _THREADS.findall(text)[-1:]}
    loops = _LOOP.findall(text)
    return LogRecord(banners=len(_BANNER.findall(text)), ranks=ranks, threads=threads,
                     loop_seconds=[float(t) for t, _, _ in loops], loop_steps=[int(s) for _, _, s in loops],
                     errors=[_without_source(e) for e in _ERROR.findall(text)], finished=len(_TOTAL.findall(text)))


def deck_runs(in_lmp: Path) -> int:
    """How many ``run`` commands a deck's in.lmp holds (each prints one loop summary)."""
    return sum(1 for ln in Path(in_lmp).read_text(errors="replace").splitlines() if re.match(r"run\s+\d", ln))
