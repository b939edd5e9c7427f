"""Figures of the SPAM column: Fig. 10 of Hoover 2007 (section VI) and the hydrostatic check of the equilibrated column."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .plotting import _plt, save


def _pressure(rho):
    rho = np.asarray(rho, float)
    return rho**3 - rho**2


def fig10_figure(path: Path, panels: dict, window, title: str = "") -> None:
    """Fig. 10 analogue: one column per particle number (``panels`` label -> [(t, x, rho, grid), ...], the same
    number of times each), one row per time.  Particles are dots coloured by P = rho^3 - rho^2 (blue tension, red
    compression, white P = 0); the grey fill, outlined in black, is the region of positive interpolated pressure,
    the thin grey line the edge of the material (interpolated density 1/2)."""
    from matplotlib.colors import TwoSlopeNorm

    plt = _plt()
    labels = list(panels)
    if not labels:
        raise ValueError("no panels to draw")
    nrow = len(panels[labels[0]])
    if nrow == 0 or any(len(panels[k]) != nrow for k in labels):
        raise ValueError("every label needs the same, non-zero number of times")
    xlo, xhi, ylo, yhi = (float(v) for v in window)
    allp = np.concatenate([_pressure(rho) for k in labels for (_, _, rho, _) in panels[k]])
    vmin, vmax = min(float(allp.min()), -1e-6), max(float(allp.max()), 1e-6)
    norm = TwoSlopeNorm(vcenter=0.0, vmin=vmin, vmax=vmax)
    col_w = 3.6
    row_h = col_w * (yhi - ylo) / (xhi - xlo) + 0.45
    fig, axes = plt.subplots(nrow, len(labels), figsize=(max(7.5, col_w * len(labels) + 1.4), row_h * nrow + 1.0),
                             squeeze=False)
    scat = None
    for c, label in enumerate(labels):
        for r, (t, x, rho, grid) in enumerate(panels[label]):
            ax = axes[r][c]
            x = np.asarray(x, float)
            xc, yc = grid["xc"], grid["yc"]
            if np.any(grid["positive"]):
                pos = grid["positive"].astype(float)
                ax.contourf(xc, yc, pos, levels=[0.5, 1.5], colors=["0.8"], zorder=0)
                if not np.all(grid["positive"]):
                    ax.contour(xc, yc, pos, levels=[0.5], colors=["k"], linewidths=0.7, zorder=3)
            if np.any(grid["inside"]) and not np.all(grid["inside"]):
                ax.contour(xc, yc, grid["rho"], levels=[0.5], colors=["0.3"], linewidths=0.5, zorder=1)
            size = min(12.0, 4000.0 / max(len(x), 1))
            scat = ax.scatter(x[:, 0], x[:, 1], c=_pressure(rho), s=size, cmap="RdBu_r", norm=norm,
                              linewidths=0, zorder=2)
            ax.set_xlim(xlo, xhi)
            ax.set_ylim(ylo, yhi)
            ax.set_aspect("equal")
            ax.set_title(f"N = {label}, t = {t:.1f}", fontsize=9)
            ax.tick_params(labelsize=7)
    fig.subplots_adjust(left=0.07, right=0.86, bottom=0.05, top=1.0 - 0.75 / (row_h * nrow + 1.0), wspace=0.25,
                        hspace=0.45)
    cax = fig.add_axes([0.89, 0.15, 0.02, 0.7])
    bar = fig.colorbar(scat, cax=cax)
    bar.set_ticks([vmin, 0.5 * vmin, 0.0, 0.5 * vmax, vmax])
    bar.set_ticklabels([f"{v:.2g}" for v in (vmin, 0.5 * vmin, 0.0, 0.5 * vmax, vmax)])
    bar.set_label("P = rho^3 - rho^2 (grey, outlined: interpolated P > 0)", fontsize=8)
    bar.ax.tick_params(labelsize=7)
    if title:
        fig.suptitle(title, fontsize=9)
    save(fig, path, tight=False)


def hydrostatic_figure(path: Path, curves: dict) -> None:
    """Density against the exact depth (mass coordinate) for each size, with the exact hydrostatic curve;
    ``curves`` label -> :func:`twoview.analysis.spam_column.hydrostatic_deviation` dict.  Right: the deviation
    rho - rho_exact; bulk particles drawn solid, the particles of the excluded layers (near the top and the floor)
    in an opaque light tint of the same colour over a grey band.  No alpha: the particles of one lattice row share
    one depth, and a row of dots at alpha 0.25 adds up to an opaque dot."""
    from matplotlib.colors import to_rgb

    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(10, 4.2))
    smax = 0.0
    bands = []
    for n, (label, res) in enumerate(curves.items()):
        s, rho, exact, bulk = res["s"], res["rho"], res["rho_exact"], np.asarray(res["bulk"], bool)
        color = f"C{n % 10}"
        light = tuple(0.3 * c + 0.7 for c in to_rgb(color))  # 70 % of the way to white
        size = max(1.0, min(8.0, 3000.0 / max(len(s), 1)))
        ax[0].scatter(s[~bulk], rho[~bulk], s=size, color=light, linewidths=0, gid="excluded")
        ax[0].scatter(s[bulk], rho[bulk], s=size, color=color, linewidths=0, gid="bulk",
                      label=f"N = {label} (bulk max |drho| = {res['max_abs']:.2g})")
        ax[1].scatter(s[~bulk], (rho - exact)[~bulk], s=size, color=light, linewidths=0, gid="excluded")
        ax[1].scatter(s[bulk], (rho - exact)[bulk], s=size, color=color, linewidths=0, gid="bulk",
                      label=f"N = {label}")
        if len(s):
            order = np.argsort(s)
            ax[0].plot(s[order], exact[order], "k-", lw=0.8, zorder=3)
            smax = max(smax, float(s.max()))
        if bulk.any() and (~bulk).any():
            bands.append((float(s[bulk].min()), float(s[bulk].max()), float(s.min()), float(s.max())))
    if bands:  # the excluded layers of the first size (the others' lie within a spacing of them)
        b0, b1, s0, s1 = bands[0]
        for a in ax:
            labelled = False
            for x0, x1 in ((s0, b0), (b1, s1)):
                if x1 > x0:
                    a.axvspan(x0, x1, color="0.92", zorder=0, lw=0,
                              label=None if labelled else "excluded layers (light dots)")
                    labelled = True
    ax[0].plot([], [], "k-", lw=0.8, label="exact: (2 + sqrt(1 + 6 g s)) / 3")
    ax[0].set_xlabel("depth s carrying the mass above")
    ax[0].set_ylabel("density")
    ax[0].legend(fontsize=7)
    ax[0].set_title("hydrostatic density", fontsize=9)
    ax[1].axhline(0.0, color="k", lw=0.6)
    ax[1].set_xlabel("depth s")
    ax[1].set_ylabel("rho - rho_exact")
    ax[1].legend(fontsize=7)
    ax[1].set_title("deviation (light dots on grey: the excluded layers)", fontsize=9)
    if smax > 0:
        for a in ax:
            a.set_xlim(0.0, 1.02 * smax)
    save(fig, path)
