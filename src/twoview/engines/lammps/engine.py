"""Run a scene on LAMMPS: write the deck, execute it, and finish the run directory."""

from __future__ import annotations


from ...errors import EngineError
from ...rundir import staged
from ..common import finish_run
from .deck import write_deck
from .execute import _first_bad, run_inprocess, run_mpiexec
from .loader import lammps_version
from .tabulation import pair_force_error


def scan_thermo(folder, dt: float) -> tuple[str, str]:
    """Status from thermo.csv after a run that could not be watched (mpiexec, bare lmp)."""
    bad = _first_bad(folder, dt)
    return ("unstable", bad) if bad else ("ok", "")


def potential_record(scene, ex) -> dict:
    """How LAMMPS represented each pair potential, and its measured force error."""
    pairs = [o for o in scene.interactions if o.kind == "pair"]
    if not pairs:
        return {}
    p = pairs[0]
    rec = {"representation": p.representation}
    if p.representation == "table":
        rec.update(points=p.table_points, style=p.table_style, spacing=p.table_spacing, inner_cutoff=p.table_rlo)
    rec["force_error"] = ex.measurements or "not measured (run under mpiexec)"
    return {"potential": rec}


def run(scene, out_dir, np_ranks: int = 1, progress: bool = True) -> dict:
    deck = write_deck(scene)
    version = lammps_version()
    label = f"lammps/verlet {scene.name}" + (f" (mpiexec -np {np_ranks})" if np_ranks > 1 else "")
    error = None
    with staged(out_dir) as stage:
        deck.write(stage)
        try:
            if np_ranks > 1:
                ex = run_mpiexec(deck, stage, np_ranks, label, progress)
                ex.status, ex.message = scan_thermo(stage, scene.run.dt)
            else:
                pairs = [o for o in scene.interactions if o.kind == "pair"]
                measure = (lambda lmp, step: pair_force_error(lmp, scene, step)) if pairs else None
                ex = run_inprocess(deck, stage, label, progress, measure=measure)
        except EngineError as err:
            # Keep the deck and log.lammps for inspection, with a summary that says what failed.
            error = EngineError(f"{err} (deck and log.lammps kept in {out_dir})")
            summary = finish_run(scene, stage, engine="lammps", wall_seconds=None, force_evaluations=0,
                                 status="error", message=str(err), lammps_version=version,
                                 extra={"ranks": np_ranks})
        else:
            summary = finish_run(scene, stage, engine="lammps", wall_seconds=ex.wall_seconds,
                                 force_evaluations=ex.force_evaluations, status=ex.status, message=ex.message,
                                 lammps_version=version, extra={"ranks": np_ranks, **potential_record(scene, ex)})
    if error is not None:
        raise error
    return summary
