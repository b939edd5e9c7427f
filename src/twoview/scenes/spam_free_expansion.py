"""The free expansion as a continuum: SPAM with Hoover's 2D ideal gas P = rho^2/2 (paper IV, Fig. 8).

The initial state is the free-expansion scene's lattice and ids, at rest
(``start = "rest"``, a quiescent continuum as in Fig. 8) or with that scene's
compensating random velocities (``start = "md"``, for the isomorphism).  With
P/rho^2 = 1/2 the SPAM motion equation is exactly Lucy-potential molecular
dynamics (paper IV.B): the trajectories are the same.  The internal energy
starts on the adiabat (de = P d rho / rho^2): e = rho/2, so that
E = K + sum m e; it does not feed back into the motion.  ``eos = "cubic"``
(P = rho^3 - rho^2, e = (rho - 1)^2/2) is the tensile fluid of section VI.
``xsph`` > 0 switches on Monaghan's trick.  Particles of the first and third
quadrants of the filled square are type 2 (Fig. 8's shading), the others type 1.

Validation (validation/spam-free-expansion.toml): the isomorphism with MD,
conservation of mass, momentum and energy with and without Monaghan's trick,
and the trick's protection against interpenetration (Fig. 8).
"""

from __future__ import annotations

import numpy as np

from ..analysis.fields import grid_fields
from ..analysis.mixing import interpenetration, interpenetration_series
from ..checks.measures import Measured, measurement, run_context
from ..neighbors import pairs_within
from ..physics.kernels import kernel_self, kernel_w
from ..physics.spam import density_sum
from ..plotting import comparison_figure, fig8_figure
from ..scene.builder import Built, SceneBuilder, ValidationReport
from ..scene.model import Particles, SmoothParticles
from ..scene.params import Param
from ..trajio import iter_frames
from . import free_expansion as fe


def adiabat_energy(eos: str, rho: np.ndarray) -> np.ndarray:
    """Internal energy per unit mass along the adiabat through e(0) = 0: de = P d rho / rho^2.

    hoover-ideal: e = rho/2; cubic: e = (rho - 1)^2 / 2 (zero at the stress-free density 1).
    """
    return 0.5 * rho if eos == "hoover-ideal" else 0.5 * (rho - 1.0) ** 2


def labels(x: np.ndarray, side: float) -> np.ndarray:
    """Type 2 for the first (upper right) and third (lower left) quadrants of the filled square."""
    c = side / 2.0
    upper, right = x[:, 1] >= c, x[:, 0] >= c
    return np.where(upper == right, 2, 1)


def summation_density(x: np.ndarray, masses: np.ndarray, box, kernel: str, h: float) -> np.ndarray:
    """rho_i = m_i w(0) + sum_j m_j w_ij over the box (self term included)."""
    i, j, d, _ = pairs_within(x, box.lo, box.hi, box.periodic, h)
    r2 = np.sum(d * d, axis=1)
    return density_sum(i, j, kernel_w(kernel, r2, h, box.dimension), masses, kernel_self(kernel, h, box.dimension))


class SpamFreeExpansionBuilder(SceneBuilder):
    name = "spam-free-expansion"
    description = "SPAM free expansion, P = rho^2/2, with or without Monaghan's trick (Hoover 2007, IV, Fig. 8)"
    parameters = {k: fe.FreeExpansionBuilder.parameters[k] for k in ("n", "h", "rho0", "energy_per_particle", "seed")}
    parameters.update({
        "xsph": Param(float, "coefficient of Monaghan's trick (0: off; 1: Hoover's form; Monaghan often uses 0.5)",
                      ge=0, le=1),
        "xsph_mean": Param(str, "mean pair density of Monaghan's trick", choices=("arithmetic", "geometric")),
        "density": Param(str, "density by kernel summation or by the continuity equation",
                         choices=("summation", "continuity")),
        "eos": Param(str, "equation of state: hoover-ideal (P = rho^2/2) or cubic (P = rho^3 - rho^2, section VI)",
                     choices=("hoover-ideal", "cubic")),
        "start": Param(str, "initial velocities: 'rest' (a quiescent continuum) or 'md' (the free-expansion scene's "
                       "compensating random velocities, for the isomorphism with MD)", choices=("rest", "md")),
    })
    observables_doc = {
        "interpenetration_final": "mass-weighted mixing entropy of the two labels on a grid of cells h wide, "
                                  "divided by ln 2: 0 unmixed, 1 fully mixed (see twoview.analysis.mixing)",
        "momentum_change": "|P_end - P_0| (linear momentum, conserved by the pair form)",
    }
    stability_steps = 400

    def size_estimate(self, params: dict) -> tuple[float, float]:
        return fe.BUILDER.size_estimate(params)

    def build(self, params: dict) -> Built:
        base = fe.BUILDER.build(params)
        m, a, _ = fe.geometry(params)
        x, v = base.particles.positions, base.particles.velocities
        if params["start"] == "rest":
            v = np.zeros_like(v)
        sph = SmoothParticles(kernel="lucy", h=params["h"], eos=params["eos"], density=params["density"],
                              xsph=params["xsph"], xsph_mean=params["xsph_mean"])
        rho = summation_density(x, np.ones(len(x)), base.box, sph.density_kernel, sph.h)
        return Built(box=base.box,
                     particles=Particles.create(x, v, 1.0, types=labels(x, m * a), density=rho,
                                                energy=adiabat_energy(params["eos"], rho)),
                     interactions=(sph,))

    def default_time(self, params: dict) -> float:
        return fe.BUILDER.default_time(params)

    def observables(self, scene, final, thermo: dict) -> dict:
        p = scene.particles
        x, v = final.x, final.v
        return {"interpenetration_final": interpenetration(x[:, :2], p.types, scene.box.lo, scene.box.hi,
                                                           scene.parameters["h"], p.masses),
                "momentum_change": float(np.linalg.norm((v[:, :2] * p.masses[:, None]).sum(axis=0)
                                                        - (p.velocities * p.masses[:, None]).sum(axis=0)))}

    def validation_report(self, ctx) -> ValidationReport:
        return _report(ctx)


BUILDER = SpamFreeExpansionBuilder()


def grid_mass_error(run_dir, h: float) -> float:
    """max over the first and last frames of |integral of rho on a grid of spacing h/3 - total mass| / total mass."""
    frames = list(iter_frames(run_dir / "traj.dump"))
    worst = 0.0
    for fr in (frames[0], frames[-1]):
        lo, hi = fr.lo[:2], fr.hi[:2]
        g = int(np.ceil((hi[0] - lo[0]) / (h / 3.0)))
        f = grid_fields(fr.x[:, :2], fr.v[:, :2], np.ones(len(fr.ids)), lo, hi, g, h)
        mass = f["rho"].sum() * np.prod((hi - lo) / g)
        worst = max(worst, abs(mass - len(fr.ids)) / len(fr.ids))
    return worst


@measurement("spam.mass_on_grid", "relative error of the grid integral of the smooth-particle density against the "
             "total mass, worst of the first and last frames, per run")
def _m_mass_on_grid(ctx, runs):
    return [Measured(r.name, grid_mass_error(r.dir, r.scene.parameters["h"]), run_context(r)) for r in runs]


def mixing_series(ctx, run):
    return ctx.memo(("mixing", run.name), lambda: interpenetration_series(run.dir, run.scene.parameters["h"]))


@measurement("spam.interpenetration_ratio", "final interpenetration of the first run over that of the second "
             "(twoview.analysis.mixing)", runs="two")
def _m_interpenetration_ratio(ctx, runs):
    a, b = runs
    ia, ib = (float(mixing_series(ctx, r)["interpenetration"][-1]) for r in (a, b))
    return [Measured(None, ia / ib if ib else None, run_context(a),
                     note=f"final interpenetration {ia:.3f} ({a.name}), {ib:.3f} ({b.name})")]


def _report(ctx) -> ValidationReport:
    plain, trick = ctx.check_runs("interpenetration_ratio")[::-1]
    xsph = trick.scene.parameters["xsph"]
    series = {f"{plain.name}: conventional (reference)": mixing_series(ctx, plain),
              f"{trick.name}: Monaghan's trick {xsph:g} (reference)": mixing_series(ctx, trick)}
    fig8_figure(ctx.figures_dir / "fig8.png", series)
    iso_spam, iso_md = ctx.check_runs("isomorphism_position_difference")
    rec, ser = ctx.compare(iso_spam, iso_md, same_scene=False)
    comparison_figure(ctx.figures_dir / "isomorphism.png", ser, ("SPAM, P = rho^2/2", "Lucy MD"))
    i_plain, i_trick = (float(v["interpenetration"][-1]) for v in series.values())
    return ValidationReport(
        figures=[("Fig. 8 analogue: final positions by label, conventional and with Monaghan's trick, and the "
                  "interpenetration against time", "fig8.png"),
                 ("The isomorphism of IV.B: SPAM against MD, frame by frame", "isomorphism.png")],
        notes=[f"n = {plain.scene.particles.n}, dt = {plain.scene.run.dt:g}, t = {plain.scene.run.time:g}; initial "
               "state at rest (a quiescent continuum), e = rho/2.",
               f"Energy error (max |dE|/E): conventional {plain.summary['energy']['max_abs_rel_error']:.3g}, with "
               f"Monaghan's trick {trick.summary['energy']['max_abs_rel_error']:.3g}: the trick moves particles with "
               "a smoothed velocity that the energy equation does not see, so it conserves energy only to the "
               "integrator's error in these measurements, as the conventional form does.",
               "LAMMPS cannot run this scene (no XSPH; P = rho^2/2 and Lucy summation density are not in its SPH "
               "package); its MD isomorph is the free-expansion scene."],
        extra={"interpenetration_final": {"conventional": i_plain, "monaghan": i_trick},
               "isomorphism": rec["max_position_difference"]})
