"""The smooth-particle shock tube against the exact Riemann solution (LAMMPS's own SPH example, and Sod's problem).

A quasi-1D tube in 2D: ``rows`` rows of particles on a square lattice of
spacing s across a periodic width W = rows s, columns at x = k s from
``x_min`` to ``x_max``; the columns with x <= 0 hold the left state (type 1),
those with x >= s the right state (type 2), so the diaphragm sits at
x0 = s/2.  Every particle stands for an area s^2, so the density ratio is
carried by the masses m = rho s^2 per type.  The ideal gas of LAMMPS's
sph/idealgas (gamma = 1.4), summation density with the quartic kernel of
sph/rhosum, Lucy's kernel in the forces, both of range h, Monaghan's linear
viscosity alpha, fix sph's integrator, and the forces across the tube held
at zero (fix setforce NULL 0.0 0.0), so that the rows stay rows.  The tube's
ends are free surfaces: they send rarefactions inwards from the ends, which
the comparison region must not reach.

``case = "lammps-example"`` is examples/PACKAGES/sph/shock_tube of the LAMMPS
source (left rho = 1, p = 1; right rho = 0.25, p = 0.25; s = 1, h = 4,
alpha = 0.75, tube -100..150, 8 rows, dt = 0.05, t = 20); ``case = "sod"``
is Sod's problem (1, 0, 1 | 0.125, 0, 0.1) in the same tube.
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis.shock import convergence_order, profile_errors
from ..checks.measures import Measured, measurement, run_context
from ..errors import InputError
from ..physics import riemann
from ..plotting import comparison_figure
from ..plotting_shock import convergence_figure, profiles_figure
from ..scene.builder import Built, SceneBuilder, ValidationReport
from ..scene.model import Box, FrozenAxes, Particles, SmoothParticles
from ..scene.params import Param
from ..trajio import last_frame

GAMMA = 1.4  # LAMMPS's sph/idealgas hard-codes P = 0.4 rho e
CASES = {  # (left, right) states (rho, u, p)
    "lammps-example": (riemann.State(1.0, 0.0, 1.0), riemann.State(0.25, 0.0, 0.25)),
    "sod": (riemann.State(1.0, 0.0, 1.0), riemann.State(0.125, 0.0, 0.1)),
}
LAYOUTS = ("equal-spacing", "equal-mass")
MARGIN_H = 2.0  # the wave region is widened by this many kernel ranges on each side

PARAMETERS = {
    "case": Param(str, "the left and right states: LAMMPS's SPH example or Sod's problem", choices=tuple(CASES)),
    "spacing": Param(float, "lattice spacing s (the particles' area is s^2; LAMMPS's example: 1)", gt=0),
    "h_over_spacing": Param(float, "kernel range h in lattice spacings (LAMMPS's example: 4)", ge=1.0, le=20.0),
    "rows": Param(int, "rows of particles across the periodic width (width = rows * spacing >= 2 h)", ge=1),
    "x_min": Param(float, "left end of the tube (a free surface)"),
    "x_max": Param(float, "right end of the tube (a free surface)"),
    "viscosity": Param(float, "Monaghan's artificial-viscosity alpha (LAMMPS's example: 0.75)", ge=0),
    "conductivity": Param(float, "diffusivity D of e (sph/heatconduction): an artificial conductivity that relaxes "
                          "the pressure blip at the contact; 0 in LAMMPS's example", ge=0),
    "layout": Param(str, "equal-spacing: one lattice, masses rho s^2 per type (LAMMPS's example); equal-mass: one "
                    "type, the right lattice k times coarser, rho_left/rho_right = k^2", choices=LAYOUTS),
}

OBSERVABLES = {
    "rho_l1": "(1/L) integral |rho - rho_exact| dx over the wave region widened by 2 h (L its exact width)",
    "u_l1": "the same for the velocity v_x", "p_l1": "the same for the pressure 0.4 rho e",
    "rho_mean_abs": "mean |rho - rho_exact| over the particles of the widened wave region",
    "u_mean_abs": "mean |u - u_exact| there", "p_mean_abs": "mean |p - p_exact| there",
    "rho_l1_bound": "h TV(rho_exact) / L: the L1 error of every change of the exact profile spread over 4 h "
                    "(twoview.analysis.shock)",
    "u_l1_bound": "the same bound for u", "p_l1_bound": "the same bound for p",
    "ends_clear": "1 if the rarefactions from the tube's free ends have not reached the wave region, else 0",
    "momentum_change": "|P_end - P_0|",
    "wave_region_lo": "left end of the compared region (left head - 2 h)",
    "wave_region_hi": "right end of the compared region (right head + 2 h)",
}


def _states(params) -> tuple:
    return CASES[params["case"]]


def _h(params) -> float:
    return params["spacing"] * params["h_over_spacing"]


class ShockTubeBuilder(SceneBuilder):
    name = "shock-tube"
    description = "SPH shock tube (LAMMPS's own example, or Sod) against the exact Riemann solution"
    parameters = PARAMETERS
    observables_doc = OBSERVABLES

    def size_estimate(self, params: dict) -> tuple[float, float]:
        """(x_max - x_min) / s + 1 columns of ``rows`` particles (the equal-mass layout has fewer), pi (h/s)^2
        neighbours each."""
        s = params["spacing"]
        columns = max(0.0, (params["x_max"] - params["x_min"]) / s) + 1.0
        return columns * float(params["rows"]), math.pi * params["h_over_spacing"] ** 2

    def build(self, params: dict) -> Built:
        s, h, rows = params["spacing"], _h(params), params["rows"]
        k0, k1 = math.ceil(params["x_min"] / s - 1e-9), math.floor(params["x_max"] / s + 1e-9)
        if k0 > 0 or k1 < 1:
            raise InputError(f"the tube x_min..x_max = {params['x_min']:g}..{params['x_max']:g} must hold columns "
                             f"on both sides of the diaphragm (x <= 0 and x >= spacing = {s:g})")
        if rows * s < 2.0 * h:
            raise InputError(f"rows * spacing = {rows * s:g} is narrower than 2 h = {2 * h:g}: a particle would meet "
                             f"its own periodic image; raise rows to {math.ceil(2 * h / s)}")
        left, right = _states(params)
        if params["layout"] == "equal-mass":
            x, types, k = _equal_mass_lattice(params, left, right, k0, k1)
            masses = np.full(len(x), left.rho * s * s)
        else:
            # x runs fastest, rows slowest: the order of LAMMPS's create_atoms on a lattice (see the scene file)
            xs, ys = np.meshgrid(np.arange(k0, k1 + 1) * s, (np.arange(rows) - rows / 2.0) * s, indexing="xy")
            x = np.column_stack([xs.ravel(), ys.ravel()])
            types = np.where(x[:, 0] <= 0.5 * s, 1, 2)
            masses = np.where(types == 1, left.rho, right.rho) * s * s
        is_left = x[:, 0] <= 0.5 * s
        state = np.where(is_left[:, None], [[left.rho, left.u, left.p]], [[right.rho, right.u, right.p]])
        rho, u, p = state.T
        v = np.column_stack([u, np.zeros_like(u)])
        e = riemann.internal_energy(rho, p, GAMMA)  # per unit mass
        sph = SmoothParticles(kernel="lucy", h=h, eos="ideal-gas", density="summation", density_kernel="quartic",
                              viscosity=params["viscosity"], conductivity=params["conductivity"])
        box = Box(lo=(k0 * s - 0.5 * s, -0.5 * rows * s), hi=(k1 * s + 0.5 * s, 0.5 * rows * s),
                  periodic=(False, True))
        return Built(box=box, particles=Particles.create(x, v, masses, types=types, density=rho, energy=e),
                     interactions=(sph,), fields=(FrozenAxes(axes=(1,)),))

    def derived_parameters(self, params: dict) -> dict:
        left, right = _states(params)
        return {"left": {"rho": left.rho, "u": left.u, "p": left.p},
                "right": {"rho": right.rho, "u": right.u, "p": right.p},
                "x0": 0.5 * params["spacing"], "gamma": GAMMA, "h": _h(params)}

    def observables(self, scene, final, thermo: dict) -> dict:
        params, p = scene.parameters, scene.particles
        x, v, rho, e = final.x, final.v, final.columns["rho"], final.columns["e"]  # sorted by id, as p
        t = float(thermo["time"][-1])
        err = tube_errors(params, x[:, 0], v[:, 0], rho, e, p.masses, t)
        mom = (v[:, :2] * p.masses[:, None]).sum(axis=0) - (p.velocities * p.masses[:, None]).sum(axis=0)
        out = {f"{q}_{k}": err[q][k] for q in ("rho", "u", "p") for k in ("l1", "mean_abs", "l1_bound")}
        out.update(ends_clear=float(err["ends_clear"]), momentum_change=float(np.linalg.norm(mom)),
                   wave_region_lo=err["region"][0], wave_region_hi=err["region"][1])
        return out

    def validation_report(self, ctx) -> ValidationReport:
        figures, notes, extra = [], [], {}
        for case in CASES:
            runs = [r for r in ctx.runs.values() if r.scene.parameters["case"] == case
                    and r.summary.get("status") == "ok" and r.group in ("reference", "lammps", "sod-reference",
                                                                          "sod-lammps")]
            if runs:
                name = f"profiles-{case}.png"
                profiles_figure(ctx.figures_dir / name, [(r.name, *final_profile(r)) for r in runs],
                                *_states(runs[0].scene.parameters), GAMMA, runs[0].scene.run.time,
                                0.5 * runs[0].scene.parameters["spacing"])
                figures.append((f"{case}: SPH particles (density, velocity, pressure, internal energy) against the "
                                f"exact Riemann solution at t = {runs[0].scene.run.time:g}", name))
        series = {}
        for label, names in (("LAMMPS's example states", ("lammps", "lammps-finer", "lammps-finest")),
                             ("Sod", ("sod-lammps", "sod-lammps-finer", "sod-lammps-finest"))):
            pts = [(_h(ctx.runs[n].scene.parameters), ctx.runs[n].summary["observables"]["rho_l1"])
                   for n in names if n in ctx.runs and ctx.runs[n].summary.get("status") == "ok"]
            if pts:
                series[label] = pts
        if series:
            extra["convergence"] = {g: {"points": pts, "order": convergence_order(*zip(*pts))}
                                    for g, pts in series.items()}
            convergence_figure(ctx.figures_dir / "convergence.png", series,
                               {g: rec["order"] for g, rec in extra["convergence"].items()})
            figures.append(("L1 error of the density against the kernel range h (spacing = h^2/16), with the fitted "
                            "order", "convergence.png"))
            for g, rec in extra["convergence"].items():
                notes.append(f"{g}: L1(rho) " + ", ".join(f"{e:.4g} at h = {s:.3g}" for s, e in rec["points"])
                             + (f"; measured order {rec['order']:.2f}" if rec["order"] is not None else ""))
        for a, b in (("equal-mass-reference", "equal-mass-lammps"),):
            if a in ctx.runs and b in ctx.runs:
                rec, s = ctx.compare(ctx.runs[a], ctx.runs[b])
                name = f"step-for-step-{a}.png"
                comparison_figure(ctx.figures_dir / name, s, (f"reference ({a})", f"LAMMPS ({b})"))
                figures.append((f"Reference against LAMMPS's SPH package, frame by frame ({a} vs {b})", name))
        for r in ctx.runs.values():
            o = r.summary.get("observables") or {}
            if "rho_l1" in o:
                notes.append(f"{r.name}: L1 rho {o['rho_l1']:.4g}, u {o['u_l1']:.4g}, p {o['p_l1']:.4g}; mean |rho - "
                             f"exact| {o['rho_mean_abs']:.4g}; {r.summary['n_particles']} particles, "
                             f"{r.summary['wall_seconds']:.2f} s")
        return ValidationReport(figures=figures, notes=notes, extra=extra)


def _equal_mass_lattice(params, left, right, k0: int, k1: int):
    """One type of equal masses: the right state's lattice is k = sqrt(rho_left/rho_right) times coarser in x and y
    (cells of side k s starting at the diaphragm x0 = s/2), so that every particle stands for the same mass."""
    s, rows = params["spacing"], params["rows"]
    k = math.isqrt(round(left.rho / right.rho))
    if k < 1 or abs(k * k * right.rho - left.rho) > 1e-12 * left.rho or rows % k:
        raise InputError(f"layout = equal-mass needs rho_left / rho_right = k^2 for a whole k dividing rows = {rows}; "
                         f"the {params['case']} case has {left.rho / right.rho:g}: use layout = equal-spacing")
    xl, yl = np.meshgrid(np.arange(k0, 1) * s, (np.arange(rows) - rows / 2.0) * s, indexing="xy")
    n_right = int(math.floor((k1 * s - 0.5 * s) / (k * s) + 1e-9))
    xr, yr = np.meshgrid(0.5 * s + (np.arange(n_right) + 0.5) * k * s,
                         -0.5 * rows * s + (np.arange(rows // k) + 0.5) * k * s - 0.5 * s, indexing="xy")
    x = np.column_stack([np.concatenate([xl.ravel(), xr.ravel()]), np.concatenate([yl.ravel(), yr.ravel()])])
    return x, np.ones(len(x), int), k


def tube_errors(params: dict, x, u, rho, e, masses, t: float) -> dict:
    """Profile errors of a tube's particles at time t (analysis.shock.profile_errors), and whether the rarefactions
    from the free ends (speed c of each end state) are still outside the compared region."""
    left, right = _states(params)
    h, s = _h(params), params["spacing"]
    p = (GAMMA - 1.0) * rho * e
    err = profile_errors(x, rho, u, p, masses / rho, params["rows"] * s, left, right, GAMMA, t, 0.5 * s,
                         MARGIN_H * h, h)
    c_left, c_right = (math.sqrt(GAMMA * q.p / q.rho) for q in (left, right))
    lo, hi = err["region"]
    err["ends_clear"] = params["x_min"] + (left.u + c_left) * t + h < lo and \
        params["x_max"] + (right.u - c_right) * t - h > hi
    return err


def final_profile(run):
    """(x, u, rho, p, e) of a run's last frame, sorted by x."""
    f = last_frame(run.dir / "traj.dump")
    rho, e = f.columns["rho"], f.columns["e"]
    k = np.argsort(f.x[:, 0])
    return f.x[k, 0], f.v[k, 0], rho[k], (GAMMA - 1.0) * rho[k] * e[k], e[k]


@measurement("shock-tube.order", "measured order of convergence of an observable (e.g. rho_l1) with the kernel range h "
             "(against = \"h\") or the lattice spacing: least-squares slope of log error against log h or spacing over "
             "the runs", runs="group", of=(str, "rho_l1"), against=(str, "h"))
def _m_order(ctx, runs, of="rho_l1", against="h"):
    if against not in ("h", "spacing"):
        raise InputError(f"shock-tube.order: against must be h or spacing, got {against!r}")
    pts = [(_h(r.scene.parameters) if against == "h" else r.scene.parameters["spacing"],
            (r.summary.get("observables") or {}).get(of)) for r in runs]
    usable = [(s, e) for s, e in pts if e is not None]
    order = convergence_order(*zip(*usable)) if len(usable) >= 2 else None
    return [Measured(None, order, run_context(runs[0]),
                     note=f"{of}: " + ", ".join(f"{e:.4g} at {against} = {s:g}" for s, e in usable))]


BUILDER = ShockTubeBuilder()
