"""``twoview collect DIR``: complete a deck that was run outside twoview (bare ``lmp``, mpiexec or srun).

The folder is evidence, not instructions: its scene and deck files must be those ``twoview deck`` recorded in
deck.json (else InputError, nothing written), and how LAMMPS ran is read back from log.lammps.  The summary
records ``ranks`` and ``threads`` as the log states them and ``wall_seconds`` as the sum of LAMMPS's loop times
(float seconds of the run commands; the log's "Total wall time" is whole seconds and adds the setup).

The status is ``error``, never ``ok``, when the log shows another rank count than ``expect_ranks``, more than
one LAMMPS process (banners) or more loop summaries than the deck has run commands (copies of LAMMPS writing
the same files), or an ERROR line (then the message is LAMMPS's own text; a blow-up error is ``unstable``).
"""

from __future__ import annotations

from pathlib import Path

from ..engines.lammps.deck_manifest import verify_manifest
from ..engines.lammps.engine import scan_thermo
from ..engines.lammps.execute import blow_up_advice
from ..engines.lammps.log_record import LogRecord, deck_runs, read_log
from ..errors import InputError
from ..scenes import load_scene
from .run import finish_run

MAX_RANKS = 1 << 20  # far above any machine's MPI job: a larger --expect-ranks is a typing slip


def _counts(rec: LogRecord) -> str:
    return " and ".join(str(r) for r in sorted(rec.ranks)) or "no"


def run_problem(rec: LogRecord, runs: int, expect_ranks: int | None) -> str:
    """Why the log does not show one LAMMPS run of this deck (on ``expect_ranks`` ranks); "" when it does."""
    if rec.banners > 1 or len(rec.loop_seconds) > runs or rec.finished > 1:
        return (f"log.lammps shows {max(rec.banners, 1)} LAMMPS banner(s), {len(rec.loop_seconds)} loop "
                f"summaries for the deck's {runs} run command(s) and {rec.finished} end(s): several LAMMPS copies "
                f"wrote this folder (ranks stated: {_counts(rec)}; a launcher that does not connect MPI, "
                "e.g. srun without --mpi=pmi2, starts one 1-rank copy per task)")
    if len(rec.ranks) > 1:
        return f"log.lammps states {_counts(rec)} MPI ranks: not one run"
    # a log cut before LAMMPS set up its box (killed, its buffer lost) states no count: that run is not ok anyway
    # (no "Total wall time"), and says interrupted; a finished log always states its processor grid
    if expect_ranks is not None and rec.rank_count != expect_ranks and (rec.ranks or rec.finished):
        got = "no rank count" if rec.rank_count is None else f"{rec.rank_count} MPI rank(s)"
        hint = (" (each task a 1-rank copy: a launcher that does not connect MPI, e.g. srun without "
                "--mpi=pmi2)" if rec.rank_count == 1 else "")
        return f"log.lammps shows {got}, not the {expect_ranks} expected{hint}"
    return ""


def _lammps_error(rec: LogRecord, dt: float) -> tuple[str, str] | None:
    if not rec.errors:
        return None
    text = rec.errors[0]
    advice = blow_up_advice(text)
    if advice is not None:
        return "unstable", f"LAMMPS stopped: {text}; {advice} (dt now {dt:g})"
    return "error", f"LAMMPS stopped with ERROR: {text}"


def collect(run_dir, expect_ranks: int | None = None) -> dict:
    """Write summary.json into the deck folder ``run_dir`` and return it.

    ``expect_ranks``: the MPI ranks the deck was launched on (a job's --ntasks); the log must show them."""
    run_dir = Path(run_dir)
    if expect_ranks is not None and (not isinstance(expect_ranks, int) or isinstance(expect_ranks, bool)
                                     or not 1 <= expect_ranks <= MAX_RANKS):
        raise InputError(f"expect_ranks must be a whole number from 1 to {MAX_RANKS}, got {expect_ranks!r}")
    for need in ("scene.toml", "in.lmp"):
        if not (run_dir / need).is_file():
            raise InputError(f"{str(run_dir)!r} lacks {need}: expected a folder written by `twoview deck`")
    if (run_dir / "summary.json").exists():
        raise InputError(f"{str(run_dir)!r} already has a summary.json")
    verify_manifest(run_dir)
    rec = read_log(run_dir / "log.lammps")
    if rec is None and not (run_dir / "thermo.csv").is_file():
        raise InputError(f"{str(run_dir)!r} holds no log.lammps and no thermo.csv: LAMMPS has not run there, or "
                         "stopped before it opened its log (see the launcher's output for its error)")
    scene = load_scene(str(run_dir / "scene.toml"))
    status, message = "ok", ""
    if rec is None:
        status, message = "error", "log.lammps is missing: how LAMMPS ran cannot be verified"
    else:
        problem = run_problem(rec, deck_runs(run_dir / "in.lmp"), expect_ranks)
        failed = _lammps_error(rec, scene.run.dt)
        if problem:
            status, message = "error", problem
        elif failed is not None:
            status, message = failed
    if status == "ok":
        if not (run_dir / "thermo.csv").is_file():
            status, message = "error", "LAMMPS wrote no thermo.csv"
        else:
            status, message = scan_thermo(run_dir, scene.run.dt)
    wall = sum(rec.loop_seconds) if rec is not None and rec.loop_seconds else None
    return finish_run(scene, run_dir, engine="lammps", wall_seconds=wall, force_evaluations=scene.run.steps + 1,
                      status=status, message=message,
                      extra={"ranks": None if rec is None else rec.rank_count,
                             "threads": None if rec is None else rec.thread_count,
                             "expected_ranks": expect_ranks,
                             "collected": "run outside twoview; ranks, threads and wall_seconds (the sum of its "
                             "loop times) from log.lammps"})
