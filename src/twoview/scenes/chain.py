"""Hoover's periodic harmonic chain (paper section II, Figs. 3 and 4).

n unit masses joined by springs of stiffness k and rest length ``spacing`` on a
periodic line, started at rest in one standing normal mode (twoview.physics.chain);
``mode = "1"`` is the lowest-frequency oscillation of Fig. 3, ``mode = "all"``
superposes every mode 1..n/2, so that the highest (w = 2 sqrt(k/m) for even n)
sets the stability limit of the integrators.

Validation (validation/chain.toml): the RK4 error at Fig. 4's six timesteps
against the exact amplification factor, the RK4 and Verlet slopes, Verlet's
shadow energy and maximum error on both engines, step-for-step agreement of
reference Verlet and LAMMPS fix nve, and of 1 and 2 MPI ranks.
"""

from __future__ import annotations

import numpy as np

from ..analysis.tradeoff import advice, crossover, fit_slope, pareto_front, summary_row
from ..checks.measures import Measured, measurement, run_context
from ..errors import InputError
from ..physics import chain as physics
from ..physics.linear_theory import rk4_energy_ratio, verlet_shadow_energy
from ..plotting import comparison_figure, error_vs_time_figure, loglog_fit_figure, pareto_figure
from ..rundir import read_thermo
from ..scene.builder import Built, SceneBuilder, ValidationReport
from ..scene.model import Box, HarmonicBonds, Particles
from ..scene.params import Param
from ..trajio import iter_frames

EPS = float(np.finfo(float).eps)  # 2.2e-16


def _mode_error(text: str) -> str | None:
    if text == "all":
        return None
    try:
        q = int(text)
    except ValueError:
        return f"must be 'all' or a mode number 1..n/2, got {text!r}"
    return None if q >= 1 else f"must be 'all' or a mode number 1..n/2, got {text!r}"


def _modes(p: dict) -> dict:
    """The physics.chain arguments from the scene parameters."""
    return {"n": p["n"], "mode": p["mode"], "spring": p["spring"], "mass": p["mass"]}


def displacements(p: dict) -> np.ndarray:
    """Initial displacements u_i (n,) of the scene's mode(s)."""
    return physics.displacements(p["n"], p["mode"], p["amplitude"])


class ChainBuilder(SceneBuilder):
    name = "chain"
    description = "periodic harmonic chain started in a normal mode (Hoover 2007, section II, Figs. 3-4)"
    parameters = {
        "n": Param(int, "number of particles", ge=3),
        "mode": Param(str, "normal mode started: 1..n/2, or 'all'", check=_mode_error),
        "amplitude": Param(float, "displacement amplitude A of the (lowest) mode", gt=0),
        "spacing": Param(float, "lattice spacing = spring rest length", gt=0),
        "spring": Param(float, "spring stiffness k", gt=0),
        "mass": Param(float, "particle mass m", gt=0),
    }
    observables_doc = {
        "omega_min": "lowest excited mode frequency, 2 sqrt(k/m) sin(pi q/n)",
        "omega_max": "highest excited mode frequency",
        "predicted_final_rel_error": "exact final (E - E0)/E0 of the integrator used: RK4 amplification "
                                     "factor |R(i w dt)|^(2n) per mode, or Verlet's shadow energy",
        "final_rel_error_minus_predicted": "measured final relative energy error minus the prediction",
    }
    stability_steps = 5000

    def build(self, params: dict) -> Built:
        n, a = params["n"], params["spacing"]
        if max(physics.excited_modes(n, params["mode"])) > n // 2:
            raise InputError(f"mode: must be 'all' or a mode number 1..{n // 2} for n = {n}, got {params['mode']!r}")
        u = displacements(params)
        gaps = a + np.roll(u, -1) - u
        if gaps.min() <= 0.05 * a:
            raise InputError(f"amplitude = {params['amplitude']:g} is too large: neighbours would come within "
                             f"{gaps.min():.3g} of each other (spacing {a:g}); use an amplitude below "
                             f"{params['amplitude'] * 0.95 * a / (a - gaps.min()):.3g}")
        x = (np.arange(n) + 0.5) * a + u
        pairs = np.stack([np.arange(n), (np.arange(n) + 1) % n], axis=1)
        return Built(box=Box(lo=(0.0,), hi=(n * a,), periodic=(True,)),
                     particles=Particles.create(x[:, None], np.zeros((n, 1)), params["mass"]),
                     interactions=(HarmonicBonds(k=params["spring"], r0=a, pairs=pairs),))

    def observables(self, scene, final, thermo: dict) -> dict:
        p = scene.parameters
        n, k, m, a = p["n"], p["spring"], p["mass"], p["spacing"]
        w = physics.frequencies(n, k, m)[physics.excited_modes(n, p["mode"])]
        e = thermo["etotal"]
        measured = (e[-1] - e[0]) / e[0]  # K, Phi >= 0: the energy scale is E0 (twoview.monitor.energy_scale)
        dt, steps = scene.run.dt, int(thermo["step"][-1])
        if scene.run.integrator == "rk4":
            predicted = physics.rk4_final_rel_error(n, p["mode"], p["amplitude"], k, m, dt, steps)
        else:
            masses = np.full(n, m)
            f0 = physics.chain_forces(scene.particles.positions[:, 0], n * a, k, a)
            f1 = physics.chain_forces(final.x[:, 0], n * a, k, a)
            shadow0 = verlet_shadow_energy(thermo["ke"][0], thermo["pe"][0], f0, masses, dt)
            predicted = (shadow0 + dt * dt / 8.0 * np.sum(f1 * f1 / masses) - e[0]) / e[0]
        return {"omega_min": float(w.min()), "omega_max": float(w.max()),
                "predicted_final_rel_error": float(predicted),
                "final_rel_error_minus_predicted": float(measured - predicted)}

    def stability_theory(self, params: dict, integrator: str) -> float:
        return physics.stability_limit(**_modes(params), integrator=integrator)

    def validation_report(self, ctx) -> ValidationReport:
        return _report(ctx)


BUILDER = ChainBuilder()


def shadow_drift(run) -> float:
    """max_t |E_shadow(t) - E_shadow(0)| / E(0) over the trajectory frames of a Verlet run of the chain."""
    p = run.scene.parameters
    th = read_thermo(run.dir)
    row = {int(s): i for i, s in enumerate(th["step"])}
    masses = np.full(p["n"], p["mass"])
    values = []
    for fr in iter_frames(run.dir / "traj.dump"):
        f = physics.chain_forces(fr.columns["x"], p["n"] * p["spacing"], p["spring"], p["spacing"])
        i = row[fr.step]
        values.append(verlet_shadow_energy(th["ke"][i], th["pe"][i], f, masses, run.scene.run.dt))
    values = np.array(values)
    return float(np.max(np.abs(values - values[0])) / abs(th["etotal"][0]))


@measurement("chain.shadow_drift", "largest change of Verlet's shadow energy K + Phi - (dt^2/8) sum |F|^2/m over the "
             "frames of a chain run, relative to E0; context roundoff: eps (L/A)(1 + sqrt(steps)), the scale of "
             "rounding for coordinates of size L = n spacing carrying extensions of size A")
def _m_shadow_drift(ctx, runs):
    out = []
    for r in runs:
        p = r.scene.parameters
        roundoff = EPS * (p["n"] * p["spacing"] / p["amplitude"]) * (1.0 + np.sqrt(r.scene.run.steps))
        out.append(Measured(r.name, shadow_drift(r), {**run_context(r), "roundoff": float(roundoff)}))
    return out


def _report(ctx) -> ValidationReport:
    fig = ctx.figures_dir
    rk4 = ctx.group("reference-rk4")
    p = rk4[0].scene.parameters
    n, u0 = p["n"], displacements(p)
    kmat, masses = physics.stiffness_matrix(n, p["spring"]), np.full(n, p["mass"])
    curves = []
    for r in rk4:
        th = ctx.thermo(r)
        curves.append((f"dt={r.scene.run.dt:g}", th["time"], (th["etotal"] - th["etotal"][0]) / th["etotal"][0], "-"))
        pred = rk4_energy_ratio(u0, np.zeros(n), kmat, masses, r.scene.run.dt, th["step"]) - 1.0
        curves.append(("_", th["time"], pred, "k:"))
    error_vs_time_figure(fig / "fig4_rk4_energy_error.png",
                         [{"title": "Reference RK4 (dotted: exact amplification-factor prediction)", "curves": curves}],
                         title="Harmonic chain, cf. Hoover 2007 Fig. 4")
    panels, groups, slopes = [], {}, {}
    sweeps = {"reference/verlet": ctx.group("reference-verlet"), "lammps/verlet": ctx.group("lammps-verlet")}
    for key, runs in sweeps.items():
        panels.append({"title": f"velocity Verlet, {key.split('/')[0]}" + (" (fix nve)" if "lammps" in key else ""),
                       "curves": [(f"dt={r.scene.run.dt:g}", ctx.thermo(r)["time"],
                                   (ctx.thermo(r)["etotal"] - ctx.thermo(r)["etotal"][0]) / ctx.thermo(r)["etotal"][0],
                                   "-") for r in runs]})
    for key, runs, err in (("reference/rk4", rk4, "final_rel_error"),
                           ("reference/verlet", sweeps["reference/verlet"], "max_abs_rel_error"),
                           ("lammps/verlet", sweeps["lammps/verlet"], "max_abs_rel_error")):
        dts, errs = [r.scene.run.dt for r in runs], [abs(r.summary["energy"][err]) for r in runs]
        groups[key] = (dts, errs)
        fit = fit_slope(dts, errs, [r.scene.run.steps for r in runs])
        slopes[key] = (fit[0], fit[1]) if fit else None
    error_vs_time_figure(fig / "verlet_energy_error.png", panels,
                         title="Velocity Verlet: bounded energy error, maximum (w dt)^2/4")
    loglog_fit_figure(fig / "slopes.png", groups, "dt", "energy error", slopes,
                      title="Energy error against dt (RK4: final error; Verlet: max error)")
    a, b = ctx.check_runs("step_for_step_position_difference")
    rec, series = ctx.compare(a, b)
    comparison_figure(fig / "step_for_step.png", series, (a.name, b.name))
    rows = [summary_row(r.summary) for r in ctx.runs.values()]
    key = "max_abs_rel_error"
    pareto_figure(fig / "speed_accuracy.png", rows, {key: [rows[k] for k in pareto_front(rows, key)]},
                  {key: crossover(rows, key)}, keys=((key, "energy error"),),
                  title="Energy error against cost: every run of this validation")
    e001 = rk4[0].summary["energy"]
    time = rk4[0].scene.run.time
    cx = crossover(rows, key)
    return ValidationReport(
        figures=[("Fig. 4 analogue: |E(t)-E(0)|/E(0) for RK4 at six timesteps, with the exact prediction",
                  "fig4_rk4_energy_error.png"),
                 ("Velocity Verlet on both engines: bounded, second-order energy error", "verlet_energy_error.png"),
                 ("Slopes: RK4 fifth order, Verlet second order", "slopes.png"),
                 (f"Step-for-step difference of reference Verlet and LAMMPS fix nve at dt = {a.scene.run.dt:g}",
                  "step_for_step.png"),
                 ("Speed against accuracy: energy error against force evaluations, Pareto front dashed",
                  "speed_accuracy.png")],
        notes=[f"Run length t = {time:g} for every dt (a whole number of steps for each of the six Fig. 4 timesteps); "
               f"thermo every step; initial state: mode {p['mode']}, amplitude {p['amplitude']:g}, at rest.",
               f"Hoover writes that dt = 0.01 reproduces the dynamics to double-precision accuracy. Measured here at "
               f"dt = {rk4[0].scene.run.dt:g} and t = {time:g}: relative energy error {e001['final_rel_error']:.3g} "
               "(the exact RK4 prediction is within rounding of it). The paper does not state the time span of "
               "Fig. 4; the error grows linearly in t, so a shorter span gives a proportionally smaller error.",
               "The LAMMPS runs here integrate with fix nve (velocity Verlet); RK4 runs on the reference engine "
               "(RK4 on LAMMPS forces, --engine lammps --integrator rk4, equals it to rounding: "
               "tests/test_lammps_rk4.py)."],
        advice=advice(rows, key, "energy error") + (
            [f"RK4 needs fewer force evaluations than Verlet for energy errors below {cx['error']:.2g} "
             f"(about {cx['force_evaluations']:.0f} evaluations over t = {time:g})"] if cx else []),
        extra={"slopes": {k: (v[0] if v else None) for k, v in slopes.items()},
               "step_for_step": {k: rec[k] for k in ("max_position_difference", "max_velocity_difference",
                                                     "max_energy_difference", "n_frames_compared")}})
