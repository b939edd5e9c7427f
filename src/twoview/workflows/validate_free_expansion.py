"""Measurements behind ``twoview validate free-expansion`` (cases in validation/free-expansion.toml).

Runs (all from the same initial state, same ids): reference RK4, reference
Verlet, LAMMPS Verlet with the exact (lepton) and the tabulated potential at
the scene's dt, LAMMPS Verlet at dt/2 (order), and short runs dumped every
step for the step-for-step comparison.  Fields, entropy and the energy
partition are computed from the run directories alone.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..analysis.entropy import entropy_series
from ..analysis.lyapunov import growth_rate
from ..analysis.partition import energy_partition
from ..compare import compare_runs
from ..engines import run_scene
from ..physics.lucy_fluid import mean_field_partition, rpa_partition
from ..plotting import (comparison_figure, divergence_figure, entropy_compare_figure, pareto_figure,
                        partition_compare_figure)
from ..scene.loader import load_scene
from ..verdicts import Check
from .analysis import fields_workflow
from .timestep_study import advice, pareto_front


def _run(stage, spec, sets, tag, engine, integrator, extra_sets=(), dt=None, steps=None, dump_every=None,
         progress=True):
    scene = load_scene(spec, [*sets, *extra_sets], {"integrator": integrator, "dt": dt, "steps": steps})
    if dump_every is not None:
        scene = dataclasses.replace(scene, outputs=dataclasses.replace(scene.outputs, dump_every=dump_every))
    summary = run_scene(scene, stage / "runs" / tag, engine, progress=progress)
    return scene, stage / "runs" / tag, summary


def run_checks(stage, spec, sets, case, progress):
    cfg = case["checks"]
    sets = [f"dump_every={case['dump_every']}", *sets]
    scene = load_scene(spec, sets)
    p, dt, n = scene.parameters, scene.run.dt, scene.particles.n
    runs = {
        "reference-rk4": _run(stage, spec, sets, "reference-rk4", "reference", "rk4", progress=progress),
        "reference-verlet": _run(stage, spec, sets, "reference-verlet", "reference", "verlet", progress=progress),
        "lammps-exact": _run(stage, spec, sets, "lammps-exact", "lammps", "verlet", ["potential=exact"],
                             progress=progress),
        "lammps-table": _run(stage, spec, sets, "lammps-table", "lammps", "verlet", ["potential=table"],
                             progress=progress),
        "lammps-exact-half-dt": _run(stage, spec, sets, "lammps-exact-half-dt", "lammps", "verlet",
                                     ["potential=exact"], dt=dt / 2, progress=progress),
    }
    k = int(case["step_for_step_steps"])
    short = {name: _run(stage, spec, sets, f"short-{name}", eng, "verlet", [f"potential={rep}"], steps=k,
                        dump_every=1, progress=False)
             for name, eng, rep in (("reference", "reference", "exact"), ("lammps-exact", "lammps", "exact"),
                                    ("lammps-table", "lammps", "table"))}
    checks: list[Check] = []
    summ = {name: r[2] for name, r in runs.items()}

    c = cfg["initial_energy"]
    for name in ("reference-rk4", "lammps-exact", "lammps-table"):
        checks.append(Check(f"initial_energy_per_particle[{name}]", summ[name]["energy"]["initial"] / n,
                            c["expected"], c["tolerance"], c["source"]))

    c = cfg["verlet_order"]
    e1, e2 = summ["lammps-exact-half-dt"]["energy"]["max_abs_rel_error"], summ["lammps-exact"]["energy"]["max_abs_rel_error"]
    checks.append(Check("verlet_energy_order[lammps, dt/2 and dt]", float(np.log2(e2 / e1)), c["expected"],
                        c["tolerance"], c["source"]))
    c = cfg["rk4_vs_verlet"]
    ratio = summ["reference-rk4"]["energy"]["max_abs_rel_error"] / summ["reference-verlet"]["energy"]["max_abs_rel_error"]
    checks.append(Check(f"rk4_over_verlet_energy_error[dt={dt:g}]", ratio, c["expected"], c["tolerance"],
                        c["source"]))

    # Energy partition at the plateau against the RPA; mean field reported beside it.
    rho_final = p["rho0"] / 4.0
    rpa = rpa_partition(rho_final, p["energy_per_particle"], p["h"])
    mf = mean_field_partition(rho_final, p["energy_per_particle"])
    parts = {name: energy_partition(r[1]) for name, r in runs.items() if name != "lammps-exact-half-dt"}
    c = cfg["plateau"]
    for name, part in parts.items():
        for key in ("ke_per_particle", "pe_per_particle"):
            pl = part["plateau"][key]
            checks.append(Check(f"plateau_{key}[{name}]", pl["mean"], rpa[key], c["rpa_allowance"] + 3 * pl["std"],
                                c["source"], note=f"mean field: {mf[key]:g}; plateau std {pl['std']:.3g} over "
                                                  f"t = {part['plateau']['window'][0]:g}..{part['plateau']['window'][1]:g}"))

    # Step for step at the start, then Lyapunov growth over the whole run.
    c = cfg["step_for_step"]
    rec_s, ser_s = compare_runs(short["reference"][1], short["lammps-exact"][1])
    checks.append(Check(f"step_for_step_position_difference[{k} steps, exact]", rec_s["max_position_difference"],
                        c["expected"], c["tolerance"], c["source"]))
    rec_t, ser_t = compare_runs(short["reference"][1], short["lammps-table"][1])
    rec_long, ser_long = compare_runs(runs["reference-verlet"][1], runs["lammps-exact"][1])
    rec_tab, ser_tab = compare_runs(runs["reference-verlet"][1], runs["lammps-table"][1])
    fit = growth_rate(ser_long["frame_time"], ser_long["position_difference"], lo=1e-12)
    fit_tab = growth_rate(ser_tab["frame_time"], ser_tab["position_difference"], lo=1e-12)
    c = cfg["lyapunov"]
    checks.append(Check("lyapunov_fit_r2[reference vs lammps, exact]", fit["r2"] if fit else None, c["expected"],
                        c["tolerance"], c["source"],
                        note=(f"growth rate {fit['rate']:.4g} per unit time over t = {fit['window'][0]:g}.."
                              f"{fit['window'][1]:g}" if fit else "no growth window found")))

    # Ensemble agreement between engines and integrators.
    c = cfg["ensemble_energy"]
    a, b = parts["reference-rk4"]["plateau"], parts["lammps-exact"]["plateau"]
    for key in ("ke_per_particle", "pe_per_particle"):
        tol = c["sigmas"] * float(np.hypot(a[key]["std"], b[key]["std"]))
        checks.append(Check(f"ensemble_{key}[reference-rk4 vs lammps-exact]", abs(a[key]["mean"] - b[key]["mean"]),
                            c["expected"], tol, c["source"]))
    ent = {name: entropy_series(runs[name][1], p["h"]) for name in ("reference-rk4", "lammps-exact")}
    c = cfg["ensemble_entropy"]
    ea, eb = ent["reference-rk4"], ent["lammps-exact"]
    common = min(len(ea["time"]), len(eb["time"]))
    tail = slice(int(0.75 * common), common)
    diff = np.abs(ea["particle"][:common] - eb["particle"][:common])
    tol = c["sigmas"] * float(np.hypot(np.std(ea["particle"][tail]), np.std(eb["particle"][tail])))
    checks.append(Check("ensemble_particle_entropy[reference-rk4 vs lammps-exact]", float(diff.max()),
                        c["expected"], tol, c["source"], note=f"{common} frames"))

    # Figures.
    fig = stage / "figures"
    partition_compare_figure(fig / "partition.png", parts, rpa, mf)
    entropy_compare_figure(fig / "entropy.png", ent)
    divergence_figure(fig / "divergence.png",
                      {"exact potential": (ser_long["frame_time"], ser_long["position_difference"]),
                       f"{p['table_points']}-point {p['table_style']} table": (ser_tab["frame_time"],
                                                                             ser_tab["position_difference"])},
                      fit, title="reference Verlet against LAMMPS fix nve: max |dx| against time")
    comparison_figure(fig / "step_for_step.png", ser_s, ("reference/verlet", f"lammps/verlet exact, first {k} steps"))
    fields = fields_workflow(runs["lammps-exact"][1], stage / "fields-lammps-exact", h=p["h"])
    (fig / "fig6.png").write_bytes((stage / "fields-lammps-exact" / "fig6.png").read_bytes())
    rows = [{"engine": r[2]["engine"], "integrator": r[2]["integrator"] + (" (table)" if "table" in name else ""),
             "dt": r[2]["dt"], "steps": r[2]["steps"], "time": r[2]["time"],
             "max_abs_rel_error": r[2]["energy"]["max_abs_rel_error"], "wall_seconds": r[2]["wall_seconds"],
             "force_evaluations": r[2]["force_evaluations"], "status": r[2]["status"]} for name, r in runs.items()]
    pareto_figure(fig / "speed_accuracy.png", rows,
                  {"max_abs_rel_error": [rows[i] for i in pareto_front(rows, "max_abs_rel_error")]}, {},
                  keys=(("max_abs_rel_error", "energy error"),), title="Energy error against cost: the runs of "
                                                                      "this validation")
    figures = [
        ("Energy partition K/N and Phi/N against time, all runs; dashed: RPA, dotted: mean field", "partition.png"),
        ("Entropy S/N - S(0)/N against time (Fig. 7 analogue): particle-based, cell-based, total-KE variant",
         "entropy.png"),
        ("Fig. 6 analogue (LAMMPS, exact potential): black above, white below the average density (top) and "
         "kinetic energy (bottom), over two sound-traversal times", "fig6.png"),
        ("Growth of the reference/LAMMPS difference: exact potential and table (Lyapunov instability)", "divergence.png"),
        (f"Step for step over the first {k} steps, exact potential", "step_for_step.png"),
        ("Speed against accuracy: energy error against force evaluations", "speed_accuracy.png"),
    ]
    tab = summ["lammps-table"].get("potential", {}).get("force_error")
    tab0 = tab[0] if isinstance(tab, list) else {}
    notes = [
        f"n = {n}, dt = {dt:g}, t = {scene.run.time:g} (two sound-traversal times, {scene.run.steps} steps).",
        f"Compensating kinetic energy K/N at t = 0: {summ['reference-rk4']['observables']['compensating_ke_per_particle']:.6g} "
        f"(the lattice's Phi/N is {summ['reference-rk4']['observables']['initial_pe_per_particle']:.6g}: surface and "
        "the missing self term w(0) both lower it below the mean-field 2).",
        f"Plateau K/N (reference RK4): {parts['reference-rk4']['plateau']['ke_per_particle']['mean']:.5g}; "
        f"RPA {rpa['ke_per_particle']:.5g}; the paper's mean-field 3/2.",
        f"Lyapunov growth rate of the reference/LAMMPS difference: {fit['rate']:.4g} per unit time (R^2 "
        f"{fit['r2']:.3f})" + (f"; with the table: {fit_tab['rate']:.4g}" if fit_tab else "") + "." if fit else
        "No exponential growth window was found.",
        f"Tabulation ({p['table_points']}-point {p['table_style']} {p['table_spacing']} table): max |dF|/rms|F| "
        f"= {tab0.get('force_max_rel_error', float('nan')):.3g} at step {tab0.get('step')}; after {k} steps the "
        f"table run differs from the reference by {rec_t['max_position_difference']:.3g} against "
        f"{rec_s['max_position_difference']:.3g} for the exact potential: the difference is tabulation error.",
        f"Energy error (max |dE|/E): reference RK4 {summ['reference-rk4']['energy']['max_abs_rel_error']:.3g}, "
        f"reference Verlet {summ['reference-verlet']['energy']['max_abs_rel_error']:.3g}, LAMMPS Verlet "
        f"{summ['lammps-exact']['energy']['max_abs_rel_error']:.3g} (exact), "
        f"{summ['lammps-table']['energy']['max_abs_rel_error']:.3g} (table).",
        f"Wall time: reference RK4 {summ['reference-rk4']['wall_seconds']:.1f} s, reference Verlet "
        f"{summ['reference-verlet']['wall_seconds']:.1f} s, LAMMPS exact {summ['lammps-exact']['wall_seconds']:.1f} s, "
        f"LAMMPS table {summ['lammps-table']['wall_seconds']:.1f} s.",
    ]
    extra = {"advice": advice(rows, "max_abs_rel_error", "energy error") + [
        "RK4's observed order on this fluid is below 4 (Lucy's force has a discontinuous second derivative at "
        "r = h): run `twoview study timestep free-expansion` for the full trade and its RK4/Verlet crossover"],
             "lyapunov": {"exact": fit, "table": fit_tab}, "rpa": rpa, "mean_field": mf,
             "plateau": {name: part["plateau"] for name, part in parts.items()},
             "step_for_step": {"exact": rec_s["max_position_difference"], "table": rec_t["max_position_difference"]},
             "fields": fields.get("times_used") if isinstance(fields, dict) else None}
    return checks, figures, notes, extra
