"""Gravitational equilibration and collapse of a molecular-dynamics fluid column (Hoover 2007, section V, Fig. 9).

Particles interact through phi(r < sqrt 2) = (2 - r^2)^8 - 2 (2 - r^2)^4, stand on a mirror
Phi = 50 dy^4 (y < 0) in gravity g (0.5) along -y, and start on a square lattice of spacing 1,
``width`` wide (periodic in x) and n/width rows high (the paper: 5000 particles, 50 x 100).  During the
equilibration (190 time units) the kinetic energy is held at <m v^2> = 2 kT = 1: by rescaling the
velocities at the end of every step (``control = "rescale"``, the default: it is what section V's text
describes), or by relaxing it with time constant ``tau`` (``control = "relax"``, the Fig. 9 caption's
"viscous relaxation time tau = 10", as LAMMPS's fix temp/berendsen).  Then the periodic boundary in x is
released and the column collapses and spreads for ``collapse`` time units (the paper: 10).

The column's measurements (height, front, voids, evaporation; twoview.analysis.column) read the whole
trajectory: they are an analysis step made after every run that ended ok.
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis.column import column_observables, column_series, front_speed
from ..analysis.frames import snapshots
from ..errors import InputError
from ..physics.column import hydrostatic_height, lattice_sound_speed
from ..physics.potentials import Poly8
from ..plotting import comparison_figure, fig9_figure
from ..scene.builder import Analysis, Built, SceneBuilder, ValidationReport
from ..scene.model import Box, Gravity, KineticControl, LateralRelease, MirrorWall, PairPotential, Particles
from ..scene.params import Param
from .free_expansion import add_error_split


def _rows(params):
    if params["n"] % params["width"]:
        raise InputError(f"n = {params['n']} is not a multiple of width = {params['width']}")
    return params["n"] // params["width"]


class MdColumnBuilder(SceneBuilder):
    name = "md-column"
    description = ("gravitational equilibration and collapse of a (2 - r^2)^8 fluid column "
                   "(Hoover 2007, section V, Fig. 9)")
    parameters = {
        "n": Param(int, "number of particles (a multiple of width)", ge=4),
        "width": Param(int, "column width = particles per row (the periodic width during equilibration)", ge=2),
        "g": Param(float, "gravity along -y", ge=0),
        "kT": Param(float, "temperature held during equilibration: <m v^2> = 2 kT", gt=0),
        "control": Param(str, "kinetic-energy control: rescale (every step) or relax (time constant tau)",
                         choices=("rescale", "relax")),
        "tau": Param(float, "relaxation time of control = relax", gt=0),
        "equilibration": Param(float, "time with the kinetic-energy control and periodic x", gt=0),
        "collapse": Param(float, "time after the lateral release", ge=0),
        "seed": Param(int, "random seed of the initial velocities", ge=0),
    }
    observables_doc = {
        "equilibrated_height": "height of the column at the release: where the laterally averaged density falls "
                               "to half its bulk value (twoview.analysis.column)",
        "bulk_density": "density of the column's lower part at the release (the median over the lower third of slabs)",
        "lattice_sound_speed": "sqrt(dP/drho) of the cold triangular lattice at the stress-free density sqrt(4/3)",
        "front_speed": "speed of the lateral expansion front after the release (fit of the half-width against time)",
        "void_count_final": "internal voids at the end (regions of the Lucy-averaged density below half the bulk, "
                            "enclosed by the column)",
        "evaporated_count_final": "particles detached from the largest cluster (bond length 1.5) at the end",
    }

    def build(self, params: dict) -> Built:
        rows, w = _rows(params), params["width"]
        i, j = np.meshgrid(np.arange(w), np.arange(rows), indexing="ij")
        x = np.column_stack([i.ravel() + 0.5, j.ravel() + 0.5])
        rng = np.random.default_rng(params["seed"])
        v = rng.normal(size=x.shape)
        v -= v.mean(axis=0)
        v *= math.sqrt(params["kT"] * len(x) / (0.5 * np.sum(v * v)))  # K = N kT exactly (2D)
        top = rows + 0.5 * rows + 10.0  # room above for the hottest particles; y is open
        return Built(box=Box(lo=(0.0, -1.0), hi=(float(w), top), periodic=(True, False)),
                     particles=Particles.create(x, v, 1.0),
                     interactions=(PairPotential(name="poly8", params=(), cutoff=Poly8().cutoff),),
                     fields=(Gravity(params["g"]),), walls=(MirrorWall(50.0, 4, 0.0),))

    def controls(self, params: dict, dt: float) -> tuple:
        until = round(params["equilibration"] / dt)
        return (KineticControl(kT=params["kT"], mode=params["control"], tau=params["tau"], until_step=until),
                LateralRelease(at_step=until))

    def default_time(self, params: dict) -> float:
        return params["equilibration"] + params["collapse"]

    def analyses(self) -> tuple[Analysis, ...]:
        return (Analysis("column", column_observables, "height, front speed, voids and evaporation of the column "
                                                        "(twoview.analysis.column)"),)

    def validation_report(self, ctx) -> ValidationReport:
        report = _report(ctx)
        add_error_split(ctx, report, SPLIT_PARTS, SPLIT_HORIZON)
        return report


BUILDER = MdColumnBuilder()

# The cross-code difference in its parts (the free-expansion split, twoview.scenes.free_expansion.error_split):
# (part, what the two runs share and what differs, the pair of 50-step runs, the pair of 1000-step runs)
SPLIT_PARTS = (
    ("total", "reference RK4 (exact formula) against LAMMPS fix nve with the table: the cross-code difference",
     ("short-reference-rk4", "short-lammps-table"), ("split-reference-rk4", "split-lammps-table")),
    ("total, defaults", "reference RK4 against LAMMPS fix nve exact (each engine's default): integrator and code",
     ("short-reference-rk4", "short-lammps"), ("split-reference-rk4", "divergence-lammps")),
    ("tabulation", "LAMMPS table against LAMMPS exact (lepton), same integrator (fix nve)",
     ("short-lammps", "short-lammps-table"), ("divergence-lammps", "split-lammps-table")),
    ("integrator", "LAMMPS RK4 (twoview's driver) against LAMMPS fix nve, same LAMMPS forces (exact)",
     ("short-lammps-rk4", "short-lammps"), ("split-lammps-rk4", "divergence-lammps")),
    ("code (roundoff)", "reference RK4 against LAMMPS RK4: same integrator, same forces",
     ("short-reference-rk4", "short-lammps-rk4"), ("split-reference-rk4", "split-lammps-rk4")),
)
# t2 of the split.  The largest part is the integrator's: velocity Verlet's global error on the stiff lattice bonds
# (phi''(1) = 128), ~5e-3 within 50 steps at dt = 0.01 (Verlet against RK4 at t = 0.1: 5.7e-4, 1.4e-4, 3.5e-5
# at dt = 0.01, 0.005, 0.0025, second order), which chaos (~2 per unit time, the code part's fit) takes to a
# twentieth of the spacing by t = 1 and to the spacing (saturation) by t ~ 3, while the roundoff and table parts
# are still ~1e-13 there.  t = 1 shows every part before saturation.
SPLIT_HORIZON = 1.0


def _report(ctx) -> ValidationReport:
    ref, lmp = ctx.runs["reference-rk4"], ctx.runs["lammps-verlet"]
    scene, p = ref.scene, ref.scene.parameters
    sr, sl = column_series(ref.scene, ref.dir), column_series(lmp.scene, lmp.dir)
    hydro = hydrostatic_height(p["n"] / p["width"], p["g"])
    c = lattice_sound_speed()
    fr, fl = front_speed(sr), front_speed(sl)
    t_rel = scene.control("lateral_release").at_step * scene.run.dt
    want = [t_rel + q * (scene.run.time - t_rel) / 4 for q in range(5)]
    fig9_figure(ctx.figures_dir / "fig9.png", snapshots(lmp.dir, lmp.scene.run.dt, want), sl, hydro)
    a, b = ctx.check_runs("step_for_step_position_difference")
    comparison_figure(ctx.figures_dir / "step_for_step.png", ctx.compare(a, b)[1], ("reference/verlet", "lammps/verlet"))
    k = a.scene.run.steps
    fmt = lambda v: "none" if v is None else f"{v:.3g}"  # noqa: E731
    return ValidationReport(
        figures=[("Fig. 9 analogue (LAMMPS): the collapse, the profile at the release, front and voids", "fig9.png"),
                 (f"Step for step over the first {k} steps of the equilibration", "step_for_step.png")],
        notes=[f"n = {p['n']}, width {p['width']}, g = {p['g']:g}, kT = {p['kT']:g} ({p['control']}), equilibration "
               f"{p['equilibration']:g}, collapse {p['collapse']:g}, dt = {scene.run.dt:g}.",
               f"Equilibrated height: reference {sr['height']:g}, LAMMPS {sl['height']:g}; cold-lattice hydrostatics "
               f"{hydro['height']:.2f} (uncompressed {hydro['uncompressed_height']:.2f}); the paper: about 80 "
               "(n = 5000).",
               f"Lattice sound speed {c:.4f} (the paper: about 9); front speed reference {fmt(fr)}, LAMMPS {fmt(fl)}.",
               f"Voids at the end: reference {int(sr['void_count'][-1])}, LAMMPS {int(sl['void_count'][-1])}; "
               f"evaporated: reference {int(sr['evaporated'][-1])}, LAMMPS {int(sl['evaporated'][-1])}.",
               f"Wall time: reference RK4 {ref.summary['wall_seconds']:.1f} s, LAMMPS {lmp.summary['wall_seconds']:.1f} s."],
        extra={"heights": {"reference": sr["height"], "lammps": sl["height"], "hydrostatic": hydro["height"]},
               "front_speed": {"reference": fr, "lammps": fl}, "lattice_sound_speed": c,
               "void_count_final": {"reference": int(sr["void_count"][-1]), "lammps": int(sl["void_count"][-1])},
               "evaporated_final": {"reference": int(sr["evaporated"][-1]), "lammps": int(sl["evaporated"][-1])}})
