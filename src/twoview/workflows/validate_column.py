"""Measurements behind ``twoview validate md-column`` (cases in validation/md-column.toml)."""

from __future__ import annotations

import dataclasses

from ..analysis.column import column_series, front_speed
from ..analysis.lyapunov import growth_rate
from ..compare import compare_runs
from ..engines import run_scene
from ..physics.column import hydrostatic_height, lattice_sound_speed
from ..plotting import comparison_figure, fig9_figure
from ..scene.loader import load_scene
from ..trajio import iter_frames
from ..verdicts import Check


def _run(stage, spec, sets, tag, engine, integrator, steps=None, dump_every=None):
    scene = load_scene(spec, sets, {"integrator": integrator, "steps": steps})
    if dump_every:
        scene = dataclasses.replace(scene, outputs=dataclasses.replace(scene.outputs, dump_every=dump_every))
    return scene, stage / "runs" / tag, run_scene(scene, stage / "runs" / tag, engine, progress=False)


def run_checks(stage, spec, sets, case, progress):
    cfg = case["checks"]
    k = int(case["step_for_step_steps"])
    a = _run(stage, spec, sets, "short-reference", "reference", "verlet", steps=k, dump_every=1)
    b = _run(stage, spec, sets, "short-lammps", "lammps", "verlet", steps=k, dump_every=1)
    rec, ser = compare_runs(a[1], b[1])
    checks = [Check(f"step_for_step_position_difference[{k} steps]", rec["max_position_difference"],
                    cfg["step_for_step"]["expected"], cfg["step_for_step"]["tolerance"], cfg["step_for_step"]["source"])]
    # Lyapunov divergence of the same pair over a longer stretch of the equilibration.
    m = int(case["divergence_steps"])
    da = _run(stage, spec, sets, "divergence-reference", "reference", "verlet", steps=m, dump_every=max(1, m // 100))
    db = _run(stage, spec, sets, "divergence-lammps", "lammps", "verlet", steps=m, dump_every=max(1, m // 100))
    _, dser = compare_runs(da[1], db[1])
    fit = growth_rate(dser["frame_time"], dser["position_difference"], lo=1e-12)
    checks.append(Check("lyapunov_fit_r2[reference vs lammps, equilibration]", fit["r2"] if fit else None,
                        cfg["lyapunov"]["expected"], cfg["lyapunov"]["tolerance"], cfg["lyapunov"]["source"],
                        note=(f"growth rate {fit['rate']:.4g} per unit time over t = {fit['window'][0]:g}.."
                              f"{fit['window'][1]:g}" if fit else "no growth window")))
    ref = _run(stage, spec, sets, "reference-rk4", "reference", "rk4")
    lmp = _run(stage, spec, sets, "lammps-verlet", "lammps", "verlet")
    scene = ref[0]
    p = scene.parameters
    sr, sl = column_series(scene, ref[1]), column_series(lmp[0], lmp[1])
    hydro = hydrostatic_height(p["n"] / p["width"], p["g"])
    c = lattice_sound_speed()
    checks.append(Check("equilibrated_height_difference[reference-rk4 vs lammps]", abs(sr["height"] - sl["height"]),
                        0.0, cfg["height_engines"]["tolerance"], cfg["height_engines"]["source"],
                        note=f"reference {sr['height']:g}, LAMMPS {sl['height']:g}"))
    for name, s in (("reference-rk4", sr), ("lammps", sl)):
        checks.append(Check(f"equilibrated_height_vs_hydrostatics[{name}]", s["height"], hydro["height"],
                            cfg["height_hydrostatic"]["relative_tolerance"] * hydro["height"],
                            cfg["height_hydrostatic"]["source"], note="the paper: about 80 for 5000 particles"))
    fr, fl = front_speed(sr), front_speed(sl)
    for name, f in (("reference-rk4", fr), ("lammps", fl)):
        checks.append(Check(f"front_speed_over_sound_speed[{name}]", (f or 0.0) / c, 0.0,
                            cfg["front_subsonic"]["tolerance"], cfg["front_subsonic"]["source"],
                            note=f"front speed {f:.3g}, lattice sound speed {c:.4g}" if f else "no front"))
    checks.append(Check("front_speed_relative_difference[reference-rk4 vs lammps]",
                        abs(fr - fl) / max(abs(fl), 1e-300) if fr and fl else None, 0.0,
                        cfg["front_engines"]["relative_tolerance"], cfg["front_engines"]["source"]))
    fig = stage / "figures"
    t_rel = scene.control("lateral_release").at_step * scene.run.dt
    want = [t_rel + q * (scene.run.time - t_rel) / 4 for q in range(5)]
    snaps = {}
    for frm in iter_frames(lmp[1] / "traj.dump"):
        t = frm.step * scene.run.dt
        for w in want:
            if w not in snaps or abs(t - w) < abs(snaps[w][0] - w):
                snaps[w] = (t, frm.x[:, :2].copy())
    fig9_figure(fig / "fig9.png", [snaps[w] for w in want], sl, hydro)
    comparison_figure(fig / "step_for_step.png", ser, ("reference/verlet", "lammps/verlet"))
    figures = [("Fig. 9 analogue (LAMMPS): the collapse, the profile at the release, front and voids", "fig9.png"),
               (f"Step for step over the first {k} steps of the equilibration", "step_for_step.png")]
    notes = [f"n = {p['n']}, width {p['width']}, g = {p['g']:g}, kT = {p['kT']:g} ({p['control']}), equilibration "
             f"{p['equilibration']:g}, collapse {p['collapse']:g}, dt = {scene.run.dt:g}.",
             f"Equilibrated height: reference {sr['height']:g}, LAMMPS {sl['height']:g}; cold-lattice hydrostatics "
             f"{hydro['height']:.2f} (uncompressed {hydro['uncompressed_height']:.2f}); the paper: about 80 (n = 5000).",
             f"Lattice sound speed {c:.4f} (the paper: about 9); front speed reference {fr:.3g}, LAMMPS {fl:.3g}.",
             f"Voids at the end: reference {int(sr['void_count'][-1])}, LAMMPS {int(sl['void_count'][-1])}; evaporated: "
             f"reference {int(sr['evaporated'][-1])}, LAMMPS {int(sl['evaporated'][-1])}.",
             f"Wall time: reference RK4 {ref[2]['wall_seconds']:.1f} s, LAMMPS {lmp[2]['wall_seconds']:.1f} s."]
    extra = {"lyapunov": fit, "heights": {"reference": sr["height"], "lammps": sl["height"], "hydrostatic": hydro["height"]},
             "front_speed": {"reference": fr, "lammps": fl}, "lattice_sound_speed": c,
             "void_count_final": {"reference": int(sr["void_count"][-1]), "lammps": int(sl["void_count"][-1])},
             "evaporated_final": {"reference": int(sr["evaporated"][-1]), "lammps": int(sl["evaporated"][-1])}}
    return checks, figures, notes, extra
