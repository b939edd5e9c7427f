"""Measurements behind ``twoview validate chain`` (cases in validation/chain.toml).

Runs: reference RK4, reference Verlet and LAMMPS Verlet at the six Fig. 4
timesteps, plus LAMMPS on 2 MPI ranks at one timestep.  Checks: the RK4
error against the exact amplification-factor prediction at every dt; the RK4
and Verlet slopes; Verlet's shadow energy on both engines; Verlet's maximum
error against (w dt)^2/4; step-for-step agreement of reference and LAMMPS
Verlet; agreement of 1 and 2 MPI ranks.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..compare import compare_runs
from ..engines import run_scene
from ..physics.linear_theory import rk4_energy_ratio, verlet_shadow_energy
from ..plotting import comparison_figure, error_vs_time_figure, loglog_fit_figure, pareto_figure
from ..rundir import read_thermo
from ..scene.loader import load_scene
from ..scenes import chain
from ..trajio import iter_frames
from ..verdicts import Check
from .timestep_study import advice, crossover, fit_slope, pareto_front

EPS = float(np.finfo(float).eps)  # 2.2e-16


def _run(stage, spec, sets, engine, integrator, dt, time, dump_every=None, ranks=1, progress=True):
    scene = load_scene(spec, sets, {"dt": dt, "time": time, "integrator": integrator})
    if dump_every is not None:
        scene = dataclasses.replace(scene, outputs=dataclasses.replace(scene.outputs, dump_every=dump_every))
    tag = f"{engine}-{integrator}-dt{dt:g}" + (f"-np{ranks}" if ranks > 1 else "")
    run_dir = stage / "runs" / tag
    summary = run_scene(scene, run_dir, engine, np_ranks=ranks, progress=progress)
    return scene, run_dir, summary


def shadow_drift(scene, run_dir) -> float:
    """max_t |E_shadow(t) - E_shadow(0)| / E(0) at the trajectory frames of a Verlet run."""
    p = scene.parameters
    th = read_thermo(run_dir)
    row = {int(s): i for i, s in enumerate(th["step"])}
    masses = np.full(p["n"], p["mass"])
    values = []
    for fr in iter_frames(run_dir / "traj.dump"):
        f = chain.chain_forces(fr.columns["x"], p["n"] * p["spacing"], p["spring"], p["spacing"])
        i = row[fr.step]
        values.append(verlet_shadow_energy(th["ke"][i], th["pe"][i], f, masses, scene.run.dt))
    values = np.array(values)
    return float(np.max(np.abs(values - values[0])) / abs(th["etotal"][0]))


def run_checks(stage, spec, sets, case, progress):
    dts, time = [float(d) for d in case["dts"]], float(case["time"])
    cfg = case["checks"]
    checks: list[Check] = []
    notes: list[str] = []
    runs: dict = {}
    for dt in dts:
        for engine, integ in (("reference", "rk4"), ("reference", "verlet"), ("lammps", "verlet")):
            runs[(engine, integ, dt)] = _run(stage, spec, sets, engine, integ, dt, time, progress=progress)

    scene0 = runs[("reference", "rk4", dts[0])][0]
    p = scene0.parameters
    n = p["n"]
    u0 = chain.displacements(p)
    kmat, masses = chain.stiffness_matrix(n, p["spring"]), np.full(n, p["mass"])
    single = p["mode"] != "all"
    w = chain.frequencies(n, p["spring"], p["mass"])[chain.excited_modes(p)]

    # RK4 against the exact amplification factor.
    c = cfg["rk4_energy_error"]
    rk4_curves, rk4_final = [], []
    for dt in dts:
        scene, run_dir, s = runs[("reference", "rk4", dt)]
        th = read_thermo(run_dir)
        expected = float(rk4_energy_ratio(u0, np.zeros(n), kmat, masses, dt, scene.run.steps)) - 1.0
        tol = c["rel_tolerance"] * abs(expected) + c["roundoff_per_step"] * scene.run.steps
        checks.append(Check(f"rk4_final_rel_error[dt={dt:g}]", s["energy"]["final_rel_error"], expected, tol,
                            c["source"]))
        rel = (th["etotal"] - th["etotal"][0]) / th["etotal"][0]
        rk4_curves.append((f"dt={dt:g}", th["time"], rel, "-"))
        pred = rk4_energy_ratio(u0, np.zeros(n), kmat, masses, dt, th["step"]) - 1.0
        rk4_curves.append(("_", th["time"], pred, "k:"))
        rk4_final.append((dt, s["energy"]["final_rel_error"], scene.run.steps))
    fit = fit_slope(*zip(*rk4_final))
    c = cfg["rk4_slope"]
    checks.append(Check("rk4_slope", fit[0] if fit else None, c["expected"], c["tolerance"], c["source"],
                        note=f"least squares on log|final_rel_error| vs log dt over dt = {fit[2] if fit else []}"))

    # Verlet: shadow energy, maximum error, slope, on both engines.
    verlet_panels, slopes, groups = [], {}, {}
    for engine, style in (("reference", "-"), ("lammps", "-")):
        verlet_curves = []
        verlet_panels.append({"title": f"velocity Verlet, {engine}" + (" (fix nve)" if engine == "lammps" else ""),
                              "curves": verlet_curves})
        pts = []
        for dt in dts:
            scene, run_dir, s = runs[(engine, "verlet", dt)]
            c = cfg["verlet_shadow_energy"]
            budget = c["roundoff_coefficient"] * EPS * (n * p["spacing"] / p["amplitude"]) * (1 + np.sqrt(scene.run.steps))
            checks.append(Check(f"verlet_shadow_energy_drift[{engine}, dt={dt:g}]", shadow_drift(scene, run_dir),
                                c["expected"], float(budget), c["source"]))
            if single:
                c = cfg["verlet_max_error"]
                expected = (w[0] * dt) ** 2 / 4.0
                checks.append(Check(f"verlet_max_abs_rel_error[{engine}, dt={dt:g}]",
                                    s["energy"]["max_abs_rel_error"], expected,
                                    expected * (w[0] * dt / 2.0) ** 2 + 1e-15 * scene.run.steps, c["source"]))
            th = read_thermo(run_dir)
            verlet_curves.append((f"dt={dt:g}", th["time"], (th["etotal"] - th["etotal"][0]) / th["etotal"][0],
                                  style))
            pts.append((dt, s["energy"]["max_abs_rel_error"], scene.run.steps))
        fit = fit_slope(*zip(*pts))
        c = cfg["verlet_slope"]
        checks.append(Check(f"verlet_slope[{engine}]", fit[0] if fit else None, c["expected"], c["tolerance"],
                            c["source"]))
        slopes[f"{engine}/verlet"] = (fit[0], fit[1]) if fit else None
        groups[f"{engine}/verlet"] = ([q[0] for q in pts], [q[1] for q in pts])
    rk4fit = fit_slope(*zip(*rk4_final))
    groups["reference/rk4"] = ([q[0] for q in rk4_final], [abs(q[1]) for q in rk4_final])
    slopes["reference/rk4"] = (rk4fit[0], rk4fit[1]) if rk4fit else None

    # Step for step, and MPI ranks.
    dt_s = float(case["step_for_step_dt"])
    if dt_s not in dts:
        runs[("reference", "verlet", dt_s)] = _run(stage, spec, sets, "reference", "verlet", dt_s, time,
                                                  progress=progress)
        runs[("lammps", "verlet", dt_s)] = _run(stage, spec, sets, "lammps", "verlet", dt_s, time, progress=progress)
    rec, series = compare_runs(runs[("reference", "verlet", dt_s)][1], runs[("lammps", "verlet", dt_s)][1])
    c = cfg["step_for_step"]
    for key in ("max_position_difference", "max_velocity_difference", "max_energy_difference"):
        checks.append(Check(f"step_for_step_{key.removeprefix('max_')}[dt={dt_s:g}]", rec[key], c["expected"],
                            c["tolerance"], c["source"],
                            note=f"{rec['n_frames_compared']} frames, {rec['n_thermo_rows_compared']} thermo rows; "
                                 + rec["precision"]))
    ranks = int(case["mpi_ranks"])
    _, mpi_dir, _ = _run(stage, spec, sets, "lammps", "verlet", dt_s, time, ranks=ranks, progress=progress)
    rec_mpi, _ = compare_runs(runs[("lammps", "verlet", dt_s)][1], mpi_dir)
    c = cfg["mpi_ranks"]
    checks.append(Check(f"lammps_1_vs_{ranks}_ranks_position_difference[dt={dt_s:g}]",
                        rec_mpi["max_position_difference"], c["expected"], c["tolerance"], c["source"]))

    # Figures.
    fig = stage / "figures"
    error_vs_time_figure(fig / "fig4_rk4_energy_error.png",
                         [{"title": "Reference RK4 (dotted: exact amplification-factor prediction)",
                           "curves": rk4_curves}],
                         title="Harmonic chain, cf. Hoover 2007 Fig. 4")
    error_vs_time_figure(fig / "verlet_energy_error.png", verlet_panels,
                         title="Velocity Verlet: bounded energy error, maximum (w dt)^2/4")
    loglog_fit_figure(fig / "slopes.png", groups, "dt", "energy error", slopes,
                      title="Energy error against dt (RK4: final error; Verlet: max error)")
    comparison_figure(fig / "step_for_step.png", series,
                      (f"reference/verlet dt={dt_s:g}", f"lammps/verlet dt={dt_s:g}"))
    # Speed and accuracy: the trade measured by these very runs.
    rows = [{"engine": e, "integrator": i, "dt": dt, "steps": r[2]["steps"], "time": r[2]["time"],
             "max_abs_rel_error": r[2]["energy"]["max_abs_rel_error"], "wall_seconds": r[2]["wall_seconds"],
             "force_evaluations": r[2]["force_evaluations"], "status": r[2]["status"]}
            for (e, i, dt), r in runs.items()]
    key = (("max_abs_rel_error", "energy error"),)
    pareto_figure(fig / "speed_accuracy.png", rows, {"max_abs_rel_error": [rows[k] for k in pareto_front(rows, "max_abs_rel_error")]},
                  {"max_abs_rel_error": crossover(rows, "max_abs_rel_error")}, keys=key,
                  title="Energy error against cost: every run of this validation")
    figures = [
        ("Fig. 4 analogue: |E(t)-E(0)|/E(0) for RK4 at six timesteps, with the exact prediction", "fig4_rk4_energy_error.png"),
        ("Velocity Verlet on both engines: bounded, second-order energy error", "verlet_energy_error.png"),
        ("Slopes: RK4 fifth order, Verlet second order", "slopes.png"),
        (f"Step-for-step difference of reference Verlet and LAMMPS fix nve at dt = {dt_s:g}", "step_for_step.png"),
        ("Speed against accuracy: energy error against force evaluations, Pareto front dashed", "speed_accuracy.png"),
    ]
    e001 = runs[("reference", "rk4", dts[0])][2]["energy"]
    notes.append(f"Run length t = {time:g} for every dt (a whole number of steps for each of the six Fig. 4 "
                 "timesteps); thermo every step; initial state: mode "
                 f"{p['mode']}, amplitude {p['amplitude']:g}, at rest.")
    notes.append(f"Hoover writes that dt = 0.01 reproduces the dynamics to double-precision accuracy. Measured here at "
                 f"dt = {dts[0]:g} and t = {time:g}: relative energy error {e001['final_rel_error']:.3g} (the exact RK4 "
                 "prediction is within rounding of it). The paper does not state the time span of Fig. 4; the error "
                 "grows linearly in t, so a shorter span gives a proportionally smaller error.")
    notes.append("The LAMMPS engine integrates with fix nve (velocity Verlet) only; RK4 runs on the reference engine.")
    cx = crossover(rows, "max_abs_rel_error")
    extra = {"advice": advice(rows, "max_abs_rel_error", "energy error") + (
        [f"RK4 needs fewer force evaluations than Verlet for energy errors below {cx['error']:.2g} "
         f"(about {cx['force_evaluations']:.0f} evaluations over t = {time:g})"] if cx else []),
             "slopes": {k: (v[0] if v else None) for k, v in slopes.items()},
             "step_for_step": {k: rec[k] for k in ("max_position_difference", "max_velocity_difference",
                                                   "max_energy_difference", "n_frames_compared")}}
    return checks, figures, notes, extra
