"""``twoview column`` for spam-column runs: the measures of twoview.analysis.spam_column for one run or several
sizes side by side, the Fig. 10 analogue and the hydrostatic figure."""

from __future__ import annotations

from pathlib import Path

from ..analysis.spam_column import check_column, convergence, run_measures
from ..errors import InputError
from ..rundir import read_summary, staged, verify_recorded, write_json
from ..scenes import load_scene
from ..scenes.spam_column import column_figures


def public(m: dict) -> dict:
    """The JSON-able part of one run's measures."""
    h = {k: v for k, v in m["hydrostatics"].items() if k != "curve"}
    return {"hydrostatics": h, "stage_times": m["stage_times"], "tensile_fraction": m["tensile_fraction"],
            "clumped_fraction": m["clumped_fraction"],
            "strings": m["strings"]}


def spam_column_workflow(run_dirs, out_dir) -> dict:
    """``twoview column`` for spam-column runs: one or several sizes (their n must differ)."""
    measures = {}
    for d in run_dirs:
        d = Path(d)
        summary = read_summary(d)
        verify_recorded(d, ("scene.toml", "thermo.csv", "traj.dump"))
        scene = load_scene(str(d / "scene.toml"))
        check_column(scene, d)
        n = scene.particles.n
        if n in measures:
            raise InputError(f"two runs with n = {n}: give one run per size")
        measures[n] = {**run_measures(scene, d), "scene": scene, "engine": summary["engine"], "dir": str(d)}
    with staged(out_dir) as stage:
        figs = column_figures(measures, stage)
        record = {"runs": {str(n): {"dir": m["dir"], "engine": m["engine"], **public(m)}
                           for n, m in sorted(measures.items())},
                  "convergence": convergence(measures), "figures": [f for _, f in figs]}
        write_json(stage / "column.json", record)
    return record
