"""Figures of the shock tube: SPH particles against the exact Riemann solution, and the convergence of the error."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .physics import riemann
from .plotting import _plt, save


def profiles_figure(path: Path, runs: list, left, right, gamma: float, t: float, x0: float) -> None:
    """Density, velocity, pressure and internal energy of each run's particles (``runs``: (label, x, u, rho, p, e))
    with the exact solution at time t."""
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    lo = min(float(np.min(r[1])) for r in runs)
    hi = max(float(np.max(r[1])) for r in runs)
    fronts = riemann.wave_fronts(left, right, gamma, t, x0)
    pad = 0.6 * (fronts["right_head"] - fronts["left_head"])
    lo, hi = max(lo, fronts["left_head"] - pad), min(hi, fronts["right_head"] + pad)
    xe = np.linspace(lo, hi, 4001)
    rho_e, u_e, p_e = riemann.solution(left, right, gamma, xe, t, x0)
    exact = (rho_e, u_e, p_e, riemann.internal_energy(rho_e, p_e, gamma))
    names = ("density rho", "velocity u", "pressure p", "internal energy e (per unit mass)")
    markers = ("o", "x", "+", "s")
    for k, ax in enumerate(axes.ravel()):
        ax.plot(xe, exact[k], "k-", lw=1.2, label="exact Riemann solution")
        for m, (label, x, u, rho, p, e) in enumerate(runs):
            # each later run's markers smaller, inside the earlier ones: equal runs (the two engines) both show
            ax.plot(x, (rho, u, p, e)[k], markers[m % 4], ms=max(2.5, 5.0 - 2.0 * m), mfc="none", mew=0.8,
                    label=label)
        ax.set_ylabel(names[k])
        ax.set_xlim(lo, hi)
    for ax in axes[1]:
        ax.set_xlabel("x")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"t = {t:g}")
    save(fig, path)


def convergence_figure(path: Path, series: dict, orders: dict) -> None:
    """L1 error of the density against the kernel range h for each group (``series``: name -> [(h, L1)],
    ``orders``: name -> the fitted order or None)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for name, pts in series.items():
        s, e = (np.array(a, float) for a in zip(*sorted(pts)))
        label = name if orders.get(name) is None else f"{name} (order {orders[name]:.2f})"
        ax.loglog(s, e, "o-", label=label)
    hs = sorted({float(h) for pts in series.values() for h, _ in pts})
    if hs:  # the h of the runs as plain numbers (a log axis over less than a decade writes 2 x 10^0 ...)
        from matplotlib.ticker import NullFormatter

        ax.set_xticks(hs, [f"{h:.3g}" for h in hs])
        ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("kernel range h (lattice spacing h^2 / 16)")
    ax.set_ylabel("L1 error of the density over the wave region")
    ax.legend(fontsize=8)
    save(fig, path)
