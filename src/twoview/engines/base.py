"""The engine protocol: one interface that both engines implement.

An engine turns a scene into the files of a run directory (``thermo.csv``,
``traj.dump`` and whatever it keeps of its own, e.g. LAMMPS's deck and log)
and reports how the run went.  Workflows use it in three steps:

1. :meth:`Engine.unsupported` lists every reason the engine cannot run a
   scene (dimension, interactions, walls, equation of state, integrator, ...);
   it is the only place an engine's capabilities are checked.
2. :meth:`Engine.prepare` applies the engine's policy to the run settings the
   user left open (LAMMPS integrates with velocity Verlet: a scene whose
   integrator is rk4 runs with verlet there, unless the user asked for rk4),
   and returns the scene to run with notes saying what it changed (workflows.run.prepare also issues each
   note as a :class:`~twoview.errors.PolicyWarning`, which the CLI prints as a ``twoview: note:`` line).
3. :meth:`Engine.run` runs a prepared scene in a folder and returns a
   :class:`RunResult`; summary.json is written by the workflow.

An engine never imports scenes, analysis or workflows.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..errors import EngineUnavailable
from ..scene.model import Scene


@dataclass
class RunResult:
    """How a run went: ``status`` ok | unstable, the message for an unstable run, the wall time (seconds, None if
    unknown), the force evaluations, the LAMMPS version string if LAMMPS ran, and ``extra`` keys for summary.json."""

    status: str
    message: str
    wall_seconds: float | None
    force_evaluations: int
    lammps_version: str | None = None
    extra: dict = field(default_factory=dict)


class Engine:
    """Base class of the engines.  Subclasses set ``name`` and ``max_ranks`` and implement the three methods."""

    name: str = ""
    max_ranks: int = 1
    integrators: tuple[str, ...] = ("rk4", "verlet")

    def unsupported(self, scene: Scene) -> list[str]:
        """Every reason this engine cannot run ``scene`` as it stands (empty: it can)."""
        raise NotImplementedError

    def prepare(self, scene: Scene, fixed: frozenset = frozenset()) -> tuple[Scene, list[str]]:
        """(the scene this engine runs, notes on what it changed); ``fixed`` names the run settings the user set
        explicitly (e.g. "integrator"), which the policy must not change.  Default: the scene as it is."""
        return scene, []

    def check(self, scene: Scene) -> None:
        """Raise EngineUnavailable with every reason, if there are any."""
        reasons = self.unsupported(scene)
        if reasons:
            raise EngineUnavailable(f"the {self.name} engine cannot run scene {scene.name}: " + "; ".join(reasons))

    checkpoints: bool = False  # whether run() takes checkpoint_every and resume

    def checkpoint_problem(self, scene: Scene, ranks: int = 1) -> str | None:
        """Why this engine cannot write checkpoints for ``scene`` on ``ranks`` (None: it can)."""
        return None if self.checkpoints else f"checkpoints are not available on the {self.name} engine"

    def run(self, scene: Scene, folder: Path, ranks: int = 1, progress: bool = True, **checkpointing) -> RunResult:
        """Run ``scene`` in the existing, empty ``folder``.  Raises EngineError if the engine itself failed.

        An engine with ``checkpoints`` also takes ``checkpoint_every`` (steps; 0: none), writing what it needs
        to continue into ``folder``, and ``resume=True``, continuing from the last checkpoint there."""
        raise NotImplementedError

    def seconds_per_step(self, scene: Scene, folder: Path, steps: int, ranks: int = 1) -> float:
        """Cost of one step without output, for the scaling study."""
        raise NotImplementedError


def solid_problems(scene) -> list[str]:
    """What neither engine's smooth-particle solid takes (each engine adds its own integrators): one solid body
    and its balls, nothing else, 2D (plane strain), open boundaries (LAMMPS's pair smd/tlsph takes no minimum
    image of its current separations, so the reference engine, which follows it, has none either)."""
    out = []
    if sum(o.kind == "tlsph" for o in scene.interactions) > 1:
        out.append("more than one solid body")
    others = sorted({k for k in scene.kinds() if k not in ("tlsph", "ball_contact")})
    if others:
        out.append("other interactions beside the solid and its ball: " + ", ".join(others))
    if scene.dimension != 2:
        out.append(f"a {scene.dimension}D solid: the solid is written for 2D (plane strain)")
    if any(scene.box.periodic):
        out.append("periodic boundaries: pair smd/tlsph does not take the minimum image of its current "
                   "separations (use open boundaries)")
    return out
