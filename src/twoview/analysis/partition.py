"""Kinetic/potential energy partition of the free expansion (Hoover 2007, section III).

The Lucy fluid's mean-field equation of state (``Phi/N = rho/2``, ``PV = E``)
predicts for the fourfold free expansion ``rho: 4 -> 1`` at ``E/N = 2``:
``K/N: 0 -> 3/2`` and ``Phi/N: 2 -> 1/2``.  :func:`energy_partition` reads
the run's thermo.csv and reports the measured plateau of K/N and Phi/N over
the last part of the run beside those mean-field values (a comparison, not
a truth: the mean-field estimate neglects pair correlations).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ReadError
from ..rundir import read_summary, read_thermo, verify_recorded
from .series import PLATEAU_TAIL, plateau, plateau_window

# The expanded (final) state at the top level; the compressed start under "initial".
MEAN_FIELD = {
    "ke_per_particle": 1.5, "pe_per_particle": 0.5, "e_per_particle": 2.0, "rho": 1.0,
    "initial": {"rho": 4.0, "ke_per_particle": 0.0, "pe_per_particle": 2.0, "e_per_particle": 2.0},
    "source": "Hoover 2007, section III: mean-field Lucy fluid (Phi/N = rho/2), rho 4 -> 1 at E/N = 2",
}


def energy_partition(run_dir: str | Path, tail: float = PLATEAU_TAIL) -> dict:
    """K/N and Phi/N against time, and their plateau over the last ``tail`` of the run.

    Returns ``time``, ``ke_per_particle``, ``pe_per_particle``,
    ``e_per_particle`` (n_rows,) arrays; ``n_particles``; ``plateau`` =
    ``{ke_per_particle: {mean, std}, pe_per_particle: {mean, std},
    e_per_particle: {mean, std}, window: [t0, t1], rows}`` over rows with
    ``time >= t_first + (1 - tail) (t_last - t_first)``; ``mean_field``
    (:data:`MEAN_FIELD`) for comparison.
    """
    summary = read_summary(run_dir)
    verify_recorded(run_dir, ("thermo.csv",))
    thermo = read_thermo(run_dir)
    try:
        n = int(summary["n_particles"])
    except (KeyError, TypeError, ValueError):
        raise ReadError(f"{Path(run_dir) / 'summary.json'} lacks a valid n_particles") from None
    if n < 1:
        raise ReadError(f"{Path(run_dir) / 'summary.json'}: n_particles = {n}")
    return partition_from_thermo(thermo, n, tail)


def partition_from_thermo(thermo: dict, n: int, tail: float = PLATEAU_TAIL) -> dict:
    """:func:`energy_partition` of thermo columns for ``n`` particles."""
    t = thermo["time"]
    if t.size == 0:
        raise ReadError("thermo.csv has no rows")
    ke, pe = thermo["ke"] / n, thermo["pe"] / n
    bad = ~(np.isfinite(ke) & np.isfinite(pe))
    if bad.any():
        raise ReadError(f"thermo.csv holds non-finite energies from step {int(thermo['step'][bad][0])} on (a run that "
                        "ended unstable): there is no partition to report")
    win = plateau_window(t, tail)  # checks the tail first
    series = {"ke_per_particle": ke, "pe_per_particle": pe, "e_per_particle": ke + pe}
    pl = {k: plateau(t, v, tail) for k, v in series.items()}
    return {
        "time": t, **series, "n_particles": n, "tail": float(tail),
        "plateau": {**{k: {"mean": v["mean"], "std": v["std"]} for k, v in pl.items()},
                    "window": [float(t[win][0]), float(t[-1])], "rows": int(win.sum())},
        "mean_field": MEAN_FIELD,
    }
