"""A run directory's frames for analysis: the box of the dump, the particle masses, frames streamed one at a time."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import InputError, ReadError
from ..resources import check_memory
from ..rundir import read_summary, verify_recorded
from ..trajio import check_whole_lines, frame_steps, iter_frames, open_universe


def run_masses(run_dir: str | Path, types: np.ndarray, masses=None) -> np.ndarray:
    """Particle masses (n,) in id order for the particle ``types`` (n,) of a trajectory.

    ``masses`` if given (scalar or (n,)); else the run's summary.json ``masses_by_type``; else 1 (a run
    directory without that record, e.g. one written by hand)."""
    types = np.asarray(types, np.int64)
    n = types.size
    if masses is None:
        by_type = read_summary(run_dir).get("masses_by_type")
        if by_type:
            try:
                masses = np.array([float(by_type[str(int(t))]) for t in types])
            except (KeyError, TypeError, ValueError):
                raise ReadError(f"{Path(run_dir) / 'summary.json'}: masses_by_type {by_type!r} does not cover "
                                f"the types of the trajectory") from None
        else:
            masses = 1.0
    try:
        return np.broadcast_to(np.asarray(masses, float), (n,)).copy()
    except ValueError:
        raise InputError(f"{np.size(masses)} masses given for a trajectory of {n} particles") from None


def dump_geometry(path: Path) -> dict:
    """Box of the first frame, read in float64 from the dump header: lo, hi (3,), periodic (3,)."""
    path = Path(path)
    verify_recorded(path.parent, (path.name,))  # the dump of a run directory, as its summary.json records it
    frames = iter_frames(path)
    try:
        first = next(frames, None)
    finally:
        frames.close()
    if first is None:
        raise ReadError(f"trajectory {str(path)!r} holds no frame")
    summary = path.parent / "summary.json"
    dim = read_summary(path.parent).get("dimension") if summary.is_file() else None
    if dim is not None and dim != 2:
        raise InputError(f"{path.parent}: field analysis is two-dimensional (fields, entropy), but this is a "
                         f"{dim}D run")
    if not (first.periodic[0] and first.periodic[1]):
        raise InputError(f"{path}: field analysis needs a box periodic in x and y")
    z = first.columns.get("z")
    if z is not None and z.size and np.ptp(z) > 0:
        raise InputError(f"{path}: field analysis is two-dimensional, but particles have different z")
    return {"lo": first.lo, "hi": first.hi, "periodic": first.periodic, "n": first.ids.size, "types": first.types}


def cells_about(lo, hi, h: float, what: str = "h") -> tuple[int, int]:
    """Cells per side about ``h`` wide on the box [lo, hi) (the integer nearest L/h, at least 1), per axis of
    the first two; InputError when ``h`` is not a positive finite number or the cells would not fit in memory
    (a tiny h: the count is bounded before it is made an integer)."""
    if not (isinstance(h, (int, float)) and math.isfinite(h) and h > 0):
        raise InputError(f"{what} = {h!r} must be a positive finite number")
    box = np.asarray(hi, float)[:2] - np.asarray(lo, float)[:2]
    per_side = np.maximum(1.0, np.round(box / h))
    check_memory(f"{what} = {h:g} ({per_side[0]:.3g} x {per_side[1]:.3g} cells about h wide)",
                 64.0 * float(np.prod(per_side)))  # a few float64 arrays per cell
    return int(per_side[0]), int(per_side[1])


def stream_frames(run_dir: str | Path, frames=None, every: int = 1):
    """Yield (frame index, time, x (N, 2), v (N, 2)) float64, id order, read one at a time by MDAnalysis.

    ``frames``: frame indices to read (default all, ``every``-th).  Positions
    come back from MDAnalysis as float32 in a box shifted to start at 0; the
    dump's lower bounds are added back (float32 resolution, ~1e-5 at |x| ~ 100).
    """
    run_dir = Path(run_dir)
    dt = float(read_summary(run_dir)["dt"])
    verify_recorded(run_dir, ("traj.dump",))
    path = run_dir / "traj.dump"
    geo = dump_geometry(path)
    frame_steps(path)  # a frame cut off (a killed run) is refused here, before MDAnalysis reads past it
    check_whole_lines(path)  # and a last number cut short, which MDAnalysis would read as another
    u = open_universe(path, dt)
    order = np.argsort(u.atoms.ids, kind="stable")
    lo = geo["lo"][:2]
    every = int(every)
    if every < 1:
        raise InputError(f"every must be a positive integer; got {every}")
    trajectory = u.trajectory[::every] if frames is None else u.trajectory[list(frames)]
    for ts in trajectory:
        if not ts.has_velocities:
            raise ReadError(f"{path}: frame {ts.frame} has no velocities (vx vy vz columns)")
        x = ts.positions[order, :2].astype(np.float64) + lo
        v = ts.velocities[order, :2].astype(np.float64)
        yield ts.frame, float(ts.time), x, v


def frame_times(run_dir: str | Path) -> np.ndarray:
    """Time (step * dt) of every frame of the run's traj.dump, from the frame headers alone."""
    run_dir = Path(run_dir)
    dt = float(read_summary(run_dir)["dt"])
    verify_recorded(run_dir, ("traj.dump",))
    return frame_steps(run_dir / "traj.dump").astype(float) * dt


def pick_frames(times_all: np.ndarray, times=None) -> list[int]:
    """Nearest frame to each requested time; default 5 frames evenly spread over the trajectory."""
    if times_all.size == 0:
        raise ReadError("the trajectory holds no frame")
    if times is None:
        k = min(5, times_all.size)
        return [int(i) for i in np.round(np.linspace(0, times_all.size - 1, k)).astype(int)]
    req = np.atleast_1d(np.asarray(times, dtype=float))
    if req.size == 0 or not np.all(np.isfinite(req)):
        raise InputError("times must be a non-empty list of finite numbers")
    return [int(np.argmin(np.abs(times_all - t))) for t in req]


def snapshots(run_dir, dt: float, times) -> list:
    """(time, positions (N, 2)) of the frames nearest each of ``times``."""
    frames = {}
    verify_recorded(run_dir, ("traj.dump",))
    for fr in iter_frames(Path(run_dir) / "traj.dump"):
        t = fr.step * dt
        for want in times:
            if want not in frames or abs(t - want) < abs(frames[want][0] - want):
                frames[want] = (t, fr.x[:, :2].copy())
    return [frames[t] for t in times]
