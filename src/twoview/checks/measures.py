"""Registered measurements: what a validation check measures, by name.

A measurement is a function ``f(ctx, runs, **args) -> list[Measured]`` of the
validation context and the runs a check names; each :class:`Measured` item
becomes one check (named ``check[label]`` when the item has a label) and
carries a ``context``: the numbers a theory function or a tolerance term may
use (the scene's parameters, dt, steps, and whatever the measurement adds,
e.g. ``sigma``).  Generic measurements are defined here; a scene module
registers its own with :func:`measurement` (names prefixed by the scene).
A measurement raises :class:`NotApplicable` when the check does not apply to
the runs (e.g. a single-mode bound on an all-mode chain).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from ..analysis.lyapunov import growth_rate
from ..analysis.partition import partition_from_thermo
from ..analysis.tradeoff import fit_slope
from ..comparison import compare_runs
from ..errors import InputError
from ..physics.theory import NotApplicable
from ..rundir import read_thermo
from ..scene.model import Scene

__all__ = ["MEASUREMENTS", "Context", "Measured", "NotApplicable", "Run", "measurement", "run_context"]


@dataclass(frozen=True)
class Run:
    """One run of a validation: its name in the case, the resolved scene, its run directory and summary."""

    name: str
    group: str
    scene: Scene
    dir: Path
    summary: dict


@dataclass
class Measured:
    """One measured value; ``label`` distinguishes the items of one check (None: the check has one item)."""

    label: str | None
    value: float | None
    context: dict = field(default_factory=dict)
    note: str = ""


@dataclass(frozen=True)
class Measurement:
    name: str
    function: Callable
    args: dict  # argument name -> (type, default); a default of ... means required
    runs: str  # "any" (one or more runs, one item each), "two" (exactly two, in order), "group" (one or more)
    doc: str


MEASUREMENTS: dict[str, Measurement] = {}


def measurement(name: str, doc: str, runs: str = "any", **args):
    """Register ``f(ctx, runs, **args)`` under ``name``; ``args``: name -> (type, default or ...)."""
    def register(function):
        if name in MEASUREMENTS:
            raise ValueError(f"measurement {name!r} is registered twice")
        MEASUREMENTS[name] = Measurement(name, function, args, runs, doc)
        return function
    return register


class Context:
    """What a measurement sees: the runs of the case by name and by group, a cache, and the report's folders."""

    def __init__(self, runs: dict[str, Run], groups: dict[str, list[str]], stage: Path, case=None):
        self.runs, self.groups, self.stage, self.case = runs, groups, Path(stage), case
        self.figures_dir = self.stage / "figures"
        self.checks: list = []
        self._cache: dict = {}

    def select(self, names) -> list[Run]:
        """Runs named directly or through their group, in the order given (a group in its sweep order)."""
        out = []
        for name in names:
            if name in self.groups:
                out += [self.runs[r] for r in self.groups[name]]
            elif name in self.runs:
                out.append(self.runs[name])
            else:
                raise InputError(f"no run or run group {name!r}; the case has: {', '.join([*self.groups, *self.runs])}")
        return out

    def group(self, name: str) -> list[Run]:
        return self.select([name])

    def check_runs(self, check: str) -> list[Run]:
        """The runs the case's check named ``check`` measures (for figures beside that check)."""
        spec = next((c for c in self.case.checks if c.name == check), None)
        if spec is None:
            raise InputError(f"the case has no check {check!r}")
        return self.select(spec.runs)

    def memo(self, key, compute: Callable):
        """``compute()`` once per key (e.g. a comparison several checks and figures share).

        thermo, compare and :func:`partition` key their entries by the function they compute and the runs' names."""
        if key not in self._cache:
            self._cache[key] = compute()
        return self._cache[key]

    def compare(self, a: Run, b: Run, same_scene: bool = True):
        """(record, series) of :func:`twoview.comparison.compare_runs`, cached."""
        return self.memo((compare_runs, a.name, b.name, same_scene), lambda: compare_runs(a.dir, b.dir, same_scene))

    def thermo(self, run: Run) -> dict:
        return self.memo((read_thermo, run.name), lambda: read_thermo(run.dir))


def run_context(run: Run) -> dict:
    """The numbers every item of a run carries: the scene's parameters, dt, steps, time and particle count."""
    s = run.scene
    return {**s.parameters, "dt": s.run.dt, "steps": s.run.steps, "time": s.run.time, "n_particles": s.particles.n}


ENERGY_KEYS = ("initial", "final", "final_rel_error", "max_abs_rel_error", "initial_per_particle")


def _energy(run: Run, key: str):
    if key not in ENERGY_KEYS:
        raise InputError(f"energy key {key!r} is not one of {', '.join(ENERGY_KEYS)}")
    e = run.summary["energy"]
    if key == "initial_per_particle":
        return None if e["initial"] is None else e["initial"] / run.summary["n_particles"]
    return e[key]


def _two(runs: list[Run]) -> tuple[Run, Run]:
    if len(runs) != 2:
        raise InputError(f"this measurement compares exactly two runs; got {len(runs)}")
    return runs[0], runs[1]


@measurement("energy", "an entry of summary.json's energy record (initial_per_particle: initial / N), per run",
             key=(str, ...))
def _m_energy(ctx, runs, key):
    return [Measured(r.name, _energy(r, key), run_context(r)) for r in runs]


@measurement("observable", "an observable from summary.json per run; with `over`, its ratio to another observable",
             key=(str, ...), over=(str, ""))
def _m_observable(ctx, runs, key, over=""):
    out = []
    for r in runs:
        obs = r.summary.get("observables") or {}
        value = obs.get(key)
        if over and value is not None:
            den = obs.get(over)
            value = value / den if den else None
        out.append(Measured(r.name, value, run_context(r)))
    return out


@measurement("observable_difference", "|a - b| of one observable of two runs (relative: divided by |b|)",
             runs="two", key=(str, ...), relative=(bool, False))
def _m_observable_difference(ctx, runs, key, relative=False):
    a, b = _two(runs)
    va, vb = (r.summary.get("observables", {}).get(key) for r in (a, b))
    if va is None or vb is None:
        return [Measured(None, None, run_context(a), note=f"{key} missing: {a.name} {va}, {b.name} {vb}")]
    diff = abs(va - vb) if not relative else (abs(va - vb) / abs(vb) if vb else math.inf)
    return [Measured(None, float(diff) if math.isfinite(diff) else None, run_context(a),
                     note=f"{a.name} {va:.6g}, {b.name} {vb:.6g}")]


@measurement("slope", "least-squares slope of log |energy error| against log dt over a sweep of runs "
             "(points below the rounding floor of 1e-15 per step left out)", runs="group", of=(str, ...))
def _m_slope(ctx, runs, of):
    fit = fit_slope([r.scene.run.dt for r in runs], [_energy(r, of) for r in runs], [r.scene.run.steps for r in runs])
    return [Measured(None, fit[0] if fit else None, run_context(runs[0]),
                     note=f"least squares on log|{of}| vs log dt over dt = {fit[2] if fit else []}")]


@measurement("order", "observed order log(e_a/e_b)/log(dt_a/dt_b) of an energy error between two runs", runs="two",
             of=(str, "max_abs_rel_error"))
def _m_order(ctx, runs, of="max_abs_rel_error"):
    a, b = _two(runs)
    ea, eb = _energy(a, of), _energy(b, of)
    ok = ea and eb and a.scene.run.dt != b.scene.run.dt
    value = float(np.log(abs(ea) / abs(eb)) / np.log(a.scene.run.dt / b.scene.run.dt)) if ok else None
    return [Measured(None, value, run_context(a), note=f"{of}: {ea:.3g} at dt = {a.scene.run.dt:g}, {eb:.3g} at "
                                                        f"dt = {b.scene.run.dt:g}" if ok else "")]


@measurement("ratio", "ratio a/b of an energy error of two runs", runs="two", of=(str, "max_abs_rel_error"))
def _m_ratio(ctx, runs, of="max_abs_rel_error"):
    a, b = _two(runs)
    ea, eb = _energy(a, of), _energy(b, of)
    return [Measured(None, ea / eb if ea is not None and eb else None, run_context(a))]


DIFFERENCES = {"position": "max_position_difference", "velocity": "max_velocity_difference",
               "energy": "max_energy_difference"}


@measurement("difference", "largest difference of two runs over their common frames: position (minimum image), "
             "velocity, energy, or a per-particle column of the dumps (e.g. rho, e)", runs="two",
             quantity=(str, ...), same_scene=(bool, True))
def _m_difference(ctx, runs, quantity, same_scene=True):
    a, b = _two(runs)
    rec, _ = ctx.compare(a, b, same_scene)
    if quantity in DIFFERENCES:
        value = rec[DIFFERENCES[quantity]]
    elif quantity in rec["max_column_difference"]:
        value = rec["max_column_difference"][quantity]
    else:
        raise InputError(f"difference quantity {quantity!r}: accepted position, velocity, energy or a column both "
                         f"dumps carry ({', '.join(rec['max_column_difference']) or 'none here'})")
    return [Measured(None, value, run_context(a),
                     note=f"{rec['n_frames_compared']} frames, {rec['n_thermo_rows_compared']} thermo rows; "
                          + rec["precision"])]


LYAPUNOV = ("rate", "r2", "decades")


@measurement("lyapunov", "exponential growth of the position difference of two runs (twoview.analysis.lyapunov): "
             "the fitted rate, the fit's R^2, or the decades of growth it spans", runs="two",
             quantity=(str, ...), lo=(float, 1e-12))
def _m_lyapunov(ctx, runs, quantity, lo=1e-12):
    if quantity not in LYAPUNOV:
        raise InputError(f"lyapunov quantity {quantity!r}: accepted {', '.join(LYAPUNOV)}")
    a, b = _two(runs)
    _, series = ctx.compare(a, b)
    fit = ctx.memo(("lyapunov", a.name, b.name, lo),
                   lambda: growth_rate(series["frame_time"], series["position_difference"], lo=lo))
    if fit is None:
        return [Measured(None, None, run_context(a), note="no growth window found")]
    value = {"rate": fit["rate"], "r2": fit["r2"], "decades": fit["decades"]}[quantity]
    return [Measured(None, value, run_context(a),
                     note=f"growth rate {fit['rate']:.4g} per unit time over t = {fit['window'][0]:g}.."
                          f"{fit['window'][1]:g}, {fit['decades']:.2f} decades, R^2 {fit['r2']:.4f}")]


PLATEAU_KEYS = ("ke_per_particle", "pe_per_particle", "e_per_particle")


def partition(ctx, run: Run) -> dict:
    """The energy partition of a run (cached)."""
    return ctx.memo((partition_from_thermo, run.name),
                    lambda: partition_from_thermo(ctx.thermo(run), run.summary["n_particles"]))


@measurement("plateau", "mean over the last quarter of the run of K/N, Phi/N or E/N, per run; context sigma: its "
             "standard deviation", key=(str, ...))
def _m_plateau(ctx, runs, key):
    if key not in PLATEAU_KEYS:
        raise InputError(f"plateau key {key!r}: accepted {', '.join(PLATEAU_KEYS)}")
    out = []
    for r in runs:
        p = partition(ctx, r)["plateau"]
        out.append(Measured(r.name, p[key]["mean"], {**run_context(r), "sigma": p[key]["std"]},
                            note=f"plateau std {p[key]['std']:.3g} over t = {p['window'][0]:g}..{p['window'][1]:g}"))
    return out


@measurement("plateau_difference", "|mean_a - mean_b| of a plateau of two runs; context sigma: "
             "sqrt(s_a^2 + s_b^2) of their standard deviations", runs="two", key=(str, ...))
def _m_plateau_difference(ctx, runs, key):
    if key not in PLATEAU_KEYS:
        raise InputError(f"plateau key {key!r}: accepted {', '.join(PLATEAU_KEYS)}")
    a, b = _two(runs)
    pa, pb = partition(ctx, a)["plateau"][key], partition(ctx, b)["plateau"][key]
    return [Measured(None, abs(pa["mean"] - pb["mean"]), {**run_context(a), "sigma": float(np.hypot(pa["std"], pb["std"]))},
                     note=f"{a.name} {pa['mean']:.6g} +- {pa['std']:.2g}, {b.name} {pb['mean']:.6g} +- {pb['std']:.2g}")]
