"""Measurements behind ``twoview validate spam-free-expansion`` and ``twoview validate sph-gas``."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..analysis.fields import grid_fields
from ..analysis.mixing import interpenetration_series
from ..compare import compare_runs
from ..engines import run_scene
from ..plotting import comparison_figure, fig8_figure
from ..scene.loader import load_scene
from ..trajio import iter_frames
from ..verdicts import Check


def _run(stage, spec, sets, tag, engine="reference", dump_every=None, **over):
    scene = load_scene(spec, sets, over)
    if dump_every:
        scene = dataclasses.replace(scene, outputs=dataclasses.replace(scene.outputs, dump_every=dump_every))
    return scene, stage / "runs" / tag, run_scene(scene, stage / "runs" / tag, engine, progress=False)


def _grid_mass(run_dir, h) -> float:
    """max over the first and last frames of |integral of rho on the grid - total mass| / total mass."""
    frames = list(iter_frames(run_dir / "traj.dump"))
    worst = 0.0
    for fr in (frames[0], frames[-1]):
        lo, hi = fr.lo[:2], fr.hi[:2]
        g = int(np.ceil((hi[0] - lo[0]) / (h / 3.0)))
        f = grid_fields(fr.x[:, :2], fr.v[:, :2], np.ones(len(fr.ids)), lo, hi, g, h)
        mass = f["rho"].sum() * np.prod((hi - lo) / g)
        worst = max(worst, abs(mass - len(fr.ids)) / len(fr.ids))
    return worst


def run_checks_spam(stage, spec, sets, case, progress):
    cfg = case["checks"]
    sets = [*case.get("set", []), *sets]
    k = int(case["isomorphism_steps"])
    _, iso_spam, _ = _run(stage, spec, [*sets, "start=md", "xsph=0"], "isomorphism-spam", steps=k, dump_every=k // 10)
    _, iso_md, _ = _run(stage, "free-expansion", [s for s in sets if s.split("=")[0] in ("n", "h", "rho0", "seed",
                        "energy_per_particle")], "isomorphism-md", steps=k, dump_every=k // 10, integrator="rk4")
    rec, ser = compare_runs(iso_spam, iso_md, same_scene=False)
    checks = [Check(f"isomorphism_position_difference[SPAM P = rho^2/2 vs Lucy MD, {k} RK4 steps]",
                    rec["max_position_difference"], cfg["isomorphism"]["expected"], cfg["isomorphism"]["tolerance"],
                    cfg["isomorphism"]["source"])]
    plain = _run(stage, spec, [*sets, "xsph=0"], "conventional")
    trick = _run(stage, spec, [*sets, f"xsph={case['xsph']}"], "monaghan")
    h = plain[0].parameters["h"]
    for name, (scene, run_dir, s) in (("conventional", plain), ("monaghan", trick)):
        checks.append(Check(f"mass_on_grid[{name}]", _grid_mass(run_dir, h), 0.0, cfg["mass"]["tolerance"],
                            cfg["mass"]["source"]))
        checks.append(Check(f"momentum_change[{name}]", s["observables"]["momentum_change"], 0.0,
                            cfg["momentum"]["tolerance"], cfg["momentum"]["source"]))
        checks.append(Check(f"energy_max_abs_rel_error[{name}]", s["energy"]["max_abs_rel_error"], 0.0,
                            cfg["energy"]["tolerance"], cfg["energy"]["source"]))
    series = {"conventional: conventional (reference)": interpenetration_series(plain[1], h),
              f"monaghan: Monaghan's trick {case['xsph']:g} (reference)": interpenetration_series(trick[1], h)}
    i_plain, i_trick = (float(v["interpenetration"][-1]) for v in series.values())
    checks.append(Check("interpenetration_ratio[Monaghan's trick / conventional, final]", i_trick / i_plain, 0.0,
                        cfg["interpenetration"]["tolerance"], cfg["interpenetration"]["source"],
                        note=f"final interpenetration {i_trick:.3f} with the trick, {i_plain:.3f} without"))
    fig = stage / "figures"
    fig8_figure(fig / "fig8.png", series)
    comparison_figure(fig / "isomorphism.png", ser, ("SPAM, P = rho^2/2", "Lucy MD"))
    figures = [("Fig. 8 analogue: final positions by label, conventional and with Monaghan's trick, and the "
                "interpenetration against time", "fig8.png"),
               ("The isomorphism of IV.B: SPAM against MD, frame by frame", "isomorphism.png")]
    notes = [f"n = {plain[0].particles.n}, dt = {plain[0].run.dt:g}, t = {plain[0].run.time:g}; initial state at rest "
             "(a quiescent continuum), e = rho/2.",
             f"Energy error (max |dE|/E): conventional {plain[2]['energy']['max_abs_rel_error']:.3g}, with "
             f"Monaghan's trick {trick[2]['energy']['max_abs_rel_error']:.3g}: the trick moves particles with a "
             "smoothed velocity that the energy equation does not see, so it conserves energy only to the "
             "integrator's error in these measurements, as the conventional form does.",
             "LAMMPS cannot run this scene (no XSPH; P = rho^2/2 and Lucy summation density are not in its SPH "
             "package); its MD isomorph is the free-expansion scene."]
    extra = {"interpenetration_final": {"conventional": i_plain, "monaghan": i_trick},
             "isomorphism": rec["max_position_difference"]}
    return checks, figures, notes, extra


def run_checks_gas(stage, spec, sets, case, progress):
    cfg = case["checks"]
    sets = [*case.get("set", []), *sets]
    ref = _run(stage, spec, sets, "reference", dump_every=25)
    lmp = _run(stage, spec, sets, "lammps", engine="lammps", dump_every=25)
    scene = ref[0]
    rec, ser = compare_runs(ref[1], lmp[1])
    worst = {"rho": 0.0, "e": 0.0}
    for fa, fb in zip(iter_frames(ref[1] / "traj.dump"), iter_frames(lmp[1] / "traj.dump")):
        for key in worst:
            worst[key] = max(worst[key], float(np.max(np.abs(fa.columns[key] - fb.columns[key]))))
    c = cfg["step_for_step"]
    checks = [Check(f"step_for_step_{name}[{scene.run.steps} steps]", value, c["expected"], c["tolerance"],
                    c["source"]) for name, value in (("position", rec["max_position_difference"]),
                                                     ("velocity", rec["max_velocity_difference"]),
                                                     ("density", worst["rho"]), ("internal_energy", worst["e"]))]
    half = _run(stage, spec, sets, "lammps-half-dt", engine="lammps", dt=scene.run.dt / 2, dump_every=10**9)
    c = cfg["energy_order"]
    order = float(np.log2(lmp[2]["energy"]["max_abs_rel_error"] / half[2]["energy"]["max_abs_rel_error"]))
    checks.append(Check("energy_order[lammps fix sph, dt/2 and dt]", order, c["expected"], c["tolerance"], c["source"]))
    c = cfg["momentum"]
    for name, r in (("reference", ref), ("lammps", lmp)):
        checks.append(Check(f"momentum_change[{name}]", r[2]["observables"]["momentum_change"], 0.0, c["tolerance"],
                            c["source"]))
    fig = stage / "figures"
    comparison_figure(fig / "step_for_step.png", ser, ("reference SPAM (fix sph scheme)", "LAMMPS SPH"))
    figures = [("Reference SPAM against LAMMPS's SPH package, frame by frame", "step_for_step.png")]
    notes = [f"n = {scene.particles.n}, h = {scene.parameters['h']:g}, alpha = {scene.parameters['viscosity']:g}, "
             f"D = {scene.parameters['conductivity']:g}, dt = {scene.run.dt:g}, {scene.run.steps} steps.",
             f"Energy error (max |dE|/E): reference {ref[2]['energy']['max_abs_rel_error']:.3g}, LAMMPS "
             f"{lmp[2]['energy']['max_abs_rel_error']:.3g}; at dt/2 {half[2]['energy']['max_abs_rel_error']:.3g}.",
             f"Wall time: reference {ref[2]['wall_seconds']:.2f} s, LAMMPS {lmp[2]['wall_seconds']:.2f} s."]
    extra = {"step_for_step": {"position": rec["max_position_difference"], "velocity": rec["max_velocity_difference"],
                               **worst}}
    return checks, figures, notes, extra
