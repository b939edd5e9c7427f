"""Entropy of the free expansion (Hoover 2007, section III, Fig. 7) from local ideal-gas thermodynamics.

With k = 1 the ideal-gas entropy per particle is ``S/N = ln(V T)`` up to a
constant, ``V = 1/rho`` the volume per particle and ``T`` the local thermal
energy (the velocity fluctuation about the local mean flow).  Three
estimators, each returning S/N for one frame (only differences in time carry
meaning):

* :func:`particle_entropy` - mean over particles of ``ln(T_i / rho_i)``,
  smooth-particle averages at the particles (Fig. 7, lower curve);
  particles with no neighbour within ``h`` (a lone particle ahead of the
  expansion front has T_i = 0 by construction) are left out, as cells with
  fewer than 2 particles are left out of the cell estimator;
* :func:`cell_entropy` - ``sum_c N_c ln(T_c / rho_c) / sum_c N_c`` over
  square cells about ``h`` wide (Fig. 7, dots);
* :func:`total_ke_entropy` - as the particle estimator but with the total
  kinetic energy ``<m v^2>/2`` in place of ``T``: the flow energy is counted
  as heat, so it rises during the adiabatic expansion (Fig. 7, upper curves);
  the same particles as the particle estimator.

All three are biased by the finite number of particles sampled per average
(about ``-1.5 / N_eff`` for a Maxwellian, with N_eff ~ rho / int w^2 for the
smooth-particle ones and the cell count for the cell one), so an ideal
fourfold expansion at fixed h changes them by slightly less than ln 4.
Note that T here is the kinetic (velocity-fluctuation) temperature only.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from .fields import cell_fields, particle_fields
from .frames import cells_about, dump_geometry, frame_times, run_masses, stream_frames


def _particle_estimates(f: dict) -> dict:
    """Both particle estimators from :func:`particle_fields` output, over particles with a neighbour."""
    keep = f["neighbours"] >= 2
    if not keep.any():
        return {"particle": float("nan"), "total_ke": float("nan"), "isolated": int(keep.size),
                "mean_temperature": float("nan")}
    with np.errstate(divide="ignore", invalid="ignore"):
        return {"particle": float(np.mean(np.log(f["temperature"][keep] / f["rho"][keep]))),
                "total_ke": float(np.mean(np.log(f["temperature_total"][keep] / f["rho"][keep]))),
                "isolated": int(keep.size - keep.sum()),
                "mean_temperature": float(np.mean(f["temperature"][keep]))}


def particle_entropy(x, v, masses, lo, hi, h: float) -> float:
    """Mean over particles (with a neighbour within h) of ``ln(T_i / rho_i)``; x, v (N, 2), periodic box [lo, hi)."""
    return _particle_estimates(particle_fields(x, v, masses, lo, hi, h))["particle"]


def total_ke_entropy(x, v, masses, lo, hi, h: float) -> float:
    """Mean over particles (with a neighbour) of ``ln(T_total,i / rho_i)``, ``T_total = <m v^2>/2`` (flow kept)."""
    return _particle_estimates(particle_fields(x, v, masses, lo, hi, h))["total_ke"]


def cells_per_side(lo, hi, h: float) -> tuple[int, int]:
    """The integer number of cells per side closest to L/h (at least 1), per axis (InputError for an h whose
    cells would not fit in memory)."""
    return cells_about(lo, hi, h)


def cell_entropy(x, v, masses, lo, hi, h: float, cells=None) -> float:
    """``sum_c N_c ln(T_c / rho_c) / sum_c N_c`` over cells with at least 2 particles.

    ``cells``: cells per side (int or pair); default :func:`cells_per_side`
    (cells about ``h`` wide).  Cells with fewer than 2 particles have no
    temperature and are left out of both sums.
    """
    c = cells_per_side(lo, hi, h) if cells is None else cells
    f = cell_fields(x, v, masses, lo, hi, c)
    ok = np.isfinite(f["temperature"])
    n = f["count"][ok]
    if n.sum() == 0:
        return float("nan")
    with np.errstate(divide="ignore", invalid="ignore"):
        return float(np.sum(n * np.log(f["temperature"][ok] / f["rho"][ok])) / n.sum())


def frame_entropies(x, v, masses, lo, hi, h: float) -> dict:
    """All three estimators for one frame (the particle sums computed once), and ``isolated``:
    the number of particles without a neighbour, left out of the particle estimators."""
    out = _particle_estimates(particle_fields(x, v, masses, lo, hi, h))
    out["cell"] = cell_entropy(x, v, masses, lo, hi, h)
    return out


def entropy_series(run_dir: str | Path, h: float, every: int = 1, masses=None) -> dict:
    """S/N of the three estimators at every ``every``-th frame of ``run_dir/traj.dump``.

    Frames are streamed through MDAnalysis (memory: one frame).  ``masses``:
    (N,) in id order or a scalar; None reads them from the run's scene.toml,
    or takes unit masses if the run has none.  Returns (n_frames,) arrays
    ``time``, ``particle``, ``cell``, ``total_ke``, ``frame``, ``isolated``
    (particles left out of the particle estimators) and ``mean_temperature``
    (mean T_i over the particles kept).
    """
    run_dir = Path(run_dir)
    geo = dump_geometry(run_dir / "traj.dump")
    m = run_masses(run_dir, geo["types"], masses)
    lo, hi = geo["lo"][:2], geo["hi"][:2]
    n_frames = frame_times(run_dir).size
    if isinstance(every, int) and every >= 1 and -(-n_frames // every) < 2:
        raise InputError(f"every = {every} leaves 1 of the run's {n_frames} frames: an entropy change needs two "
                         f"(every at most {max(n_frames - 1, 1)})" if n_frames > 1 else
                         f"{run_dir} holds one frame: an entropy change needs two")
    keys = ("particle", "cell", "total_ke", "isolated", "mean_temperature")
    out = {k: [] for k in ("frame", "time", *keys)}
    for frame, time, x, v in stream_frames(run_dir, every=every):
        s = frame_entropies(x, v, m, lo, hi, h)
        _require_finite(s, time, h, x.shape[0])
        out["frame"].append(frame)
        out["time"].append(time)
        for k in keys:
            out[k].append(s[k])
    return {k: np.asarray(val, dtype=np.int64 if k in ("frame", "isolated") else float) for k, val in out.items()}


def _require_finite(s: dict, time: float, h: float, n: int) -> None:
    """InputError naming the first estimator that is not a finite number in a frame: ln(T / rho) needs
    particles with neighbours within h and thermal motion (a run at rest, a line of particles or an h below the
    particle spacing has neither)."""
    for k in ("particle", "cell", "total_ke"):
        if not np.isfinite(s[k]):
            why = (f"no particle has a neighbour within h = {h:g}" if s["isolated"] == n else
                   "the velocities have no thermal spread about their local mean (T = 0 gives ln 0)")
            raise InputError(f"the {k} entropy estimator is {s[k]} at t = {time:g}: {why}; the entropy "
                             "analysis does not apply to this run")


def lucy_square_integral(h: float) -> float:
    """int w^2 dA of Lucy's 2D weight, exactly: (5/(pi h^2))^2 2 pi h^2 int_0^1 (1+3s)^2 (1-s)^6 s ds.

    The polynomial integral is 11/210 (expand and integrate term by term), so int w^2 = 55/(21 pi h^2)."""
    return 55.0 / (21.0 * np.pi * h * h)


def expected_entropy_increase(t0: float, tf: float, rho0: float, rhof: float, h: float) -> dict:
    """The particle estimator's S_f/N - S_0/N between two uniform states (rho0, T0) -> (rhof, Tf), in parts.

    * ``ideal``: ln(rho0 / rhof), the ideal gas's free-expansion increase at fixed T (ln 4 for a fourfold
      expansion);
    * ``heating``: ln(Tf / T0), the temperature change (the Lucy fluid turns potential into kinetic energy as it
      expands, so T rises);
    * ``self_term``: the estimator's densities include w(0) (rho_i = sum_j m w_ij, j = i too), so it sees
      rho + w(0) and ln(rho/rho) becomes ln((rho0 + w0)/(rhof + w0)): this part is that minus ``ideal``;
    * ``sampling``: T_i is a fluctuation about a mean over N_eff = rho / int w^2 neighbours, biased by
      -1.5 / N_eff for a 2D Maxwellian (ln(1 - 1/N) from the mean, -1/(2N) from averaging a log of
      chi-square with 2N degrees of freedom), so the change is -1.5 int w^2 (1/rhof - 1/rho0);
    * ``total``: their sum.

    Uniform, uncorrelated fluids with unit masses: pair correlations and free surfaces are left out."""
    w0 = 5.0 / (np.pi * h * h)
    ideal = float(np.log(rho0 / rhof))
    parts = {"ideal": ideal, "heating": float(np.log(tf / t0)),
             "self_term": float(np.log((rho0 + w0) / (rhof + w0))) - ideal,
             "sampling": float(-1.5 * lucy_square_integral(h) * (1.0 / rhof - 1.0 / rho0))}
    parts["total"] = float(sum(parts.values()))
    return parts
