"""How homogeneous a 2D fluid's smooth-particle fields are, against a fully mixed state of the same N and h.

Hoover's Fig. 6 (section III) shows the density and kinetic-energy fields of
the free expansion becoming homogeneous "to the level of particle noise" after
a few sound-traversal times.  Even a perfectly mixed state has noisy fields:
each grid value averages only the ~rho pi h^2 particles within h.  So the
measure here is a ratio: the relative variance var(f)/mean(f)^2 of the field f
on a grid, over the same quantity for *fully mixed* states of the same
particles -- positions drawn uniformly over the box, and the frame's own
velocities dealt out at random, so that nothing is left of any spatial
structure or of any correlation between where a particle is and how fast it
moves.  A ratio near 1 (or below: a repulsive fluid's density fluctuates less
than an ideal gas's) is particle noise; a ratio well above 1 is structure.
The mixed states' own spread gives the ratio's noise.
"""

from __future__ import annotations

import numpy as np

from .fields import grid_fields

FIELDS = ("rho", "ke")


def relative_variance(f: np.ndarray) -> float:
    """var(f) / mean(f)^2 over the grid (nan where the field is not finite everywhere or its mean is zero)."""
    f = np.asarray(f, dtype=float)
    mean = float(np.mean(f))
    if not np.all(np.isfinite(f)) or mean == 0.0:
        return float("nan")
    return float(np.var(f) / (mean * mean))


def field_homogeneity(x, v, masses, lo, hi, h: float, grid: int = 64, realisations: int = 8,
                      seed: int = 0) -> dict:
    """Relative field variances of a frame (x, v: (N, 2), periodic box [lo, hi)) against fully mixed states.

    Returns, per field ("rho", "ke"): ``value`` (the frame's relative variance on a ``grid`` x ``grid`` grid,
    Lucy smoothing of range h), ``mixed_mean`` and ``mixed_std`` (over ``realisations`` mixed states),
    ``ratio`` = value / mixed_mean and ``ratio_sigma`` = mixed_std / mixed_mean (the noise of a ratio of 1).
    A field that is undefined somewhere on the grid (no particle within h of a grid point: the kinetic energy
    per unit mass there) gives nan values."""
    if realisations < 2:
        raise ValueError("at least two mixed realisations are needed for their spread")
    x, v = np.asarray(x, float)[:, :2], np.asarray(v, float)[:, :2]
    lo, hi = np.asarray(lo, float)[:2], np.asarray(hi, float)[:2]
    frame = grid_fields(x, v, masses, lo, hi, grid, h)
    rng = np.random.default_rng(seed)
    mixed = {k: [] for k in FIELDS}
    m = np.broadcast_to(np.asarray(masses, float), (len(x),))
    for _ in range(realisations):
        order = rng.permutation(len(x))  # masses travel with their velocities
        xm = lo + rng.uniform(size=x.shape) * (hi - lo)
        g = grid_fields(xm, v[order], m[order], lo, hi, grid, h)
        for k in FIELDS:
            mixed[k].append(relative_variance(g[k]))
    out = {}
    for k in FIELDS:
        val, mm = relative_variance(frame[k]), np.asarray(mixed[k])
        mean, std = float(np.mean(mm)), float(np.std(mm, ddof=1))
        out[k] = {"value": val, "mixed_mean": mean, "mixed_std": std, "ratio": val / mean, "ratio_sigma": std / mean}
    return out
