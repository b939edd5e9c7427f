"""The scene-builder protocol: every hook a scene may implement, with its default.

A scene is a module in ``twoview.scenes`` holding one subclass of
:class:`SceneBuilder` (registered in ``twoview.scenes.BUILDERS``), an input
file ``inputs/<name>.toml`` with the defaults of its parameters, and, if it is
validated, ``validation/<name>.toml`` with its cases.  Only :meth:`build` is
required; every other hook has a default that means "this scene has none".

Class attributes
    ``name``            the builder's name, as scene files write it (``scene = "chain"``)
    ``description``     one line, shown by ``twoview scenes``
    ``parameters``      name -> :class:`~twoview.scene.params.Param`: the physics parameters, typed and bounded
    ``observables_doc`` name -> meaning of every observable the scene reports in summary.json
    ``stability_steps`` steps per trial of ``twoview study stability`` (default 1000)

Hooks
    :meth:`build`              parameters -> :class:`Built` (box, particles, interactions, fields, walls)
    :meth:`controls`           what acts on the run itself (kinetic-energy control, release), default none
    :meth:`default_time`       the duration when the scene file sets neither time nor steps, default none
    :meth:`default_dt`         the timestep when the scene file sets none (e.g. scaled with resolution), default none
    :meth:`derived_parameters` quantities that follow from the parameters, recorded beside them, default none
    :meth:`size_estimate`      (particles, neighbours in range) before anything is built, default (n, 30)
    :meth:`observables`        pure function of the scene, the final frame and the thermo columns, default {}
    :meth:`analyses`           run-directory measurements the run workflow makes after the run, default none
    :meth:`suggested_horizon`  the horizon of trajectory-error studies (chaotic scenes), default none
    :meth:`stability_theory`   the largest stable dt from theory, default none
    :meth:`validation_report`  figures and notes of ``twoview validate``, default none

A scene knows nothing of engines: an engine reads the scene's interactions and
refuses what it cannot express, naming it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from .model import Box, Particles
from .params import Param


@dataclass(frozen=True)
class Built:
    """What :meth:`SceneBuilder.build` returns: the physical system, without run settings."""

    box: Box
    particles: Particles
    interactions: tuple = ()
    fields: tuple = ()
    walls: tuple = ()


@dataclass(frozen=True)
class Analysis:
    """A measurement of a whole run directory (trajectory, thermo), made by the run workflow after a run that
    ended ``ok``; ``measure(scene, run_dir) -> dict`` is merged into summary.json's observables."""

    name: str
    measure: Callable[[Any, Path], dict]
    description: str = ""


@dataclass
class ValidationReport:
    """Figures (caption, file name under the report's ``figures/``), notes and advice for a validation report,
    ``extra``: numbers to keep in report.json, and ``tables``: {"caption", "columns": [str], "rows": [[value]],
    "note" (optional)} each, drawn in the report and kept in report.json."""

    figures: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    advice: list = field(default_factory=list)
    extra: dict = field(default_factory=dict)
    tables: list = field(default_factory=list)


class SceneBuilder:
    """Base class of every scene builder; override what the scene has (see the module docstring)."""

    name: str = ""
    description: str = ""
    parameters: dict[str, Param] = {}
    observables_doc: dict[str, str] = {}
    stability_steps: int = 1000

    def build(self, params: dict) -> Built:
        """The particles, box and interactions for the typed parameter table ``params``."""
        raise NotImplementedError(f"scene builder {self.name!r} does not implement build")

    def controls(self, params: dict, dt: float) -> tuple:
        """Controls of the run (e.g. KineticControl, LateralRelease), which may depend on dt. Default: none."""
        return ()

    def default_time(self, params: dict) -> float | None:
        """Duration used when the scene file sets neither time nor steps. Default: none (the file must say)."""
        return None

    def default_dt(self, params: dict) -> float | None:
        """Timestep used when the scene file sets none. Default: none (the file must say)."""
        return None

    def size_estimate(self, params: dict) -> tuple[float, float]:
        """(particles, neighbours of a particle within the interaction range) that :meth:`build` will make, as
        floats from the parameters alone, computed without allocating (inf when they overflow): the loader checks
        the memory they need before building.  Default: the parameter ``n`` (else 1) and 30 neighbours; a scene
        sized by other parameters (a box, a spacing) must override it."""
        n = params.get("n", 1)
        return float(n) if isinstance(n, (int, float)) else 1.0, 30.0

    def derived_parameters(self, params: dict) -> dict:
        """Quantities that follow from the parameters (e.g. the states a case name stands for), written beside them
        in summary.json's ``parameters``. Default: none."""
        return {}

    def observables(self, scene, final, thermo: dict) -> dict:
        """Scene results as a pure function of the scene, the final trajectory frame ``final`` (``x``, ``v`` (N, 3),
        ``columns``) and the thermo columns (``step``, ``time``, ``ke``, ``pe``, ``etotal`` arrays). Default: none."""
        return {}

    def analyses(self) -> tuple[Analysis, ...]:
        """Run-directory measurements made after every run of this scene that ended ok. Default: none."""
        return ()

    def suggested_horizon(self, params: dict) -> float | None:
        """Horizon for trajectory errors (inside the Lyapunov horizon of a chaotic scene). Default: none."""
        return None

    def stability_theory(self, params: dict, integrator: str) -> float | None:
        """Largest stable dt predicted by theory for ``integrator``. Default: none."""
        return None

    def validation_report(self, ctx) -> ValidationReport:
        """Figures and notes for ``twoview validate`` from the validation context ``ctx`` (its runs and checks),
        written into ``ctx.figures_dir``. Default: none."""
        return ValidationReport()
