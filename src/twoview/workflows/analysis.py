"""Analysis workflows for a finished run (Hoover 2007, section III, Figs. 6 and 7).

Each reads a run directory (``traj.dump`` streamed through MDAnalysis,
``thermo.csv``, ``summary.json``, ``scene.toml``) and writes a NEW output
directory through :func:`twoview.rundir.staged` (refused if it already holds
files; nothing is left under its name if the analysis fails):

* :func:`fields_workflow` - smooth-particle fields on a grid at chosen times:
  ``fields.npz``, ``fields.json``, ``fields_t<time>.png``, ``fig6.png``;
* :func:`entropy_workflow` - the three entropy estimators against time:
  ``entropy.json``, ``entropy.png``;
* :func:`partition_workflow` - K/N and Phi/N: ``partition.json``, ``partition.png``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..analysis.entropy import entropy_series
from ..analysis.fields import fields_at_times
from ..analysis.partition import energy_partition
from ..errors import InputError
from ..plotting_fields import entropy_figure, field_panels_figure, fig6_figure, partition_figure
from ..resources import check_memory
from ..rundir import read_summary, staged, write_json

FIELD_KEYS = ("rho", "vx", "vy", "ke", "temperature")


def run_h(run_dir, given: float | None = None) -> float:
    """The smoothing range: ``given``, else the run's scene parameter h (summary.json), else 3."""
    if given is not None:
        return float(given)
    try:
        return float(read_summary(run_dir)["parameters"]["h"])
    except (KeyError, TypeError, ValueError):
        return 3.0


def fields_workflow(run_dir, out_dir, grid: int = 64, times=None, h: float = 3.0) -> dict:
    """Grid fields (:func:`twoview.analysis.fields.grid_fields`) at the frames nearest ``times``.

    Writes ``fields.npz`` (``times``, ``xg``, ``yg`` and stacked (n_times, G, G)
    ``rho``, ``vx``, ``vy``, ``ke``, ``temperature``), ``fields.json``, one
    ``fields_t<time>.png`` per time and the Fig. 6 style ``fig6.png``.
    Returns the fields.json record.
    """
    run_dir = Path(run_dir)
    n_times = 5 if times is None else len(times)
    # six (G, G) float64 fields per time, the five pair sums and the figures' copies: ~ 200 bytes a point
    check_memory(f"--grid {grid}", 200.0 * grid * grid * max(n_times, 1))
    with staged(out_dir) as stage:
        summary = read_summary(run_dir)
        f = fields_at_times(run_dir, grid, times, h)
        picked, cache, lo, hi = f["frames"], f["fields"], f["lo"], f["hi"]
        used = dict(zip(picked, f["times"]))
        unique = sorted(set(picked))
        t_used = f["times"]
        first = cache[picked[0]]
        stacks = {k: np.stack([cache[i][k] for i in picked]) for k in FIELD_KEYS}
        np.savez_compressed(stage / "fields.npz", times=t_used, xg=first["xg"], yg=first["yg"], **stacks)

        area = float(np.prod(hi - lo))
        cell = area / float(grid) ** 2
        n, masses = f["n"], f["masses"]
        per_frame = []
        for i in picked:
            g = cache[i]
            kin = np.where(g["rho"] > 0, g["rho"] * g["ke"], 0.0)  # kinetic-energy density
            per_frame.append({
                "frame": i, "time": float(used[i]),
                "mean_density_grid": float(np.mean(g["rho"])),
                "mean_density": float(np.sum(masses)) / area,
                "ke_per_particle_grid": float(np.sum(kin)) * cell / n,
                "ke_per_particle": f["kinetic_energy"][i] / n,
            })
        record = {
            "run_dir": str(run_dir), "grid": int(grid), "h": float(h),
            "box": {"lo": lo.tolist(), "hi": hi.tolist()}, "n_particles": n,
            "times_requested": None if times is None else [float(t) for t in np.atleast_1d(times)],
            "times_used": t_used.tolist(), "frames": picked, "frames_in_trajectory": f["frames_in_trajectory"],
            "per_frame": per_frame,
            "fields": {"rho": "sum_i m_i w", "vx, vy": "rho v / rho", "ke": "kinetic energy per unit mass",
                       "temperature": "weighted velocity fluctuation, k = 1, 2 degrees of freedom"},
        }
        write_json(stage / "fields.json", record)
        title = str(summary.get("scene", ""))
        for i in unique:
            field_panels_figure(stage / f"fields_t{used[i]:.6g}.png", first["xg"], first["yg"], cache[i],
                                used[i], title=title)
        fig6_figure(stage / "fig6.png", first["xg"], first["yg"], stacks["rho"], stacks["ke"], t_used)
    return record


def entropy_workflow(run_dir, out_dir, h: float = 3.0, every: int = 1, volume_ratio: float = 4.0) -> dict:
    """Entropy per particle against time (:func:`twoview.analysis.entropy.entropy_series`), Fig. 7 style.

    Writes ``entropy.json`` (the series, S(t) - S(0) per estimator, and the
    ideal-gas reference ``ln(volume_ratio)``, ln 4 for Hoover's expansion)
    and ``entropy.png``.  Returns the entropy.json record.
    """
    if not volume_ratio > 0:
        raise InputError(f"volume_ratio must be positive; got {volume_ratio}")
    run_dir = Path(run_dir)
    with staged(out_dir) as stage:
        s = entropy_series(run_dir, h, every=every)
        keys = ("particle", "cell", "total_ke")
        delta = {k: s[k] - s[k][0] for k in keys}
        record = {
            "run_dir": str(run_dir), "h": float(h), "every": int(every),
            "time": s["time"], "frame": s["frame"], "isolated_particles": s["isolated"],
            "mean_temperature": s["mean_temperature"],
            "entropy": {k: s[k] for k in keys},
            "delta": delta,
            "final_delta": {k: float(delta[k][-1]) for k in keys},
            "ideal_gas_reference": {"delta_s": math.log(volume_ratio), "volume_ratio": float(volume_ratio),
                                    "meaning": "ln(V_final / V_initial): the thermodynamic entropy increase "
                                               "of the volume change alone (k = 1). The estimators use the "
                                               "kinetic temperature, so they also change by about "
                                               "ln(T_final / T_initial) of mean_temperature"},
            "estimators": {"particle": "mean_i ln(T_i / rho_i), smooth-particle fluctuation (particles "
                                       "with no neighbour within h left out: isolated_particles)",
                           "cell": "sum_c N_c ln(T_c / rho_c) / sum_c N_c, cells about h wide",
                           "total_ke": "mean_i ln(<m v^2>_i / 2 / rho_i): flow counted as heat"},
        }
        write_json(stage / "entropy.json", record)
        entropy_figure(stage / "entropy.png", s["time"], delta, reference=math.log(volume_ratio))
    return record


def partition_workflow(run_dir, out_dir, tail: float = 0.25) -> dict:
    """K/N and Phi/N against time with their plateau and the mean-field values: ``partition.json``, ``partition.png``."""
    run_dir = Path(run_dir)
    with staged(out_dir) as stage:
        part = energy_partition(run_dir, tail=tail)
        write_json(stage / "partition.json", dict(part, run_dir=str(run_dir)))
        partition_figure(stage / "partition.png", part, title=str(read_summary(run_dir).get("scene", "")))
    return part
