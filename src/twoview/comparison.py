"""Compare two runs of one scene: trajectories (float64) and energies, frame by frame.

Positions are compared by minimum image, since LAMMPS folds atoms into the box
only when it rebuilds neighbour lists.  Frames are matched by time (step * dt),
so runs with different timesteps are compared where their outputs coincide.
Both trajectories are streamed, one frame each in memory.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import InputError, ReadError
from .plotting import comparison_figure
from .rundir import read_summary, read_thermo, require_keys, staged, verify_recorded, write_json
from .space import minimum_image
from .trajio import VECTOR_COLUMNS, iter_frames

PRECISION_NOTE = ("trajectories read by twoview's float64 dump reader: MDAnalysis returns float32 positions "
                  "(error ~4e-6 at |x| ~ 64), too coarse for step-for-step comparison")


def _key(step: int, dt: float) -> int:
    """Integer time key: time in units of 1e-9, robust to float rounding of step * dt."""
    return int(round(step * dt * 1e9))


def frame_differences(path_a: Path, dt_a: float, path_b: Path, dt_b: float):
    """Yield (time, max |dx|, max |dv|, {column: max |d column|}) over frames present in both trajectories.

    The columns are the per-particle columns both dumps carry beyond id, type, x, v (e.g. rho, e)."""
    fb_iter = iter_frames(path_b)
    fb = next(fb_iter, None)
    for fa in iter_frames(path_a):
        ka = _key(fa.step, dt_a)
        while fb is not None and _key(fb.step, dt_b) < ka:
            fb = next(fb_iter, None)
        if fb is None:
            return
        if _key(fb.step, dt_b) != ka:
            continue
        if not np.array_equal(fa.ids, fb.ids):
            raise InputError("the two trajectories hold different particle ids")
        d = minimum_image(fa.x - fb.x, fa.hi - fa.lo, fa.periodic)
        dx = float(np.max(np.linalg.norm(d, axis=1))) if len(d) else 0.0
        dv = float(np.max(np.linalg.norm(fa.v - fb.v, axis=1))) if len(d) else 0.0
        extra = sorted((set(fa.columns) & set(fb.columns)) - set(VECTOR_COLUMNS))
        cols = {k: float(np.max(np.abs(fa.columns[k] - fb.columns[k]))) if len(d) else 0.0 for k in extra}
        yield fa.step * dt_a, dx, dv, cols


def compare_runs(dir_a, dir_b, same_scene: bool = True) -> tuple[dict, dict]:
    """Return (comparison record, series) for two run directories of the same scene (or, with
    ``same_scene=False``, of two scenes with the same particles, e.g. SPAM against its MD isomorph)."""
    dir_a, dir_b = Path(dir_a), Path(dir_b)
    keys = ("scene", "n_particles", "engine", "integrator", "steps", "status", "energy")
    sa, sb = (require_keys(read_summary(d), keys, d) for d in (dir_a, dir_b))
    for d in (dir_a, dir_b):
        verify_recorded(d)
    for d, s in ((dir_a, sa), (dir_b, sb)):
        if not isinstance(s["energy"], dict) or not isinstance(s["energy"].get("scale", 1.0), (int, float, type(None))):
            raise ReadError(f"{d / 'summary.json'}: energy is not an energy record")
    if (same_scene and sa["scene"] != sb["scene"]) or sa["n_particles"] != sb["n_particles"]:
        raise InputError(f"the runs are of different scenes: {sa['scene']} ({sa['n_particles']} particles) "
                         f"and {sb['scene']} ({sb['n_particles']} particles)")
    ta, tb = read_thermo(dir_a), read_thermo(dir_b)
    for d, t in ((dir_a, ta), (dir_b, tb)):
        if len(t["step"]) == 0:
            raise ReadError(f"{d / 'thermo.csv'} holds no rows")
    ka = np.array([_key(s, sa["dt"]) for s in ta["step"]])
    kb = np.array([_key(s, sb["dt"]) for s in tb["step"]])
    common, ia, ib = np.intersect1d(ka, kb, return_indices=True)
    de = np.abs(ta["etotal"][ia] - tb["etotal"][ib])
    scale = abs(sa["energy"]["scale"] or 1.0)
    rows = list(frame_differences(dir_a / "traj.dump", sa["dt"], dir_b / "traj.dump", sb["dt"]))
    t, dx, dv = (np.array([r[k] for r in rows]) for k in range(3))
    columns = {k: max(r[3][k] for r in rows) for k in rows[0][3]} if rows else {}
    series = {"frame_time": t, "position_difference": dx, "velocity_difference": dv,
              "thermo_time": ta["time"][ia], "energy_difference": de}
    record = {
        "scene": sa["scene"],
        "runs": {name: {"path": str(d), "engine": s["engine"], "integrator": s["integrator"], "dt": s["dt"],
                        "steps": s["steps"], "status": s["status"]}
                 for name, d, s in (("a", dir_a, sa), ("b", dir_b, sb))},
        "max_position_difference": float(dx.max()) if dx.size else None,
        "max_velocity_difference": float(dv.max()) if dv.size else None,
        "max_energy_difference": float(de.max()) if de.size else None,
        "max_energy_rel_difference": float(de.max() / scale) if de.size else None,
        "max_column_difference": columns,
        "n_frames_compared": int(len(rows)),
        "n_thermo_rows_compared": int(len(common)),
        "precision": PRECISION_NOTE,
        "series": {"time": t.tolist(), "position_difference": dx.tolist(), "velocity_difference": dv.tolist()},
    }
    if not rows:
        raise InputError("the two runs have no trajectory frame at a common time")
    if not (np.all(np.isfinite(dx)) and np.all(np.isfinite(dv)) and np.all(np.isfinite(de))):
        bad = [name for name, s in (("a", sa), ("b", sb)) if s["status"] != "ok"]
        raise InputError("the runs hold non-finite positions, velocities or energies"
                         + (f" (run {' and '.join(bad)} ended {'/'.join({sa['status'], sb['status']} - {'ok'})})"
                            if bad else "") + ": there is no difference to report")
    return record, series


def compare_to_dir(dir_a, dir_b, out_dir) -> dict:
    record, series = compare_runs(dir_a, dir_b)
    with staged(out_dir) as stage:
        write_json(stage / "comparison.json", record)
        ra, rb = record["runs"]["a"], record["runs"]["b"]
        comparison_figure(stage / "comparison.png", series,
                          (f"{ra['engine']}/{ra['integrator']} dt={ra['dt']:g}",
                           f"{rb['engine']}/{rb['integrator']} dt={rb['dt']:g}"))
    return record
