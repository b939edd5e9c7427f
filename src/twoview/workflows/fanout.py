"""The runs of a study on a local process pool (``--jobs N``): results in the order of the tasks, whatever the
order they finish in, so that a study's numbers do not depend on N.

Workers are started with ``spawn`` (a fresh interpreter each): LAMMPS's MPI library, numba's threads and the
CLI's signal handlers are not carried into them by a fork.  Each task is a module-level function and plain
arguments.  On Ctrl-C or SIGTERM, or when one task fails, the other workers are ended and the error is raised,
so the study's staging folder is removed as for a sequential study.  A worker dies with the process that
started it (Linux's parent-death signal, set as each worker starts), so a study killed with SIGKILL, which
runs no cleanup, leaves no worker computing on.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from ..errors import EngineError, InputError


def check_jobs(jobs: int, oversubscribe: bool = False) -> int:
    """``jobs`` if acceptable: at least 1, at most the cores unless ``oversubscribe``."""
    cores = os.cpu_count() or 1
    if jobs < 1:
        raise InputError(f"--jobs {jobs}: give at least 1")
    if jobs > cores and not oversubscribe:
        raise InputError(f"--jobs {jobs} is more processes than the {cores} cores of this machine; add "
                         "--oversubscribe to run them anyway")
    return jobs


PR_SET_PDEATHSIG = 1  # prctl(2)


def die_with_parent(parent: int) -> None:
    """Pool initializer: SIGKILL this worker when the process that started it dies (prctl(2),
    PR_SET_PDEATHSIG; Linux only, elsewhere nothing), and end it now if that process is gone already."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:  # the parent died before the signal was set: the worker was adopted
        os._exit(1)


class _Report:
    """One line per finished task on stderr: its count, what it was, how it ended, and the time left."""

    def __init__(self, what: str, total: int, enabled: bool):
        self.what, self.total, self.enabled, self.done = what, total, enabled, 0
        self.t0 = time.perf_counter()

    def finished(self, text: str) -> None:
        self.done += 1
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.t0
        left = elapsed / self.done * (self.total - self.done)
        tail = f"about {left:.0f} s left" if self.done < self.total else f"all done in {elapsed:.1f} s"
        print(f"{self.what} [{self.done}/{self.total}] {text}; {tail}", file=sys.stderr, flush=True)


def run_tasks(fn, tasks: list, jobs: int = 1, progress: bool = True, what: str = "study",
              describe=lambda task, result: "done") -> list:
    """``[fn(*task) for task in tasks]``, on ``jobs`` worker processes when ``jobs`` > 1.

    ``describe(task, result)``: the text of a task's progress line."""
    report = _Report(what, len(tasks), progress)
    if jobs <= 1 or len(tasks) <= 1:
        results = []
        for task in tasks:
            results.append(fn(*task))
            report.finished(describe(task, results[-1]))
        return results
    results: list = [None] * len(tasks)
    pool = ProcessPoolExecutor(max_workers=min(jobs, len(tasks)), mp_context=multiprocessing.get_context("spawn"),
                               initializer=die_with_parent, initargs=(os.getpid(),))
    try:
        pending = {pool.submit(fn, *task): k for k, task in enumerate(tasks)}
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                k = pending.pop(fut)
                results[k] = fut.result()  # a task's error is raised here, in the order they are seen
                report.finished(describe(tasks[k], results[k]))
    except BrokenProcessPool as err:
        _end(pool)
        raise EngineError(f"a worker process of --jobs {jobs} ended abruptly ({err}); nothing was written") from None
    except BaseException:
        _end(pool)
        raise
    pool.shutdown()
    return results


def _end(pool: ProcessPoolExecutor) -> None:
    """Cancel what has not started and end the workers now (they hold no state worth waiting for)."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(5)
