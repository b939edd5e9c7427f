"""``twoview penetration``: the Fig. 11 analogue of penetration runs, side by side, from one command.

Given run directories of the penetration scene (e.g. one per engine), it measures each
(twoview.analysis.penetration: the ball's velocity and depth, the plate's deflection and plastic zone at
t = 4, 12, 20), compares the ball's histories of every pair, and draws fig11.png (the plate coloured by
plastic strain, one column per run) and history.png.  Given none, it first runs the scene on both engines
(into OUT/reference and OUT/lammps) and then does the same.
"""

from __future__ import annotations

from pathlib import Path

from ..analysis.penetration import compare_histories, run_measures
from ..errors import InputError
from ..plotting_penetration import fig11_figure, history_figure
from ..rundir import read_summary, staged, write_json
from .run import run_scene

TIMES = (4.0, 12.0, 20.0)


def _label(summary: dict, used: set) -> str:
    label = summary["engine"]
    if label in used:
        label = f"{label}, s = {summary['parameters']['spacing']:g}"
    k = 2
    base = label
    while label in used:
        label, k = f"{base} ({k})", k + 1
    used.add(label)
    return label


def penetration_workflow(run_dirs, out_dir, times=TIMES) -> dict:
    """Measures, pairwise comparisons and figures of penetration runs into ``out_dir`` (penetration.json,
    fig11.png, history.png)."""
    runs, used = {}, set()
    for d in run_dirs:
        d = Path(d)
        summary = read_summary(d)
        if "ball_radius" not in (summary.get("parameters") or {}):
            raise InputError(f"{d} is not a run of the penetration scene (its parameters have no ball_radius)")
        if summary.get("status") != "ok":
            raise InputError(f"{d} ended {summary.get('status')!r}, not ok: {summary.get('message', '')}")
        runs[_label(summary, used)] = (d, summary)
    if not runs:
        raise InputError("give at least one run directory")
    measures = {label: run_measures(d, times) for label, (d, _) in runs.items()}
    labels = list(runs)
    pairs = [{"a": a, "b": b, **compare_histories(runs[a][0], runs[b][0])}
             for i, a in enumerate(labels) for b in labels[i + 1:]]
    with staged(out_dir) as stage:
        fig11_figure({k: v[0] for k, v in runs.items()}, stage / "fig11.png", times=times)
        history_figure({k: v[0] for k, v in runs.items()}, stage / "history.png")
        record = {"runs": {k: {"dir": str(d), "engine": s["engine"], "wall_seconds": s.get("wall_seconds"),
                               "spacing": s["parameters"]["spacing"], "measures": measures[k]}
                           for k, (d, s) in runs.items()},
                  "comparisons": pairs, "figures": ["fig11.png", "history.png"]}
        write_json(stage / "penetration.json", record)
    return record


def run_and_draw(scene, out_dir, progress: bool = True, times=TIMES) -> dict:
    """Run ``scene`` (a resolved penetration scene) on both engines into OUT/reference and OUT/lammps, then
    :func:`penetration_workflow` into OUT/figures."""
    out = Path(out_dir)
    if out.exists() and any(out.iterdir()):
        raise InputError(f"{out} exists and is not empty: give a new folder")
    dirs = []
    for engine in ("reference", "lammps"):
        summary = run_scene(scene, out / engine, engine, progress=progress)
        if summary["status"] != "ok":
            raise InputError(f"the {engine} run ended {summary['status']}: {summary.get('message', '')} "
                             f"(kept in {out / engine})")
        dirs.append(out / engine)
    return penetration_workflow(dirs, out / "figures", times)
