"""twoview from Python (notebooks, scripts): the functions the command line calls, with typed results.

    import twoview as tv
    scene = tv.scene("free-expansion", n=1024, time=8.0)
    run = tv.run(scene, engine="lammps", out="fe-lammps")
    run.summary["energy"]["max_abs_rel_error"], run.thermo["ke"], run.last_frame().x
    ref = tv.run(scene, engine="reference", out="fe-reference")
    tv.compare(run, ref)["max_position_difference"]
    tv.validate("chain", out="chain-validation", quick=True)["passed"]

Errors are the CLI's typed exceptions (:mod:`twoview.errors`): :class:`~twoview.errors.InputError` for bad input
(the CLI's exit 2), :class:`~twoview.errors.EngineUnavailable`, :class:`~twoview.errors.EngineError`,
:class:`~twoview.errors.ReadError`.  A run that blows up is not an exception: it returns with
``run.status == "unstable"`` (the CLI's exit 3), as its summary says.  A policy that changes what was asked
for (an rk4 scene run with Verlet on LAMMPS) is a :class:`~twoview.errors.PolicyWarning`, a finished run's
warnings are :class:`~twoview.errors.RunWarning`.  ``repr(scene)`` is one line, ``tv.show(scene)`` all of it.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from .api_arguments import (bool_argument, choice_argument, int_argument, options_argument, path_argument,
                            strings_argument)
from .comparison import compare_runs, compare_to_dir
from .errors import InputError, ReadError, RunWarning, warn
from .rundir import read_summary, read_thermo, verify_recorded
from .scene.loader import scene_to_toml
from .scene.model import Scene
from .scenes import builtin_scenes, load_scene
from .trajio import Frame, check_whole_lines, iter_frames, last_frame, open_universe
from .workflows.run import run_scene

def scenes() -> list[str]:
    """The names of the built-in scenes."""
    return list(builtin_scenes())


def show(scene: Scene) -> str:
    """Everything ``scene`` holds, as ``twoview show`` prints it (the scene.toml a run writes); ``repr(scene)`` is
    the short form."""
    if not isinstance(scene, Scene):
        raise InputError(f"show needs a scene from twoview.scene(...), got {type(scene).__name__}")
    return scene_to_toml(scene)


def scene(spec: str, *, lammps: dict | None = None, sets: tuple[str, ...] | list[str] = (), **values: Any) -> Scene:
    """The resolved scene ``spec`` (a built-in name or a TOML file), as ``twoview show`` prints it.

    Keyword arguments are the scene's parameters (``n=1024``), common keys (``title=...``) and the run settings
    ``integrator``, ``dt``, ``time``, ``steps``, ``thermo_every``, ``dump_every``; ``lammps={"potential":
    "table"}`` sets LAMMPS options; ``sets`` takes ``--set`` strings as they are (keyword values win over them).
    Values are typed as in a scene file (``n=8``, not ``n="8"`` or ``n=8.0``).  Unknown keys, bad values and
    arguments of the wrong type raise InputError naming the key and what it accepts."""
    if not isinstance(spec, (str, os.PathLike)) or isinstance(spec, bytes):
        raise InputError(f"spec must be a built-in scene name or a path to a .toml file, got {spec!r} "
                         f"({type(spec).__name__})")
    typed = {**values, **{f"lammps.{k}": v for k, v in options_argument("lammps", lammps).items()}}
    for key, value in typed.items():
        if value is None:
            raise InputError(f"{key} = None is not a value: leave the argument out for the scene's own")
    return load_scene(str(spec), strings_argument("sets", sets), typed)


class Run:
    """A run directory: ``summary`` (summary.json), ``thermo`` (thermo.csv as a structured array), frames."""

    def __init__(self, path: str | Path):
        self.path = path_argument("path", path)
        if not (self.path / "summary.json").is_file():
            raise ReadError(f"{self.path} is not a run directory (no summary.json): make one with twoview run, or "
                            "twoview collect after a bare lmp run")
        self.summary: dict = read_summary(self.path)

    def __repr__(self) -> str:
        s = self.summary
        return (f"Run({str(self.path)!r}: {s.get('scene')} on {s.get('engine')}/{s.get('integrator')}, "
                f"{s.get('steps_completed')} of {s.get('steps')} steps, status {s.get('status')})")

    @property
    def status(self) -> str:
        return self.summary["status"]

    @property
    def ok(self) -> bool:
        return self.summary["status"] == "ok"

    @property
    def thermo(self) -> np.ndarray:
        """thermo.csv as a NumPy structured array: fields step (int64), time, ke, pe, etotal (totals), and any
        further columns the scene writes."""
        verify_recorded(self.path, ("thermo.csv",))  # as summary.json records it, else ReadError
        cols = read_thermo(self.path)
        dtype = [(k, np.int64 if k == "step" else np.float64) for k in cols]
        out = np.empty(len(cols["step"]), dtype=dtype)
        for k, v in cols.items():
            out[k] = v
        return out

    def thermo_frame(self):
        """thermo.csv as a pandas DataFrame (needs pandas)."""
        try:
            import pandas as pd
        except ImportError:
            raise InputError("thermo_frame needs pandas (pip install pandas); Run.thermo is the same table as a "
                             "NumPy structured array") from None
        return pd.DataFrame(self.thermo)

    def frames(self) -> Iterator[Frame]:
        """The frames of traj.dump in step order, each sorted by particle id (twoview.trajio.Frame)."""
        return iter_frames(self._dump())

    def last_frame(self) -> Frame:
        return last_frame(self._dump())

    def _dump(self) -> Path:
        """traj.dump, once checked against summary.json's record (ReadError if it differs)."""
        verify_recorded(self.path, ("traj.dump",))
        return self.path / "traj.dump"

    def universe(self, additional_columns=None):
        """traj.dump as an MDAnalysis Universe (float32 positions; see the README on reading output), with the
        masses of summary.json's ``masses_by_type``.  ``additional_columns``: True for every further column
        (rho, e, ...), or names (``"rho"`` or ``["rho", "e"]``)."""
        check_whole_lines(self._dump())  # MDAnalysis would read a last number cut short as another
        return open_universe(self.path / "traj.dump", float(self.summary["dt"]), additional_columns,
                             masses_by_type=self.summary.get("masses_by_type"))


def open_run(path: str | Path) -> Run:
    """The run directory ``path`` (either engine's, or a bare lmp run after ``twoview collect``)."""
    return Run(path)


def run(scene: Scene, engine: str, out: str | Path, *, np_ranks: int = 1, threads: int | None = None,
        checkpoint_every: int = 0, progress: bool = False, integrator_fixed: bool = False) -> Run:
    """Run ``scene`` on ``engine`` ("lammps" or "reference") into the new directory ``out``, as ``twoview run``.

    ``np_ranks``: MPI ranks (lammps); ``threads``: OpenMP threads per rank (lammps); ``integrator_fixed``: the
    scene's integrator was chosen on purpose (the lammps engine otherwise runs an rk4 scene with Verlet, says so
    with a :class:`~twoview.errors.PolicyWarning` and in ``summary["notes"]``).  The run's own warnings (energy
    drift, an engine's caveat; ``summary["warnings"]``) come as :class:`~twoview.errors.RunWarning`."""
    if not isinstance(scene, Scene):
        raise InputError(f"run needs a scene from twoview.scene(...), got {type(scene).__name__}")
    engine = choice_argument("engine", engine, ("lammps", "reference"))
    out = path_argument("out", out)
    np_ranks = int_argument("np_ranks", np_ranks, ge=1)
    checkpoint_every = int_argument("checkpoint_every", checkpoint_every, ge=0)
    progress, integrator_fixed = bool_argument("progress", progress), bool_argument("integrator_fixed",
                                                                                      integrator_fixed)
    if threads is not None:
        if engine != "lammps":
            raise InputError("threads applies to the lammps engine only; the reference engine runs on one core")
        scene = load_scene_with_threads(scene, threads)
    summary = run_scene(scene, out, engine, ranks=np_ranks, progress=progress,
                        fixed=("integrator",) if integrator_fixed else (), checkpoint_every=checkpoint_every)
    for w in summary.get("warnings", []):  # as the CLI prints them after a run
        warn(w, RunWarning)
    return Run(out)


def load_scene_with_threads(scene: Scene, threads: int) -> Scene:
    """The scene with ``lammps.threads`` set (checked as ``--threads`` is)."""
    import dataclasses

    from .scene.loader import LAMMPS_OPTIONS

    n = LAMMPS_OPTIONS["threads"].coerce("threads", threads)
    return dataclasses.replace(scene, lammps=dataclasses.replace(scene.lammps, threads=n))


def _dir(r: Run | str | Path, name: str = "run") -> Path:
    return r.path if isinstance(r, Run) else path_argument(f"{name} (a Run or a run directory)", r)


def compare(a: Run | str | Path, b: Run | str | Path, out: str | Path | None = None) -> dict:
    """Compare two runs of one scene, as ``twoview compare``: the comparison record (largest position, velocity
    and energy differences, the series); with ``out`` also comparison.json and comparison.png there."""
    a, b = _dir(a, "a"), _dir(b, "b")
    if out is not None:
        return compare_to_dir(a, b, path_argument("out", out))
    return compare_runs(a, b)[0]


def validate(spec: str, out: str | Path, *, quick: bool = False, sets: tuple[str, ...] | list[str] = (),
             progress: bool = False) -> dict:
    """Run the validation case of scene ``spec`` into ``out`` (report.json, report.html), as ``twoview
    validate``; returns the report record (``passed``, ``checks``, ...)."""
    from .workflows.validate import validate as validate_case  # its figures need matplotlib: loaded on demand

    if not isinstance(spec, str):
        raise InputError(f"spec must be a scene name, got {spec!r} ({type(spec).__name__})")
    return validate_case(spec, path_argument("out", out), sets=strings_argument("sets", sets),
                         progress=bool_argument("progress", progress), quick=bool_argument("quick", quick))
