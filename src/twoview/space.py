"""Boundaries written once: minimum image, wrapping and image flags on boxes with periodic and open axes.

A box is given by its lower corner ``lo`` (d,), its edge ``lengths`` (d,) and
``periodic`` (d,) flags.  Separation vectors ``d`` are (M, d) arrays (or (M,)
for a single axis); positions ``x`` are (N, d).  Open axes are left alone.
"""

from __future__ import annotations

import numpy as np


def image_shift(d: np.ndarray, lengths, periodic) -> np.ndarray:
    """The periodic translation (same shape as ``d``) to subtract from ``d`` for its nearest image."""
    d = np.asarray(d, float)
    shift = np.zeros_like(d)
    cols = d if d.ndim == 2 else d[:, None]
    out = shift if shift.ndim == 2 else shift[:, None]
    for k, per in enumerate(periodic):
        if per:
            out[:, k] = lengths[k] * np.round(cols[:, k] / lengths[k])
    return shift


def minimum_image(d: np.ndarray, lengths, periodic, out: np.ndarray | None = None) -> np.ndarray:
    """Separation vectors reduced to their nearest periodic image (a new array, or ``out`` in place)."""
    res = np.array(d, float) if out is None else out
    cols = res if res.ndim == 2 else res[:, None]
    for k, per in enumerate(periodic):
        if per:
            cols[:, k] -= lengths[k] * np.round(cols[:, k] / lengths[k])
    return res


def image_counts(x: np.ndarray, lo, lengths, periodic) -> np.ndarray:
    """Integer image flags (N, d): how many box lengths each position lies beyond ``lo`` on periodic axes."""
    x = np.asarray(x, float)
    img = np.zeros(x.shape, dtype=np.int64)
    for k, per in enumerate(periodic):
        if per:
            img[:, k] = np.floor((x[:, k] - lo[k]) / lengths[k]).astype(np.int64)
    return img


def wrap(x: np.ndarray, lo, lengths, periodic) -> np.ndarray:
    """Positions folded into [lo, lo + length) on periodic axes (a new array)."""
    x = np.array(x, float)
    for k, per in enumerate(periodic):
        if per:
            x[:, k] = lo[k] + np.mod(x[:, k] - lo[k], lengths[k])
    return x


def fold(x: np.ndarray, lo, lengths, periodic) -> tuple[np.ndarray, np.ndarray]:
    """(positions folded into the box, image flags) such that x = folded + img * lengths: LAMMPS's data-file form."""
    img = image_counts(x, lo, lengths, periodic)
    return np.asarray(x, float) - img * np.asarray(lengths, float), img
