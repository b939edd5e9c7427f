"""Interpenetration of two labelled sets of particles (Fig. 8: first and third quadrants against the rest).

On a grid of square cells about h wide, each cell holds mass M_c of which a
fraction f_c carries label 2.  The measure is the mass-weighted mixing entropy

    I = sum_c M_c H(f_c) / sum_c M_c / ln 2,   H(f) = -f ln f - (1 - f) ln(1 - f),

0 when every cell holds one label and 1 when every cell holds both equally.
It starts above 0 only through cells on the quadrant boundaries.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError, ReadError
from ..rundir import read_summary, verify_recorded
from ..trajio import iter_frames
from .frames import cells_about, run_masses


def interpenetration(x: np.ndarray, labels: np.ndarray, lo, hi, h: float, masses=None) -> float:
    x = np.asarray(x, float)
    if not np.all(np.isfinite(x)):
        raise ReadError("the positions hold non-finite values (a run that ended unstable): no interpenetration "
                        "to report")
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    m = np.ones(len(x)) if masses is None else np.asarray(masses, float)
    cells = np.array(cells_about(lo, hi, h))
    idx = np.floor((np.mod(x - lo, hi - lo)) / (hi - lo) * cells).astype(int)
    idx = np.minimum(idx, cells - 1)
    flat = idx[:, 0] * cells[1] + idx[:, 1]
    total = np.bincount(flat, m, cells.prod())
    two = np.bincount(flat, m * (np.asarray(labels) == 2), cells.prod())
    occ = total > 0
    f = two[occ] / total[occ]
    with np.errstate(divide="ignore", invalid="ignore"):
        hmix = -(np.where(f > 0, f * np.log(f), 0.0) + np.where(f < 1, (1 - f) * np.log(1 - f), 0.0))
    return float(np.sum(total[occ] * hmix) / np.sum(total[occ]) / np.log(2.0))


def _require_two_labels(run_dir, types) -> None:
    """InputError unless the particles carry both labels (types 1 and 2): with one, every cell holds one label
    and I = 0 throughout, a measure of nothing."""
    present = set(np.unique(types).tolist())
    if not {1, 2} <= present:
        raise InputError(f"{run_dir}: interpenetration needs particles of two labels (types 1 and 2); this run "
                         f"has type{'s' if len(present) > 1 else ''} {', '.join(map(str, sorted(present)))} only")


def interpenetration_series(run_dir, h: float) -> dict:
    """I(t) over the frames of a run (float64 reader, one frame in memory), with the types from the dump
    and the masses of the run's summary (``masses_by_type``; 1 for a run directory without that record)."""
    run_dir = Path(run_dir)
    dt = float(read_summary(run_dir)["dt"])
    verify_recorded(run_dir, ("traj.dump",))
    t, values, last, masses = [], [], None, None
    for fr in iter_frames(run_dir / "traj.dump"):
        if last is None:
            _require_two_labels(run_dir, fr.types)
        if masses is None or masses.size != fr.types.size:
            masses = run_masses(run_dir, fr.types)
        t.append(fr.step * dt)
        values.append(interpenetration(fr.x[:, :2], fr.types, fr.lo[:2], fr.hi[:2], h, masses))
        last = fr
    if last is None:
        raise ReadError(f"trajectory {str(run_dir / 'traj.dump')!r} holds no frame")
    return {"time": np.array(t), "interpenetration": np.array(values), "last_frame": last}
