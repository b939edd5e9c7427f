"""Table study: tabulated potentials against the exact expression, error and cost.

For every table setting (points, linear|spline, r|rsq spacing; bond tables are
uniform in r) LAMMPS evaluates the forces on real configurations -- the
scene's initial one ("lattice") and a disordered copy (Gaussian displacements
of ``displacement`` times the mean interparticle spacing, which makes close
pairs) -- and they are compared with the exact forces of the physics layer.
The cost is LAMMPS's seconds per fix nve step from the disordered state.  The
recommendation is the cheapest setting whose largest force error (max |dF| /
rms |F| over both configurations) meets the tolerance.
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np

from ..engines.lammps.deck import write_deck
from ..engines.lammps.execute import lammps_session
from ..engines.lammps.tabulation import pair_force_error, set_positions
from ..errors import InputError
from ..plotting import table_study_figure
from ..rundir import staged, write_json
from ..scenes import load_scene


def _variant(scene, representation, points=10, style="linear", spacing="rsq"):
    """The scene with its LAMMPS representation replaced (pairs and bonds alike; bond tables are uniform in r)."""
    return dataclasses.replace(scene, lammps=dataclasses.replace(scene.lammps, potential=representation,
                                                                 table_points=points, table_style=style,
                                                                 table_spacing=spacing))


def _measure(scene, configs: dict, cost_steps: int) -> dict:
    deck = write_deck(scene)
    with tempfile.TemporaryDirectory() as tmp:
        deck.write(Path(tmp))
        with lammps_session(Path(tmp)) as lmp:
            lmp.commands_list(deck.bare_setup())
            per = {}
            for name, x in configs.items():
                x3 = np.zeros((len(x), 3))
                x3[:, : x.shape[1]] = x
                set_positions(lmp, x3)
                lmp.command("run 0 post no")
                per[name] = pair_force_error(lmp, dataclasses.replace(
                    scene, particles=dataclasses.replace(scene.particles, positions=x)), 0)
            lmp.command("run 0 post no")
            t0 = time.perf_counter()
            lmp.command(f"run {cost_steps} pre no post no")
            cost = (time.perf_counter() - t0) / cost_steps
    return {"per_configuration": per, "seconds_per_step": cost,
            "force_max_rel_error": max(p["force_max_rel_error"] for p in per.values()),
            "force_rms_rel_error": max(p["force_rms_rel_error"] for p in per.values()),
            "energy_rel_error": max(abs(p["energy_rel_error"] or 0.0) for p in per.values())}


def run_table_study(spec: str, sets, out_dir, points=(100, 1000, 10000, 100000), styles=("linear", "spline"),
                    spacings=("r", "rsq"), tolerance: float = 1e-6, displacement: float = 0.3, cost_steps: int = 20,
                    seed: int = 0, progress: bool = True) -> dict:
    base = load_scene(spec, sets, {"integrator": "verlet"})
    kinds = {o.kind for o in base.interactions}
    if not kinds & {"pair", "harmonic_bonds"}:
        raise InputError(f"scene {base.name} has no pair potential or bond to tabulate")
    if min(points) < 10:
        raise InputError("--points must be at least 10")
    bonds_only = "pair" not in kinds
    if bonds_only:
        spacings = ("r",)  # LAMMPS bond tables are uniform in r
    x0 = base.particles.positions
    spacing = float(np.prod(base.box.lengths) / base.particles.n) ** (1.0 / base.dimension)
    rng = np.random.default_rng(seed)
    configs = {"lattice": x0, "disordered": x0 + rng.normal(scale=displacement * spacing, size=x0.shape)}
    exact = _measure(_variant(base, "exact"), configs, cost_steps)
    rows = []
    with staged(out_dir) as stage:
        for spc in spacings:
            for style in styles:
                for npts in sorted(points):
                    m = _measure(_variant(base, "table", npts, style, spc), configs, cost_steps)
                    rows.append({"points": npts, "style": style, "spacing": spc, **m})
                    if progress:
                        print(f"table {npts:7d} {style:6s} {spc:3s}: max |dF|/rms|F| {m['force_max_rel_error']:.3e}, "
                              f"{m['seconds_per_step'] * 1e3:.3g} ms/step", flush=True)
        ok = [r for r in rows if r["force_max_rel_error"] <= tolerance]
        best = None
        if ok:  # cheapest, with costs within 10% of the cheapest counted as equal (timing noise): then fewest points
            fastest = min(r["seconds_per_step"] for r in ok)
            best = min((r for r in ok if r["seconds_per_step"] <= 1.1 * fastest), key=lambda r: r["points"])
        if best:
            advice = (f"for a force error below {tolerance:g} (max |dF| / rms |F|), use a {best['points']}-point "
                      f"{best['style']} table ({best['spacing']} spacing): measured {best['force_max_rel_error']:.3g}, "
                      f"{best['seconds_per_step'] * 1e3:.3g} ms per step against {exact['seconds_per_step'] * 1e3:.3g} "
                      "ms for the exact expression")
        else:
            worst_best = min(rows, key=lambda r: r["force_max_rel_error"])
            advice = (f"no table tried meets {tolerance:g}: the best, {worst_best['points']}-point {worst_best['style']} "
                      f"({worst_best['spacing']}), reaches {worst_best['force_max_rel_error']:.3g}; use the exact "
                      f"expression ({exact['force_max_rel_error']:.2g}, {exact['seconds_per_step'] * 1e3:.3g} ms per step)")
        study = {"study": "table", "scene": base.name, "tolerance": tolerance,
                 "error_measure": "max over particles of |F_lammps - F_exact| / rms |F_exact|, worst configuration",
                 "configurations": {"lattice": "the scene's initial positions",
                                    "disordered": f"Gaussian displacements of {displacement:g} x the mean spacing "
                                                  f"{spacing:.4g} (seed {seed})"},
                 "exact": exact, "rows": rows, "recommended": best, "advice": advice}
        write_json(stage / "study.json", study)
        table_study_figure(stage / "table.png", rows, exact, tolerance, title=f"{base.name}: tabulation error and cost")
    return study
