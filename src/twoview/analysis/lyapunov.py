"""Exponential growth of the difference between two chaotic trajectories.

Two runs of a many-body fluid that differ by rounding (or by a tabulation
error) separate as d(t) ~ d0 exp(lambda t) until d reaches the scale of the
interparticle spacing: Lyapunov instability.  The growth rate lambda is fitted
by least squares on ln d against t over the window where d lies between
``lo`` (above the rounding floor) and ``hi`` (well below saturation).
"""

from __future__ import annotations

import numpy as np


def growth_rate(t, d, lo: float = 1e-11, hi: float = 1e-3) -> dict | None:
    """Fit ln d = a + lambda t on lo <= d <= hi.

    Returns {rate, window, points, r2, decades (the span of d over the window, in powers of ten), lo, hi},
    or None if fewer than 3 points lie in the window."""
    t, d = np.asarray(t, float), np.asarray(d, float)
    use = np.isfinite(d) & (d >= lo) & (d <= hi)
    if use.sum() < 3:
        return None
    # The first entry into the window up to the last point below hi: one contiguous growth phase.
    idx = np.flatnonzero(use)
    first = idx[0]
    above = np.flatnonzero(d[first:] > hi)
    last = first + (above[0] if above.size else len(d) - first)
    sel = np.arange(first, last)
    sel = sel[(d[sel] >= lo) & np.isfinite(d[sel])]
    if sel.size < 3:
        return None
    y = np.log(d[sel])
    rate, intercept = np.polyfit(t[sel], y, 1)
    resid = y - (intercept + rate * t[sel])
    r2 = 1.0 - float(np.sum(resid**2) / np.sum((y - y.mean()) ** 2)) if np.ptp(y) > 0 else 0.0
    return {"rate": float(rate), "window": [float(t[sel[0]]), float(t[sel[-1]])], "points": int(sel.size),
            "r2": r2, "decades": float(np.ptp(y) / np.log(10.0)), "lo": lo, "hi": hi}


def doubling_time(rate: float) -> float:
    return float(np.log(2.0) / rate) if rate > 0 else float("inf")
