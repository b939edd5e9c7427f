"""Figures for the field, entropy and energy-partition analyses (Hoover 2007, Figs. 6 and 7).

Matplotlib, Agg backend.  Each function takes plain arrays and writes one PNG.
Field arrays are (G, G) indexed ``[ix, iy]`` on grid coordinates ``xg``, ``yg``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .plotting import _plt, save


def _extent(xg, yg):
    dx = (xg[-1] - xg[0]) / max(len(xg) - 1, 1) if len(xg) > 1 else 1.0
    dy = (yg[-1] - yg[0]) / max(len(yg) - 1, 1) if len(yg) > 1 else 1.0
    return [xg[0] - dx / 2, xg[-1] + dx / 2, yg[0] - dy / 2, yg[-1] + dy / 2]


def field_panels_figure(path: Path, xg, yg, fields: dict, time: float, title: str = "") -> None:
    """Filled contours of density, kinetic energy (per unit mass) and temperature at one time."""
    plt = _plt()
    panels = [("rho", "density"), ("ke", "kinetic energy K"), ("temperature", "temperature T")]
    fig, axes = plt.subplots(1, 3, figsize=(13.5, 4.2))
    for ax, (key, label) in zip(axes, panels):
        z = np.asarray(fields[key], float)
        if np.any(np.isfinite(z)):
            zm = np.ma.masked_invalid(z.T)
            cs = ax.contourf(xg, yg, zm, levels=20, cmap="viridis")
            fig.colorbar(cs, ax=ax, shrink=0.85)
        ax.set_aspect("equal")
        ax.set_xlim(_extent(xg, yg)[:2])
        ax.set_ylim(_extent(xg, yg)[2:])
        ax.set_title(label, fontsize=10)
        ax.set_xlabel("x")
        ax.set_ylabel("y")
    fig.suptitle(f"{title}  t = {time:.6g}".strip(), fontsize=10)
    save(fig, path)


def above_average(z) -> np.ndarray:
    """1 where the field is above its spatial average (NaN counted as below), else 0."""
    z = np.asarray(z, float)
    finite = np.isfinite(z)
    if not finite.any():
        return np.zeros(z.shape)
    mean = float(np.mean(z[finite]))
    return np.where(finite & (z > mean), 1.0, 0.0)


def fig6_figure(path: Path, xg, yg, rho, ke, times, title: str = "") -> None:
    """Fig. 6 style: rows density and kinetic energy, one column per time; black above the spatial average.

    rho, ke: (n_times, G, G); times: (n_times,).
    """
    plt = _plt()
    n = len(times)
    fig, axes = plt.subplots(2, n, figsize=(2.4 * n + 0.6, 5.2), squeeze=False)
    ext = _extent(xg, yg)
    for col in range(n):
        for row, (stack, label) in enumerate(((rho, "density"), (ke, "kinetic energy"))):
            ax = axes[row][col]
            ax.imshow(above_average(stack[col]).T, origin="lower", extent=ext, cmap="gray_r",
                      vmin=0, vmax=1, interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
            if row == 0:
                ax.set_title(f"t = {times[col]:.4g}", fontsize=9)
            if col == 0:
                ax.set_ylabel(label, fontsize=9)
    fig.suptitle(title or "black: above the spatial average (density top, kinetic energy bottom)", fontsize=9)
    save(fig, path)


def entropy_figure(path: Path, time, deltas: dict, reference: float | None = None, title: str = "") -> None:
    """Fig. 7 style: S(t) - S(0) per particle against time for each estimator; ``reference`` dotted."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.2, 4.4))
    styles = {"particle": ("k-", "particle (fluctuation)"), "cell": ("ko", "cell (fluctuation)"),
              "total_ke": ("r--", "particle, total kinetic energy")}
    for key, d in deltas.items():
        style, label = styles.get(key, ("-", key))
        ax.plot(time, d, style, label=label, ms=3, lw=1.2)
    if reference is not None:
        ax.axhline(reference, color="0.4", ls=":", lw=1, label=f"ideal gas ln(V_f/V_i) = {reference:.4g}")
    ax.set_xlabel("time")
    ax.set_ylabel("[S(t) - S(0)] / Nk")
    ax.set_title(title or "entropy increase of the free expansion", fontsize=10)
    ax.legend(fontsize=8)
    save(fig, path)


def partition_figure(path: Path, part: dict, title: str = "") -> None:
    """K/N and Phi/N against time; plateau band (mean +- std over the window); mean-field values dotted."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    t = part["time"]
    plateau, mf = part["plateau"], part["mean_field"]
    t0, t1 = plateau["window"]
    for key, color, label in (("ke_per_particle", "C0", "K/N"), ("pe_per_particle", "C3", "Phi/N")):
        ax.plot(t, part[key], color=color, lw=1, label=label)
        mean, std = plateau[key]["mean"], plateau[key]["std"]
        ax.fill_between([t0, t1], [mean - std] * 2, [mean + std] * 2, color=color, alpha=0.25,
                        label=f"{label} plateau {mean:.4g} +- {std:.2g}")
        ax.axhline(mf[key], color=color, ls=":", lw=1, label=f"{label} mean field {mf[key]:g}")
    ax.axvline(t0, color="0.5", lw=0.6)
    ax.set_xlabel("time")
    ax.set_ylabel("energy per particle")
    ax.set_title(title or "energy partition", fontsize=10)
    ax.legend(fontsize=7)
    save(fig, path)
