"""The decay of a sinusoidal profile of a per-particle column in a run's trajectory: amplitudes and their rate.

The amplitude of a frame is the least-squares projection of the column q (N,)
(e.g. the internal energy e) onto s_i = sin(k x_i) over the particles,
a = sum (q_i - mean q) s_i / sum s_i^2, so that q = mean + a sin(k x) is recovered exactly
and a uniform offset drops out.  The decay rate is minus the least-squares
slope of ln a against time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ReadError
from ..rundir import verify_recorded
from ..trajio import iter_frames


def sine_amplitude(x: np.ndarray, q: np.ndarray, k: float) -> float:
    """The amplitude of sin(k x) in q: positions along the wave ``x`` (N,), values ``q`` (N,)."""
    s = np.sin(k * x)
    return float(np.dot(q - q.mean(), s) / np.dot(s, s))


def sine_amplitudes(run_dir, k: float, column: str = "e", axis: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(steps (F,), amplitudes (F,)) of every frame of the run's traj.dump, the wave along ``axis``."""
    verify_recorded(run_dir, ("traj.dump",))
    path = Path(run_dir) / "traj.dump"
    steps, amps = [], []
    for fr in iter_frames(path):
        if column not in fr.columns:
            raise ReadError(f"{path}: frame at step {fr.step} has no {column} column")
        steps.append(fr.step)
        amps.append(sine_amplitude(fr.x[:, axis], fr.columns[column], k))
    return np.asarray(steps, np.int64), np.asarray(amps, float)


def decay_rate(t: np.ndarray, a: np.ndarray) -> float | None:
    """-(least-squares slope of ln a against t), or None with fewer than two points or a non-positive amplitude."""
    t, a = np.asarray(t, float), np.asarray(a, float)
    if t.size < 2 or not np.all(a > 0) or not np.all(np.isfinite(a)):
        return None
    slope = np.polyfit(t - t.mean(), np.log(a), 1)[0]
    return float(-slope)
