"""Penetration of an elastic-plastic plate by a rigid ball (Hoover 2007, section VII, Fig. 11).

The paper's third problem type, a failing solid: a round rigid ball fired at a plate modelled with smooth
particles, the ball-plate interaction a purely repulsive short-ranged pair potential, shown for -60 < x < 60
at t = 4, 12 and 20.  It gives no other numbers; the choices here (all parameters):

* **Plate.**  x in [-60, 60] (``half_width``), thickness 10, free (no supports: momentum is conserved to
  roundoff), on a square lattice of spacing ``spacing`` (0.5: 240 x 20 = 4800 particles; 1.0 for quick
  runs), each particle of area s^2 and mass rho s^2, kernel range h = 2.01 s (``h_over_spacing``; MACHDYN's
  examples use 2.01: the second neighbours just inside it, the third outside).
* **Material.**  rho = 1, Young's modulus E = 25, Poisson's ratio 0.3: bar speed sqrt(E/rho) = 5, P-wave
  speed sqrt((K + 4G/3)/rho) = 5.80, shear wave 3.10.  Yield stress 0.5 (von Mises, no hardening): the
  impact pressure rho c_p v = 11.6 at v = 2 is 23 times the yield stress, so the plate yields at once under
  the ball, while E/Y = 50 keeps the elastic strains at yield (Y/2G = 0.026) small.  Artificial viscosity
  q1 = 0.06 and hourglass control 10, MACHDYN's usual values (lammps-facts: q1 0.06 with dt = 0.01 s ran
  stably to t = 20 at spacing 0.5).
* **Ball.**  Radius 10 (a sixth of the plate's width, the paper's picture), density 1 (mass pi R^2 = 314,
  a quarter of the plate's 1200), speed 2 (a third of the P-wave speed):
  kinetic energy 628, enough to push the ball about one radius into the plate by t = 20.  It starts
  ``gap`` (0.25) above the plate.  The contact (twoview.physics.solid_contact) is the smooth Hertz law
  (k/2.5)(rc - r)^2.5 of the distance to the ball's centre, rc = R + s/2, with
  k = ``contact_factor`` E / sqrt(s) (10): a particle pressed at 23 Y penetrates the ball by ~0.13 s.
* **Time.**  t = 20 with dt = 0.01 s (0.005 at s = 0.5; the CFL limit of smd/tlsph is 2 r / c_p = 0.17 s,
  and at twice this dt the energy grows after t ~ 17: lammps-facts).

Both engines integrate LAMMPS's equations (pair smd/tlsph, fix smd/integrate_tlsph, fix nve for the ball):
twoview.engines.reference.tlsph says them in words.  The dumps carry the plastic strain and the stress.
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis.penetration import compare_histories, run_measures, uniaxial_history, wave_front
from ..checks.measures import Measured, measurement, run_context
from ..errors import InputError
from ..physics.solid_theory import wave_speeds
from ..plotting_penetration import fig11_figure, history_figure, uniaxial_figure, wave_figure
from ..scene.builder import Analysis, Built, SceneBuilder, ValidationReport
from ..scene.model import BallContact, Box, ElasticPlasticSolid, Particles
from ..scene.params import Param

SOLID_PARAMETERS = {
    "spacing": Param(float, "lattice spacing s of the solid's particles", gt=0),
    "h_over_spacing": Param(float, "kernel range h over the spacing (pair range of the reference configuration)",
                            gt=1, le=4),
    "density": Param(float, "reference density of the solid", gt=0),
    "youngs": Param(float, "Young's modulus E", gt=0),
    "poisson": Param(float, "Poisson's ratio", ge=0, le=0.49),
    "yield_stress": Param(float, "von Mises yield stress Y", gt=0),
    "hardening": Param(float, "linear hardening: the yield stress grows by this times the plastic strain", ge=0),
    "q1": Param(float, "linear artificial viscosity (LAMMPS smd/tlsph's q1)", ge=0),
    "q2": Param(float, "quadratic artificial viscosity (q2)", ge=0),
    "hourglass": Param(float, "hourglass control coefficient", ge=0),
}


def solid_of(params: dict) -> ElasticPlasticSolid:
    """The material of a solid scene's parameters (volume s^2, kernel radius h / 2)."""
    s = params["spacing"]
    return ElasticPlasticSolid(density=params["density"], youngs=params["youngs"], poisson=params["poisson"],
                               yield_stress=params["yield_stress"], hardening=params["hardening"], q1=params["q1"],
                               q2=params["q2"], hourglass=params["hourglass"], volume=s * s,
                               radius=0.5 * params["h_over_spacing"] * s)


def square_lattice(x0: float, x1: float, y0: float, y1: float, s: float) -> np.ndarray:
    """Sites at the centres of the s x s cells tiling [x0, x1] x [y0, y1] (N, 2), row by row from the bottom."""
    nx, ny = round((x1 - x0) / s), round((y1 - y0) / s)
    if abs(nx * s - (x1 - x0)) > 1e-9 * (x1 - x0) or abs(ny * s - (y1 - y0)) > 1e-9 * (y1 - y0):
        raise InputError(f"the spacing {s:g} does not tile the {x1 - x0:g} x {y1 - y0:g} rectangle: choose a "
                         "spacing that divides both sides")
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="xy")
    return np.column_stack([x0 + (i.ravel() + 0.5) * s, y0 + (j.ravel() + 0.5) * s])


class PenetrationBuilder(SceneBuilder):
    name = "penetration"
    description = ("a rigid ball fired at an elastic-plastic smooth-particle plate (Hoover 2007, section VII, "
                   "Fig. 11)")
    parameters = {
        "half_width": Param(float, "the plate spans -half_width <= x <= half_width", gt=0),
        "thickness": Param(float, "plate thickness (its top surface at y = 0)", gt=0),
        **SOLID_PARAMETERS,
        "ball_radius": Param(float, "radius R of the rigid ball", gt=0),
        "ball_density": Param(float, "the ball's mass is pi R^2 times this", gt=0),
        "ball_speed": Param(float, "the ball's initial speed, downwards (-y)", ge=0),
        "gap": Param(float, "initial clearance between the ball and the plate's top surface", ge=0),
        "contact_factor": Param(float, "contact stiffness k = contact_factor E / sqrt(spacing)", gt=0),
    }
    observables_doc = {
        **{f"{name}_t{t}": f"{what} at t = {t}" for t in (4, 12, 20) for name, what in (
            ("time", "the time of the frame nearest"),
            ("ball_vy", "the ball's velocity (y)"),
            ("depth", "depth of the ball's lowest point below the plate's initial top surface"),
            ("deflection", "largest downward displacement of any plate particle"),
            ("bottom_deflection", "largest downward displacement of the plate's bottom surface"),
            ("plastic_area", "area of the plate with plastic strain above 1e-3"),
            ("plastic_depth", "depth of the plastic zone below the initial top surface"),
            ("max_ep", "the largest plastic strain"))},
        "ball_vy_initial": "the ball's initial velocity",
        "ball_vy_final": "the ball's velocity at the end",
        "depth_final": "the ball's depth at the end",
        "time_final": "the time of the last frame",
        "depth_max": "the deepest the ball reached",
        "time_depth_max": "when it reached it",
        "momentum_change": "|P_end - P_0| of plate and ball together (no external force: zero to roundoff)",
    }

    def derived_parameters(self, params: dict) -> dict:
        e, nu, rho = params["youngs"], params["poisson"], params["density"]
        lam, g = e * nu / ((1 + nu) * (1 - 2 * nu)), e / (2 * (1 + nu))
        n = round(2 * params["half_width"] / params["spacing"]) * round(params["thickness"] / params["spacing"])
        return {"plate_particles": n, "p_wave_speed": math.sqrt((lam + 2 * g) / rho),
                "shear_wave_speed": math.sqrt(g / rho),
                "ball_mass": math.pi * params["ball_radius"] ** 2 * params["ball_density"],
                "contact_stiffness": params["contact_factor"] * e / math.sqrt(params["spacing"])}

    def size_estimate(self, params: dict) -> tuple[float, float]:
        """The plate's (2 half_width / s)(thickness / s) particles and the ball; pi (h/s)^2 neighbours each."""
        s = params["spacing"]
        plate = (2.0 * params["half_width"] / s) * (params["thickness"] / s)
        return plate + 1.0, math.pi * params["h_over_spacing"] ** 2

    def build(self, params: dict) -> Built:
        s, w, t, r = params["spacing"], params["half_width"], params["thickness"], params["ball_radius"]
        plate = square_lattice(-w, w, -t, 0.0, s)
        solid = solid_of(params)
        yc = r + params["gap"]
        ball = BallContact(stiffness=params["contact_factor"] * params["youngs"] / math.sqrt(s), cutoff=r + 0.5 * s,
                           radius=r)
        x = np.vstack([plate, [[0.0, yc]]])
        v = np.zeros_like(x)
        v[-1, 1] = -params["ball_speed"]
        m = np.concatenate([np.full(len(plate), params["density"] * s * s),
                            [math.pi * r * r * params["ball_density"]]])
        types = np.concatenate([np.ones(len(plate), int), [2]])
        margin = 2.0 * params["h_over_spacing"] * s
        box = Box(lo=(-w - margin, -t - margin), hi=(w + margin, yc + r + margin), periodic=(False, False))
        return Built(box=box, particles=Particles.create(x, v, m, types=types), interactions=(solid, ball))

    def default_dt(self, params: dict) -> float:
        return 0.01 * params["spacing"]

    def default_time(self, params: dict) -> float:
        return 20.0

    def observables(self, scene, final, thermo: dict) -> dict:
        p0 = np.sum(scene.particles.masses[:, None] * scene.particles.velocities, axis=0)
        p1 = np.sum(scene.particles.masses[:, None] * final.v[:, :2], axis=0)
        return {"momentum_change": float(np.linalg.norm(p1 - p0))}

    def validation_report(self, ctx) -> ValidationReport:
        return _report(ctx)

    def analyses(self) -> tuple[Analysis, ...]:
        return (Analysis("penetration", lambda scene, run_dir: finite(run_measures(run_dir, meta=meta_of(scene))),
                         "the ball's velocity and depth, the plate's deflection and plastic zone at t = 4, 12, 20 "
                         "(twoview.analysis.penetration)"),)


def meta_of(scene) -> tuple[float, dict]:
    """(dt, parameters) of a scene, for the analyses of a run whose summary.json is not written yet."""
    return scene.run.dt, scene.parameters


def finite(d: dict) -> dict:
    """NaN (e.g. no plastic zone yet) as None, which summary.json writes as null."""
    return {k: (v if isinstance(v, float) and math.isfinite(v) else None) for k, v in d.items()}


BUILDER = PenetrationBuilder()


HISTORY_KEYS = {"vy": "max_vy_difference", "depth": "max_depth_difference"}


@measurement("penetration.history_difference", "largest |difference| of the ball's velocity (quantity = vy) or "
             "depth (depth) between two runs over their common frames (twoview.analysis.penetration)", runs="two",
             quantity=(str, "vy"))
def _m_history_difference(ctx, runs, quantity="vy"):
    if quantity not in HISTORY_KEYS:
        raise InputError(f"penetration.history_difference: quantity must be vy or depth, not {quantity!r}")
    a, b = runs
    c = ctx.memo(("penetration.history", a.name, b.name), lambda: compare_histories(a.dir, b.dir))
    key = HISTORY_KEYS[quantity]
    return [Measured(None, c[key], run_context(a), note=f"largest at t = {c['time_' + key]:g} of "
                     f"[{c['t_start']:g}, {c['t_end']:g}] ({c['n_times']} frames)")]


CONVERGENCE_KEYS = ("ball_vy_t20", "depth_t20", "bottom_deflection_t20", "plastic_area_t20")


def convergence(observables: dict) -> list[dict]:
    """Differences |a - b| of the t = 20 measures between successive spacings (``observables``: spacing ->
    summary observables), coarsest first; None where either run lacks the measure."""
    out = []
    spacings = sorted(observables, reverse=True)
    for a, b in zip(spacings[:-1], spacings[1:]):
        diff = {}
        for k in CONVERGENCE_KEYS:
            va, vb = observables[a].get(k), observables[b].get(k)
            diff[k] = None if va is None or vb is None else abs(va - vb)
        out.append({"spacings": [a, b], "differences": diff})
    return out


def _impact_runs(ctx, engine: str) -> dict:
    """spacing -> run of the impact on ``engine`` (the runs named ENGINE-s...)."""
    return {r.scene.parameters["spacing"]: r for name, r in ctx.runs.items()
            if name.startswith(f"{engine}-s") and r.summary.get("status") == "ok"}


def _fmt(v, f=".3f"):
    return "n/a" if v is None else format(v, f)


def _report(ctx) -> ValidationReport:
    from ..plotting import comparison_figure
    figures, notes, extra = [], [], {}
    ref, lmp = _impact_runs(ctx, "reference"), _impact_runs(ctx, "lammps")
    both = sorted(set(ref) & set(lmp))
    if both:
        s = 0.5 if 0.5 in both else both[0]
        fig11_figure({f"reference (s = {s:g})": ref[s].dir, f"lammps (s = {s:g})": lmp[s].dir},
                     ctx.figures_dir / "fig11.png")
        figures.append((f"Fig. 11 analogue: the plate coloured by plastic strain at t = 4, 12, 20 for -60 < x < 60, "
                        f"the reference engine (left) and LAMMPS smd/tlsph (right), spacing {s:g}", "fig11.png"))
    impact = {f"{e} s = {s:g}": r.dir for e, runs in (("reference", ref), ("lammps", lmp)) for s, r in
              sorted(runs.items())}
    if impact:
        history_figure(impact, ctx.figures_dir / "history.png")
        figures.append(("The ball's velocity and depth below the plate's initial top surface against time, every "
                        "impact run", "history.png"))
    p = next(iter(ctx.runs.values())).scene.parameters
    for e, runs in (("reference", ref), ("lammps", lmp)):
        for s, r in sorted(runs.items()):
            o = r.summary.get("observables") or {}
            notes.append(f"{e}, s = {s:g} ({r.scene.particles.n - 1} plate particles, {r.summary['wall_seconds']:.1f} s): "
                         + "; ".join(f"t = {t}: ball vy {_fmt(o.get(f'ball_vy_t{t}'))}, depth "
                                     f"{_fmt(o.get(f'depth_t{t}'), '.2f')}, bottom deflection "
                                     f"{_fmt(o.get(f'bottom_deflection_t{t}'), '.2f')}, plastic area "
                                     f"{_fmt(o.get(f'plastic_area_t{t}'), '.0f')}" for t in (4, 12, 20))
                         + f"; momentum change {_fmt(o.get('momentum_change'), '.2g')}.")
            extra.setdefault(e, {})[f"{s:g}"] = {"wall_seconds": r.summary["wall_seconds"], "observables": o}
    for e, runs in (("reference", ref), ("lammps", lmp)):
        conv = convergence({s: r.summary.get("observables") or {} for s, r in runs.items()})
        if conv:
            notes.append(f"{e}, convergence with the spacing (differences of successive resolutions): " + "; ".join(
                f"s = {c['spacings'][0]:g} vs {c['spacings'][1]:g}: " + ", ".join(
                    f"{k} {_fmt(c['differences'][k], '.3g')}" for k in CONVERGENCE_KEYS) for c in conv) + ".")
            extra.setdefault("convergence", {})[e] = conv
    for s in both:
        c = compare_histories(ref[s].dir, lmp[s].dir)
        notes.append(f"s = {s:g}, reference vs LAMMPS over t in [{c['t_start']:g}, {c['t_end']:g}]: the ball's vy "
                     f"differs by at most {c['max_vy_difference']:.2e} (t = {c['time_max_vy_difference']:g}), its "
                     f"depth by {c['max_depth_difference']:.2e} (t = {c['time_max_depth_difference']:g}).")
        extra.setdefault("agreement", {})[f"{s:g}"] = c
    if "short-reference" in ctx.runs and "short-lammps" in ctx.runs:
        a, b = ctx.runs["short-reference"], ctx.runs["short-lammps"]
        comparison_figure(ctx.figures_dir / "step_for_step.png", ctx.compare(a, b)[1],
                          ("reference/verlet", "lammps/verlet"))
        figures.append(("Step for step: the first 200 steps of the impact at spacing 1 (contact from t = 0.25)",
                        "step_for_step.png"))
    cp, cs = wave_speeds(p["youngs"], p["poisson"], p["density"])
    fronts, exact = {}, {}
    for case, comp, c in (("p-wave", "x", cp), ("s-wave", "y", cs)):
        for e in ("reference", "lammps"):
            r = ctx.runs.get(f"{case}-{e}")
            if r is None or r.summary.get("status") != "ok":
                continue
            fronts[f"{case} {e}"] = wave_front(r.dir, comp, band=5.0, c_p=cp)
            exact[f"{case} {e}"] = c
    if fronts:
        wave_figure(fronts, ctx.figures_dir / "waves.png", exact=exact,
                    title="Elastic pulses in the free block: position of the right-going pulse")
        figures.append(("Elastic wave speeds: the pulse positions against time with the fitted and the exact "
                        "speeds (c_p = sqrt((K + 4G/3)/rho), c_s = sqrt(G/rho)), both engines", "waves.png"))
    for e in ("reference", "lammps"):
        r = ctx.runs.get(f"uniaxial-{e}")
        if r is None or r.summary.get("status") != "ok":
            continue
        q = r.scene.parameters
        uniaxial_figure(uniaxial_history(r.dir, region=2.0), ctx.figures_dir / f"uniaxial-{e}.png", q["rate"],
                        q["youngs"], q["poisson"], q["yield_stress"], title=f"uniaxial strain, {e}")
        figures.append((f"The elastic limit under uniaxial strain ({e}): the centre's stresses against the exact "
                        "hypoelastic perfectly plastic solution", f"uniaxial-{e}.png"))
    return ValidationReport(figures=figures, notes=notes, extra=extra)
