"""Figures (matplotlib, Agg backend).  Each function takes plain arrays and writes one PNG."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def floor_log(a, floor=1e-18):
    """|a| with zeros lifted to ``floor`` so that a log axis can show them."""
    return np.maximum(np.abs(np.asarray(a, float)), floor)


def comparison_figure(path: Path, series: dict, labels: tuple[str, str]) -> None:
    """Position, velocity and energy differences between two runs against time."""
    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    t = series["frame_time"]
    ax[0].semilogy(t, floor_log(series["position_difference"]), label="max |dx| (minimum image)")
    ax[0].semilogy(t, floor_log(series["velocity_difference"]), label="max |dv|")
    ax[0].set_xlabel("time")
    ax[0].set_ylabel("difference")
    ax[0].legend(fontsize=8)
    ax[0].set_title("trajectory difference")
    ax[1].semilogy(series["thermo_time"], floor_log(series["energy_difference"]))
    ax[1].set_xlabel("time")
    ax[1].set_ylabel("|E_a - E_b|")
    ax[1].set_title("total-energy difference")
    fig.suptitle(f"{labels[0]}  vs  {labels[1]}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def error_vs_time_figure(path: Path, panels: list[dict], title: str = "") -> None:
    """One panel per entry: ``{"title", "curves": [(label, t, rel_error, style)]}``, log |error| against time."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.2), squeeze=False)
    for ax, panel in zip(axes[0], panels):
        for label, t, err, style in panel["curves"]:
            ax.semilogy(t[1:], floor_log(err[1:]), style, label=label, lw=1)
        ax.set_xlabel("time")
        ax.set_ylabel("|E(t) - E(0)| / E(0)")
        ax.set_title(panel["title"], fontsize=10)
        ax.legend(fontsize=7, ncol=2)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def loglog_fit_figure(path: Path, groups: dict, xlabel: str, ylabel: str, slopes: dict | None = None,
                      title: str = "") -> None:
    """``groups``: label -> (x, y); straight lines are the fits ``slopes`` label -> (slope, intercept)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.6, 4.2))
    for label, (x, y) in groups.items():
        x, y = np.asarray(x, float), floor_log(y)
        lbl = label
        if slopes and slopes.get(label):
            s, c = slopes[label]
            lbl = f"{label}: slope {s:.3f}"
            xx = np.array([x.min(), x.max()])
            ax.loglog(xx, 10 ** (c + s * np.log10(xx)), "k:", lw=0.8)
        ax.loglog(x, y, "o-", label=lbl, ms=4)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
