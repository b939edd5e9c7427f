"""Figures of the penetration scene (Hoover 2007, section VII, Fig. 11) and of the elastic-plastic solid's checks."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .analysis.penetration import PLATE_TYPE, ball_history, ball_index, frames_at
from .physics.solid_theory import uniaxial_strain_stress, yield_point
from .plotting import _plt, save
from .rundir import read_summary

EP_FLOOR = 1e-3  # the plastic threshold of plate_measures: below it a particle is drawn as elastic (grey)


def _radius(run_dir) -> float:
    return float(read_summary(run_dir).get("parameters", {}).get("ball_radius", 0.0))


def _marker_size(ax, spacing: float) -> float:
    """Scatter size (points^2) of a square marker one lattice spacing wide in ``ax``'s data units."""
    ax.apply_aspect()  # the box an equal aspect leaves, without drawing the figure
    x0, x1 = ax.get_xlim()
    points = ax.get_position().width * ax.figure.get_figwidth() * 72.0 / abs(x1 - x0) * spacing
    return max(0.5, points**2)


def fig11_figure(runs: dict, out_png, times=(4, 12, 20), xlim=(-60, 60)) -> None:
    """Fig. 11 analogue: one row per time, one column per run (``runs`` label -> run directory).  Plate particles
    are square markers coloured by the effective plastic strain ep on a shared log scale from 1e-3 (elastic
    particles, ep <= 1e-3, light grey); the ball a circle of radius R at its centre."""
    from matplotlib.colors import LogNorm
    from matplotlib.patches import Circle

    plt = _plt()
    labels = list(runs)
    if not labels or not times:
        raise ValueError("need at least one run and one time")
    panels, ymin, ymax, epmax = {}, np.inf, -np.inf, EP_FLOOR * 10.0
    for label in labels:
        radius = _radius(runs[label])
        _, frames = frames_at(runs[label], times)
        panels[label] = (radius, frames)
        for _, fr in frames:
            k = ball_index(fr)
            plate = fr.types == PLATE_TYPE
            ymin = min(ymin, float(fr.columns["y"][plate].min()))
            ymax = max(ymax, float(fr.columns["y"][plate].max()), float(fr.columns["y"][k] + radius))
            epmax = max(epmax, float(fr.columns["ep"][plate].max()) if "ep" in fr.columns else 0.0)
    spacing = float(read_summary(runs[labels[0]]).get("parameters", {}).get("spacing", 1.0))
    ymin, ymax = ymin - 2.0 * spacing, ymax + 2.0 * spacing
    xlo, xhi = (float(v) for v in xlim)
    col_w = 4.6
    row_h = col_w * (ymax - ymin) / (xhi - xlo) + 0.55
    nrow, ncol = len(times), len(labels)
    fig, axes = plt.subplots(nrow, ncol, figsize=(col_w * ncol + 1.3, row_h * nrow + 0.5), squeeze=False)
    cmap = plt.get_cmap("viridis").with_extremes(under="0.82")
    norm = LogNorm(vmin=EP_FLOOR, vmax=epmax)
    scats = []
    for c, label in enumerate(labels):
        radius, frames = panels[label]
        for r, (t, fr) in enumerate(frames):
            ax = axes[r][c]
            plate = fr.types == PLATE_TYPE
            x, y = fr.columns["x"][plate], fr.columns["y"][plate]
            ep = fr.columns["ep"][plate] if "ep" in fr.columns else np.zeros(plate.sum())
            order = np.argsort(ep)  # plastic particles on top
            scats.append(ax.scatter(x[order], y[order], c=np.maximum(ep[order], 1e-300), s=1.0, marker="s",
                                    cmap=cmap, norm=norm, linewidths=0, zorder=1))
            k = ball_index(fr)
            ax.add_patch(Circle((fr.columns["x"][k], fr.columns["y"][k]), radius, facecolor="0.45",
                                edgecolor="k", linewidth=0.8, zorder=3))
            ax.set_xlim(xlo, xhi)
            ax.set_ylim(ymin, ymax)
            ax.set_aspect("equal")
            ax.set_title(f"{label}, t = {t:.2f}", fontsize=9)
            ax.tick_params(labelsize=7)
    width = col_w * ncol + 1.3  # inches; the last 1.3 hold the colour bar and its label
    fig.subplots_adjust(left=0.45 / width, right=1.0 - 1.25 / width, bottom=0.06,
                        top=1.0 - 0.45 / (row_h * nrow + 0.5), wspace=0.12, hspace=0.35)
    size = _marker_size(axes[0][0], spacing)
    for sc in scats:
        sc.set_sizes([size])
    cax = fig.add_axes([1.0 - 0.95 / width, 0.15, 0.12 / width, 0.7])
    bar = fig.colorbar(scats[0], cax=cax, extend="min")
    bar.set_label(f"effective plastic strain ep (grey: ep <= {EP_FLOOR:g})", fontsize=8)
    bar.ax.tick_params(labelsize=7)
    save(fig, Path(out_png), tight=False)


def history_figure(runs: dict, out_png) -> None:
    """The ball's vertical velocity and its depth below the plate's original top against time, one line per run."""
    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.9))
    for n, (label, run_dir) in enumerate(runs.items()):
        b = ball_history(run_dir)
        style = ("-", "--", ":", "-.")[n % 4]
        ax[0].plot(b["time"], b["vy"], style, lw=1.2, label=label)
        ax[1].plot(b["time"], b["depth"], style, lw=1.2, label=label)
    ax[0].set_xlabel("time")
    ax[0].set_ylabel("ball vy")
    ax[0].set_title("ball velocity", fontsize=9)
    ax[1].axhline(0.0, color="k", lw=0.5)
    ax[1].set_xlabel("time")
    ax[1].set_ylabel("depth of the ball's lowest point below the plate top")
    ax[1].set_title("penetration depth (< 0: above the plate)", fontsize=9)
    for a in ax:
        a.legend(fontsize=8)
        a.grid(alpha=0.3)
    save(fig, Path(out_png))


def wave_figure(fronts: dict, out_png, exact: dict | None = None, title: str = "") -> None:
    """Pulse positions x_peak(t) of :func:`twoview.analysis.penetration.wave_front` (``fronts`` label -> result),
    the fitted line over the window (filled points) and the exact-speed line through the fit's mid-window point
    (``exact`` label -> speed); right: the relative error of the measured speed, c / c_exact - 1 in per cent, with
    its standard error."""
    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(10, 4), gridspec_kw={"width_ratios": [2, 1]})
    exact = exact or {}
    names, ratios, errors = [], [], []
    for n, (label, f) in enumerate(fronts.items()):
        color = f"C{n % 10}"
        t, xp, used = f["t"], f["x_peak"], np.asarray(f["used"], bool)
        ax[0].plot(t[~used], xp[~used], "o", mfc="none", color=color, ms=3.5)
        ax[0].plot(t[used], xp[used], "o", color=color, ms=3.5, label=f"{label}: c = {f['c']:.4g} +- {f['c_err']:.2g}")
        if used.any() and np.isfinite(f["c"]):
            tt = t[used]
            ax[0].plot(tt, f["x0"] + f["c"] * tt, "-", color=color, lw=1)
            if label in exact:
                tm = 0.5 * (tt[0] + tt[-1])
                xm = f["x0"] + f["c"] * tm
                ax[0].plot(tt, xm + exact[label] * (tt - tm), "k--", lw=0.8)
        if label in exact and exact[label]:
            names.append(label)
            ratios.append(100.0 * (f["c"] / exact[label] - 1.0))
            errors.append(100.0 * f["c_err"] / exact[label] if np.isfinite(f["c_err"]) else 0.0)
    ax[0].plot([], [], "k--", lw=0.8, label="exact speed")
    ax[0].set_xlabel("time")
    ax[0].set_ylabel("pulse position x_peak (initial x)")
    ax[0].set_title("right-going pulse (filled: fitted window)", fontsize=9)
    ax[0].legend(fontsize=7)
    ax[0].grid(alpha=0.3)
    if names:
        ax[1].errorbar(np.arange(len(names)), ratios, yerr=errors, fmt="o", capsize=4)
        ax[1].axhline(0.0, color="k", lw=0.6)
        ax[1].set_xticks(np.arange(len(names)))
        ax[1].set_xticklabels([n.replace(" ", "\n") for n in names], fontsize=8)  # one word a line: they fit
        ax[1].set_xlim(-0.6, len(names) - 0.4)
        ax[1].ticklabel_format(axis="y", useOffset=False)
        for k, r in enumerate(ratios):
            ax[1].annotate(f"{r:+.3g} %", (k, r), textcoords="offset points", xytext=(0, 7), ha="center",
                           va="bottom", fontsize=8)  # above its point: beside it, it runs into the next one
    ax[1].set_ylabel("c / c_exact - 1 (%)")
    ax[1].set_title("wave speed", fontsize=9)
    if title:
        fig.suptitle(title, fontsize=9)
    save(fig, Path(out_png))


def uniaxial_figure(history: dict, out_png, rate: float, youngs: float, poisson: float, yield_stress: float,
                    title: str = "") -> None:
    """The central stresses of :func:`twoview.analysis.penetration.uniaxial_history` (points) against the exact
    hypoelastic, perfectly plastic uniaxial-strain solution (lines), seq with the yield stress, and ep."""
    plt = _plt()
    t = np.asarray(history["time"], float)
    tt = np.linspace(0.0, float(t.max()) if t.size else 1.0, 400)
    ex = uniaxial_strain_stress(tt, rate, youngs, poisson, yield_stress)
    yp = yield_point(rate, youngs, poisson, yield_stress)
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.9))
    ax[0].plot(tt, ex["sxx"], "-", color="C0", lw=1, label="sxx exact")
    ax[0].plot(tt, ex["syy"], "-", color="C1", lw=1, label="syy = szz exact")
    ax[0].plot(t, history["sxx"], "o", color="C0", ms=3, label="sxx measured")
    ax[0].plot(t, history["syy"], "o", color="C1", ms=3, label="syy measured")
    ax[0].plot(t, history["szz"], "s", color="C2", ms=6, mfc="none", mew=0.8, label="szz measured")
    ax[0].set_ylabel("stress (tension > 0)")
    ax[0].set_title("mean stress of the central particles", fontsize=9)
    ax[1].plot(tt, ex["seq"], "k-", lw=1, label="exact")
    ax[1].plot(t, history["seq"], "o", color="C3", ms=3, label="measured")
    ax[1].axhline(yield_stress, color="0.5", lw=0.6, ls=":", label="yield stress Y")
    ax[1].set_ylabel("von Mises stress seq")
    ax[1].set_title("equivalent stress", fontsize=9)
    ax[2].plot(tt, ex["ep"], "k-", lw=1, label="exact (2/3)(|eps| - eps_y)")
    ax[2].plot(t, history["ep"], "o", color="C4", ms=3, label="measured")
    ax[2].set_ylabel("effective plastic strain ep")
    ax[2].set_title("plastic strain", fontsize=9)
    for a in ax:
        if yp["time"] <= tt[-1]:
            a.axvline(yp["time"], color="0.6", lw=0.6, ls="--")
        a.set_xlabel("time")
        a.legend(fontsize=7)
        a.grid(alpha=0.3)
    measured = history.get("yield_time", float("nan"))
    sub = f"exact yield at t = {yp['time']:.4g} (dashed)"
    if np.isfinite(measured):
        sub += f", first ep > 0 at t = {measured:.4g}"
    fig.suptitle((title + ": " if title else "") + sub, fontsize=9)
    save(fig, Path(out_png))
