"""``twoview column RUN_DIR``: the md-column measurements and the Fig. 9 analogue."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis.column import column_series, front_speed
from ..analysis.frames import snapshots
from ..errors import InputError
from ..physics.column import hydrostatic_height, lattice_sound_speed
from ..plotting import fig9_figure
from ..rundir import read_summary, staged, verify_recorded, write_json
from ..scenes import load_scene


def column_workflow(run_dir, out_dir, times=None) -> dict:
    run_dir = Path(run_dir)
    summary = read_summary(run_dir)
    verify_recorded(run_dir, ("scene.toml", "thermo.csv", "traj.dump"))
    scene = load_scene(str(run_dir / "scene.toml"))
    if scene.builder != "md-column":
        raise InputError(f"{run_dir} is a run of {scene.name}, not of an md-column scene")
    s = column_series(scene, run_dir)
    p = scene.parameters
    hydro = hydrostatic_height(p["n"] / p["width"], p["g"]) if p["g"] > 0 else None
    c = lattice_sound_speed()
    t_rel = scene.control("lateral_release").at_step * scene.run.dt
    if times is None:  # the paper's: the collapse interval in quarters
        times = list(np.linspace(t_rel, scene.run.time, 5))
    frames = snapshots(run_dir, scene.run.dt, times)
    front = front_speed(s)
    with staged(out_dir) as stage:
        record = {"run": str(run_dir), "engine": summary["engine"], "equilibrated_height": s["height"],
                  "bulk_density": s["bulk_density"], "hydrostatic_estimate": hydro,
                  "paper_height": "about 80", "lattice_sound_speed": c, "paper_sound_speed": "about 9",
                  "front_speed": front, "front_speed_over_sound_speed": None if front is None else front / c,
                  "profile": {"y": s["profile_y"].tolist(), "rho": s["profile_rho"].tolist()},
                  "collapse": {k: s[k].tolist() for k in ("time", "half_width", "void_count", "void_area",
                                                          "evaporated")}}
        write_json(stage / "column.json", record)
        fig9_figure(stage / "fig9.png", frames, s, hydro)
    return record
