"""Statistics of time series written once: the plateau of a quantity over the last part of a run."""

from __future__ import annotations

import numpy as np

from ..errors import InputError

PLATEAU_TAIL = 0.25  # the last quarter of the run


def plateau_window(t: np.ndarray, tail: float = PLATEAU_TAIL) -> np.ndarray:
    """Boolean mask (n,) of the rows with ``t >= t_first + (1 - tail)(t_last - t_first)``."""
    tail = float(tail)
    if not 0.0 < tail <= 1.0:
        raise InputError(f"tail must be a fraction in (0, 1]; got {tail:g}")
    t = np.asarray(t, float)
    if t.size == 0:
        raise InputError("a plateau needs at least one row")
    return t >= t[0] + (1.0 - tail) * (t[-1] - t[0])


def plateau(t: np.ndarray, y: np.ndarray, tail: float = PLATEAU_TAIL) -> dict:
    """Mean and standard deviation of ``y`` over the plateau window of ``t``, with the window and row count."""
    win = plateau_window(t, tail)
    y = np.asarray(y, float)[win]
    t = np.asarray(t, float)[win]
    return {"mean": float(np.mean(y)), "std": float(np.std(y)), "window": [float(t[0]), float(t[-1])],
            "rows": int(win.sum())}
