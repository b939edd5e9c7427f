"""The LAMMPS engine: write the deck, execute it (Python API or mpiexec), report how it went."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

from ...errors import EngineError, InputError
from ..base import Engine, RunResult
from .capabilities import caveats, rk4_unsupported, surface_energy_term, unsupported
from .deck import write_deck
from .execute import first_bad, run_inprocess, run_mpiexec, time_steps
from .loader import lammps_version
from .rk4_driver import rk4_seconds_per_step, run_rk4
from .smd_deck import deleted_particles
from .surface_external import SurfaceInstaller
from .tabulation import ExactForceError

VERLET_NOTE = ("the scene's integrator is rk4; the lammps engine integrates with velocity Verlet (fix nve), "
               "so this run uses verlet (--integrator rk4 drives RK4 on LAMMPS forces instead)")

# The header of the in.lmp of an RK4 run: bare lmp can only integrate with Verlet.
RK4_DECK_NOTE = [
    "# NOTE: this run directory's thermo.csv and traj.dump come from twoview's Python RK4 driver (classic",
    "# fourth-order Runge-Kutta with LAMMPS as the force engine, twoview.engines.lammps.rk4_driver), not from",
    "# this deck: it integrates with velocity Verlet (fix nve), so `lmp -in in.lmp` gives the Verlet run.",
]
RK4_RECORD = {"integration": "classic RK4 in twoview's Python driver (twoview.engines.lammps.rk4_driver), four "
                             "LAMMPS force evaluations a step through fix external pf/callback",
              "deck": "in.lmp integrates with velocity Verlet (fix nve): lmp -in in.lmp gives the Verlet run"}


def verlet_twin(scene):
    """The scene with velocity Verlet: what the deck of an RK4 run integrates."""
    return dataclasses.replace(scene, run=dataclasses.replace(scene.run, integrator="verlet"))


def scan_thermo(folder, dt: float) -> tuple[str, str]:
    """Status from thermo.csv after a run that could not be watched (mpiexec, bare lmp)."""
    bad = first_bad(Path(folder), dt) or deleted_particles(folder)
    return ("unstable", bad) if bad else ("ok", "")


def potential_record(scene, measurements) -> dict:
    """How LAMMPS represented the pair potential, and its measured force error."""
    if not any(o.kind == "pair" for o in scene.interactions):
        return {}
    opt = scene.lammps
    rec = {"representation": opt.potential}
    if opt.potential == "table":
        rec.update(points=opt.table_points, style=opt.table_style, spacing=opt.table_spacing,
                   inner_cutoff=opt.table_inner)
    rec["force_error"] = measurements or "not measured (run under mpiexec)"
    return {"potential": rec}


def surface_route(scene, ranks: int, fresh_process: bool = False):
    """("external" | "meam-spline", the EmbeddedAtom) of a run with Hoover's surface energy, else (None, None).

    "auto" takes the NumPy fix external in-process (one rank, ~3x faster: benchmarks/bench_spam_column.py) and
    meam/spline where the run goes through mpiexec (several ranks, or a deck that must run in a fresh lmp)."""
    eam = surface_energy_term(scene)
    if eam is None:
        return None, None
    want = scene.lammps.surface_route
    if want == "external" and (ranks > 1 or fresh_process):
        raise InputError("lammps.surface_route = \"external\" runs in-process on one rank (the fix external "
                          "callback sees no ghost atoms): use --np 1, or surface_route = \"meam-spline\"")
    if want == "meam-spline" or ranks > 1 or fresh_process:
        return "meam-spline", eam
    return "external", eam


def surface_callback(route, eam):
    """``install(lmp)`` of the fix external route's callback, or None for the other routes."""
    if route != "external":
        return None
    return SurfaceInstaller(eam.h, eam.mass, eam.surface_tension)


class LammpsEngine(Engine):
    name = "lammps"
    max_ranks = 4096
    integrators = ("verlet", "rk4")

    def unsupported(self, scene) -> list[str]:
        return rk4_unsupported(scene) if scene.run.integrator == "rk4" else unsupported(scene)

    def prepare(self, scene, fixed: frozenset = frozenset()):
        """A scene whose integrator is rk4 runs with velocity Verlet (fix nve), unless the user asked for rk4
        (then the RK4 driver runs it: twoview.engines.lammps.rk4_driver)."""
        if scene.run.integrator == "rk4" and "integrator" not in fixed:
            return verlet_twin(scene), [VERLET_NOTE]
        return scene, []

    checkpoints = True

    def checkpoint_problem(self, scene, ranks: int = 1) -> str | None:
        if scene.run.integrator == "rk4":
            return "checkpoints are not available for RK4 on LAMMPS forces (the Python driver); use --integrator " \
                   "verlet, or --engine reference for rk4"
        if ranks > 1:
            return "checkpoints of the lammps engine are written in-process: run without --np"
        if write_deck(scene).single_run:
            if any(o.kind == "tlsph" for o in scene.interactions):
                return ("checkpoints are not available for LAMMPS solid decks (smd/tlsph advances the stress in "
                        "every run's setup: the deck must run as one run command)")
            return ("checkpoints are not available for LAMMPS SPH decks (fix sph must run as one run command); "
                    "use the reference engine")
        return None

    def run(self, scene, folder: Path, ranks: int = 1, progress: bool = True, checkpoint_every: int = 0,
            resume: bool = False) -> RunResult:
        folder = Path(folder)
        if scene.run.integrator == "rk4":
            return self._run_rk4(scene, folder, ranks, progress)
        deck = write_deck(scene)
        version = lammps_version()
        label = f"lammps/verlet {scene.name}" + (f" (mpiexec -np {ranks})" if ranks > 1 else "")
        notes = caveats(scene)
        route, eam = surface_route(scene, ranks, fresh_process=bool(notes))
        deck.write(folder)
        extra = {}
        try:
            install = surface_callback(route, eam)
            if route is not None:
                extra["surface_energy"] = {
                    "route": route, "kappa": eam.surface_tension,
                    "note": ("fix external with a NumPy callback (twoview.engines.lammps.surface_external), "
                             "in-process; in.lmp keeps the meam/spline route for bare lmp" if route == "external"
                             else "pair_style meam/spline beside eam/alloy, as in in.lmp")}
            if route == "external":  # in-process deck; in.lmp (written above) keeps meam/spline
                deck = write_deck(scene, surface="external")
            if ranks > 1 or notes:
                # The viscosity LAMMPS leaves unset for type pairs i > j is read from uninitialised memory: in a
                # fresh lmp process it is zero (LAMMPS's own example runs so, on 1 and 4 ranks alike); inside a
                # process that has allocated before, it is whatever the heap held.  Such decks run in a fresh lmp.
                ex = run_mpiexec(deck, folder, ranks, label, progress)
                if ex.status == "ok":
                    ex.status, ex.message = scan_thermo(folder, scene.run.dt)
            else:
                pairs = any(o.kind == "pair" for o in scene.interactions)
                measure = ExactForceError(scene) if pairs else None
                spare_core = scene.lammps.threads < (os.cpu_count() or 1)  # else the warm-up would slow LAMMPS
                ex = run_inprocess(deck, folder, label, progress, measure=measure, checkpoint_every=checkpoint_every,
                                   resume=resume, install=install,
                                   prepare=measure.warm if measure is not None and spare_core else None)
                if install is not None and install.failure:
                    ex.status = "error"
                    ex.message = f"the surface-energy callback (fix external) failed at {install.failure}"
            deleted = deleted_particles(folder) if any(o.kind == "tlsph" for o in scene.interactions) else None
            if deleted and ex.status == "ok":  # LAMMPS goes on without the particle: the run is not what was asked
                ex.status, ex.message = "unstable", deleted
        except EngineError as err:
            return RunResult("error", str(err), None, 0, lammps_version=version,
                             extra={"ranks": ranks, "threads": scene.lammps.threads})
        return RunResult(ex.status, ex.message, ex.wall_seconds, ex.force_evaluations, lammps_version=version,
                         extra={"ranks": ranks, "threads": scene.lammps.threads, **potential_record(scene, ex.measurements), **extra,
                                **({"warnings": notes} if notes else {})})

    def _run_rk4(self, scene, folder: Path, ranks: int, progress: bool) -> RunResult:
        """Classic RK4 on LAMMPS forces, in-process on one rank; in.lmp (Verlet) is written for bare lmp."""
        if ranks > 1:
            raise InputError("--np: RK4 on LAMMPS forces runs in-process on one rank (twoview moves the atoms "
                             "between LAMMPS's force evaluations); use --np 1, or --integrator verlet")
        deck = write_deck(verlet_twin(scene))
        deck.setup[1:1] = RK4_DECK_NOTE
        deck.write(folder)
        version = lammps_version()
        extra = {"ranks": 1, "threads": scene.lammps.threads, "rk4_driver": dict(RK4_RECORD)}
        pairs = any(o.kind == "pair" for o in scene.interactions)
        try:
            ex = run_rk4(deck, scene, folder, f"lammps/rk4 {scene.name}", progress,
                         measure=ExactForceError(scene) if pairs else None)
        except EngineError as err:
            return RunResult("error", str(err), None, 0, lammps_version=version, extra=extra)
        return RunResult(ex.status, ex.message, ex.wall_seconds, ex.force_evaluations, lammps_version=version,
                         extra={**extra, **potential_record(scene, ex.measurements)})

    def step_cost(self, scene, folder: Path, steps: int, ranks: int = 1) -> dict:
        """Seconds per step without output: fix nve (one force evaluation a step), or the RK4 driver (four)."""
        if scene.run.integrator == "rk4":
            if ranks > 1:
                raise InputError("RK4 on LAMMPS forces runs on one rank")
            t = rk4_seconds_per_step(write_deck(verlet_twin(scene)), scene, Path(folder), steps)
            return {"seconds_per_step": t, "seconds_per_force_evaluation": t / 4.0}
        route, eam = surface_route(scene, ranks)
        deck = write_deck(scene, surface=route or "meam-spline")
        t = time_steps(deck, Path(folder), steps, ranks, surface_callback(route, eam))
        return {"seconds_per_step": t, "seconds_per_force_evaluation": t}
