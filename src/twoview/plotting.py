"""Figures (matplotlib).  Each function takes plain arrays and writes one PNG.

The figures are bare :class:`matplotlib.figure.Figure` objects, never pyplot's: no backend is chosen or switched
(``Figure.savefig`` writes PNG through Agg whatever backend is in use) and no figure enters pyplot's list of open
figures, so that making a report inside a notebook leaves its inline figures alone.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .plotting_review import FLOOR, mark_exact_zeros, reveal_equal_series

# keywords of pyplot.subplots that lay out the axes (Figure.subplots); the others are the figure's
_SUBPLOTS_KEYWORDS = ("sharex", "sharey", "squeeze", "width_ratios", "height_ratios", "subplot_kw", "gridspec_kw")


class Figures:
    """The part of pyplot's interface the figure functions use (``figure``, ``subplots``, ``get_cmap``,
    ``close``), on bare Figure objects: no pyplot state, no backend."""

    @staticmethod
    def figure(**figure_keywords):
        from matplotlib.figure import Figure

        return Figure(**figure_keywords)

    @classmethod
    def subplots(cls, nrows: int = 1, ncols: int = 1, **keywords):
        layout = {k: keywords.pop(k) for k in _SUBPLOTS_KEYWORDS if k in keywords}
        fig = cls.figure(**keywords)
        return fig, fig.subplots(nrows, ncols, **layout)

    @staticmethod
    def get_cmap(name: str):
        import matplotlib

        return matplotlib.colormaps[name]

    @staticmethod
    def close(fig) -> None:
        """Nothing to do: a bare Figure is freed with its last reference."""


def _plt() -> type[Figures]:
    return Figures


def save(fig, path: Path, tight: bool = True) -> None:
    """Show what would hide (an equal series under another, exact zeros at the floor of a log axis: see
    twoview.plotting_review), lay out (unless the caller did) and write the PNG."""
    reveal_equal_series(fig)
    mark_exact_zeros(fig)
    if tight:
        fig.tight_layout()
    fig.savefig(path, dpi=110)


def floor_log(a, floor=FLOOR):
    """|a| with exact zeros lifted to ``floor`` so that a log axis can show them (save marks each one "exact 0");
    the other values as they are."""
    a = np.abs(np.asarray(a, float))
    return np.where(a == 0, floor, a)


def comparison_figure(path: Path, series: dict, labels: tuple[str, str], events=()) -> None:
    """Position, velocity and energy differences between two runs against time; ``events``: (time, label) each,
    drawn as a labelled vertical dashed line on both panels (e.g. a release where the energies part)."""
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
    for when, text in events:
        for a in ax:
            a.axvline(when, color="0.35", ls="--", lw=0.9, zorder=0, label=text)
    if events:
        ax[0].legend(fontsize=8)
        ax[1].legend(fontsize=8)
    fig.suptitle(f"{labels[0]}  vs  {labels[1]}", fontsize=9)
    save(fig, path)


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
    save(fig, path)


def loglog_fit_figure(path: Path, groups: dict, xlabel: str, ylabel: str, slopes: dict | None = None,
                      title: str = "") -> None:
    """``groups``: label -> (x, y); straight lines are the fits ``slopes`` label -> (slope, intercept).
    Each group has its own marker and line style, later ones smaller, so that groups with equal values (e.g. two
    engines with the same Verlet) stay visible one inside the other."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.6, 4.2))
    styles = [("o", "-", 7.0), ("s", "--", 5.0), ("^", ":", 3.5), ("D", "-.", 2.5)]
    for k, (label, (x, y)) in enumerate(groups.items()):
        marker, line, size = styles[k % len(styles)]
        x, y = np.asarray(x, float), floor_log(y)
        lbl = label
        if slopes and slopes.get(label):
            s, c = slopes[label]
            lbl = f"{label}: slope {s:.3f}"
            xx = np.array([x.min(), x.max()])
            ax.loglog(xx, 10 ** (c + s * np.log10(xx)), "k:", lw=0.8)
        ax.loglog(x, y, marker=marker, ls=line, label=lbl, ms=size, mfc="none" if k % 2 == 0 else None)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8)
    save(fig, path)


def partition_compare_figure(path: Path, parts: dict, rpa: dict, mean_field: dict) -> None:
    """K/N and Phi/N against time for several runs (``parts``: label -> energy_partition record)."""
    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(10.5, 4))
    for label, part in parts.items():
        ax[0].plot(part["time"], part["ke_per_particle"], lw=1, label=label)
        ax[1].plot(part["time"], part["pe_per_particle"], lw=1, label=label)
    for a, key, name in ((ax[0], "ke_per_particle", "K/N"), (ax[1], "pe_per_particle", "Phi/N")):
        a.axhline(rpa[key], color="k", ls="--", lw=0.8, label=f"RPA {rpa[key]:.4f}")
        a.axhline(mean_field[key], color="gray", ls=":", lw=0.8, label=f"mean field {mean_field[key]:g}")
        a.set_xlabel("time")
        a.set_ylabel(name)
        a.legend(fontsize=7)
    fig.suptitle("Energy partition of the free expansion", fontsize=10)
    save(fig, path)


def entropy_compare_figure(path: Path, series: dict) -> None:
    """S/N - S(0)/N for the three estimators, one line style per run (``series``: label -> entropy_series)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    styles = ["-", "--", ":", "-."]
    for (label, s), ls in zip(series.items(), styles):
        for key, colour, name in (("particle", "C0", "particle-based"), ("cell", "C1", "cell-based"),
                                  ("total_ke", "C3", "total-KE variant")):
            y = np.asarray(s[key]) - s[key][0]
            ax.plot(s["time"], y, ls, color=colour, lw=1.2, label=f"{name}, {label}")
    ax.axhline(np.log(4.0), color="gray", lw=0.8, ls=":", label="ln 4 (volume change alone)")
    ax.set_xlabel("time")
    ax.set_ylabel("S/Nk - S(0)/Nk")
    ax.legend(fontsize=7)
    ax.set_title("Entropy of the free expansion (cf. Hoover 2007 Fig. 7)", fontsize=10)
    save(fig, path)


def divergence_figure(path: Path, curves: dict, fit: dict | None, title: str = "") -> None:
    """max |dx| against time on a log axis for each labelled (t, d); the fitted exponential as a dashed line."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 4.3))
    for label, (t, d) in curves.items():
        ax.semilogy(t, floor_log(d), lw=1.2, label=label)
    if fit:
        t0, t1 = fit["window"]
        tt = np.linspace(t0, t1, 50)
        curve = curves[next(iter(curves))]
        sel = (np.asarray(curve[0]) >= t0) & (np.asarray(curve[0]) <= t1)
        c = np.mean(np.log(floor_log(np.asarray(curve[1])[sel])) - fit["rate"] * np.asarray(curve[0])[sel])
        ax.semilogy(tt, np.exp(c + fit["rate"] * tt), "k--", lw=0.8, label=f"exp({fit['rate']:.3g} t)")
    ax.set_xlabel("time")
    ax.set_ylabel("max |dx|")
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title, fontsize=9)
    save(fig, path)


def sizes_entropy_figure(path: Path, curves: dict, title: str = "") -> None:
    """Fig. 7 analogue: S/Nk - S(0)/Nk against t / t_traversal per N; particle-based lines, cell-based dots,
    the total-KE variant dashed."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.8))
    for k, (n, c) in enumerate(sorted(curves.items())):
        col = f"C{k}"
        t = np.asarray(c["t_over_traversal"])
        ax.plot(t, c["particle"], "-", color=col, lw=1.2, label=f"N = {n}")
        ax.plot(t, c["cell"], ".", color=col, ms=3)
        ax.plot(t, c["total_ke"], "--", color=col, lw=0.9)
    ax.axhline(np.log(4.0), color="gray", lw=0.8, ls=":")
    ax.set_xlabel("t / sound-traversal time")
    ax.set_ylabel("S/Nk - S(0)/Nk")
    ax.set_title((title + "\n" if title else "") + "lines: particle-based, dots: cell-based, dashed: total-KE variant",
                 fontsize=9)
    ax.legend(fontsize=8)
    save(fig, path)


def stability_figure(path: Path, rows: list, trials: list, title: str = "") -> None:
    """Energy error of every trial against dt, per pair; crosses: unstable; lines: measured and theory limits."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for k, row in enumerate(rows):
        col = f"C{k}"
        label = f"{row['engine']}/{row['integrator']}"
        tr = sorted((t for t in trials if (t["engine"], t["integrator"]) == (row["engine"], row["integrator"])),
                    key=lambda t: t["dt"])
        ok = [t for t in tr if t["status"] == "ok"]
        bad = [t for t in tr if t["status"] != "ok"]
        ax.loglog([t["dt"] for t in ok], floor_log([t["max_abs_rel_error"] or 0 for t in ok]), "o", color=col,
                  ms=4, label=f"{label}: stable to {row['max_stable_dt']:.5g}" if row["max_stable_dt"] else label)
        ax.loglog([t["dt"] for t in bad], [1.0] * len(bad), "x", color=col, ms=5)
        if row["theory_dt"]:
            ax.axvline(row["theory_dt"], color=col, ls=":", lw=1)
    ax.set_xlabel("dt")
    ax.set_ylabel("max |E(t)-E(0)|/|E(0)| (x: unstable)")
    ax.set_title((title + "\n" if title else "") + "dotted: linear-stability theory", fontsize=9)
    ax.legend(fontsize=7)
    save(fig, path)


def table_study_figure(path: Path, rows: list, exact: dict, tolerance: float, title: str = "") -> None:
    """Force error and cost per step against table points, one line per style and spacing."""
    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(10.5, 4))
    keys = sorted({(r["style"], r["spacing"]) for r in rows})
    for k, (style, spacing) in enumerate(keys):
        sel = sorted((r for r in rows if (r["style"], r["spacing"]) == (style, spacing)), key=lambda r: r["points"])
        pts = [r["points"] for r in sel]
        ax[0].loglog(pts, floor_log([r["force_max_rel_error"] for r in sel]), "o-", color=f"C{k}", ms=4,
                     label=f"{style}, {spacing}: max")
        ax[0].loglog(pts, floor_log([r["force_rms_rel_error"] for r in sel]), "o:", color=f"C{k}", ms=3,
                     label=f"{style}, {spacing}: rms")
        ax[1].semilogx(pts, [1e3 * r["seconds_per_step"] for r in sel], "o-", color=f"C{k}", ms=4,
                       label=f"{style}, {spacing}")
    ax[0].axhline(tolerance, color="k", ls="--", lw=0.8, label=f"tolerance {tolerance:g}")
    exact_error = float(exact["force_max_rel_error"])
    ax[0].axhline(float(floor_log(exact_error)), color="gray", ls=":", lw=0.8,
                  label="exact expression" + (f" (error exact 0, drawn at {FLOOR:g})" if exact_error == 0 else ""))
    ax[1].axhline(1e3 * exact["seconds_per_step"], color="gray", ls=":", lw=0.8, label="exact expression")
    ax[0].set_xlabel("table points")
    ax[0].set_ylabel("|dF| / rms |F|")
    ax[1].set_xlabel("table points")
    ax[1].set_ylabel("ms per step")
    ax[0].legend(fontsize=6)
    ax[1].legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    save(fig, path)


PARETO_KEYS = (("max_abs_rel_error", "energy error"), ("trajectory_error", "trajectory error at the horizon"))


def pareto_figure(path: Path, rows: list, fronts: dict, crossovers: dict, title: str = "", keys=PARETO_KEYS) -> None:
    """Error against force evaluations, per pair and error measure; the Pareto front joined in black."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(keys), figsize=(5.5 * len(keys), 4.2), squeeze=False)
    pairs = sorted({(r["engine"], r["integrator"]) for r in rows})
    for ax, (key, name) in zip(axes[0], keys):
        for k, (e, i) in enumerate(pairs):
            sel = [r for r in rows if (r["engine"], r["integrator"]) == (e, i) and r.get(key) is not None]
            ax.loglog([r["force_evaluations"] for r in sel], floor_log([r[key] for r in sel]), "o-", color=f"C{k}",
                      ms=4, label=f"{e}/{i}")
        front = fronts.get(key) or []
        if front:
            ax.loglog([r["force_evaluations"] for r in front], floor_log([r[key] for r in front]), "k--", lw=0.8,
                      label="Pareto front")
        cx = crossovers.get(key)
        if cx:
            ax.axhline(cx["error"], color="gray", ls=":", lw=0.8, label=f"RK4/Verlet crossover {cx['error']:.2g}")
        ax.set_xlabel("force evaluations")
        ax.set_ylabel(name)
        ax.legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    save(fig, path)


def fig8_figure(path: Path, series: dict) -> None:
    """Fig. 8 analogue: final positions by label for each run, and the interpenetration against time."""
    plt = _plt()
    k = len(series)
    fig, axes = plt.subplots(1, k + 1, figsize=(4.6 * (k + 1), 4.4), squeeze=False)
    for ax, (label, s) in zip(axes[0], series.items()):
        fr = s["last_frame"]
        for t, col in ((1, "0.75"), (2, "k")):
            sel = fr.types == t
            ax.plot(fr.x[sel, 0], fr.x[sel, 1], ".", color=col, ms=1.2)
        ax.set_xlim(fr.lo[0], fr.hi[0])
        ax.set_ylim(fr.lo[1], fr.hi[1])
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(f"{label}\nt = {s['time'][-1]:g}", fontsize=8)
    ax = axes[0][-1]
    for label, s in series.items():
        ax.plot(s["time"], s["interpenetration"], label=label.split(":")[1].strip())
    ax.set_xlabel("time")
    ax.set_ylabel("interpenetration (mixing entropy / ln 2)")
    ax.set_ylim(0, 1)
    ax.legend(fontsize=7)
    save(fig, path)


def fig9_figure(path: Path, snapshots: list, series: dict, hydro: dict | None) -> None:
    """Fig. 9 analogue: snapshots of the collapse, the density profile at the release, and the collapse measures."""
    plt = _plt()
    k = len(snapshots)
    fig = plt.figure(figsize=(3.0 * k, 7.2))
    for n, (t, x) in enumerate(snapshots):
        ax = fig.add_subplot(2, k, n + 1)
        ax.plot(x[:, 0], x[:, 1], "k.", ms=0.8)
        ax.set_aspect("equal")
        ax.set_title(f"t = {t:g}", fontsize=9)
        ax.tick_params(labelsize=7)
    ax = fig.add_subplot(2, 3, 4)
    ax.plot(series["profile_rho"], series["profile_y"], "k-", lw=1)
    ax.axhline(series["height"], color="C0", ls="--", lw=0.8, label=f"height {series['height']:g}")
    if hydro:
        ax.axhline(hydro["height"], color="C1", ls=":", lw=0.8, label=f"cold-lattice hydrostatics {hydro['height']:.1f}")
    ax.set_xlabel("density")
    ax.set_ylabel("y")
    ax.legend(fontsize=7)
    ax.set_title("profile at the release", fontsize=9)
    ax = fig.add_subplot(2, 3, 5)
    ax.plot(series["time"], series["half_width"], "o-", ms=3)
    ax.set_xlabel("time")
    ax.set_ylabel("half-width of the column")
    ax = fig.add_subplot(2, 3, 6)
    ax.plot(series["time"], series["void_count"], "o-", ms=3, label="internal voids")
    ax.plot(series["time"], series["evaporated"], "s-", ms=3, label="evaporated particles")
    ax.set_xlabel("time")
    ax.legend(fontsize=7)
    fig.subplots_adjust(hspace=0.35, wspace=0.4)
    save(fig, path, tight=False)


def decay_figure(path: Path, panels: dict) -> None:
    """Decay of an amplitude, one column per panel (title -> curves ``{"label", "t", "a", "exact", "discrete"}``,
    amplitudes a/a0): above, a on a log axis with the exact continuum decay; below, |a/exact - 1| and
    |a/discrete - 1| against time."""
    plt = _plt()
    fig, axes = plt.subplots(2, len(panels), figsize=(4.6 * len(panels), 7.0), squeeze=False)
    for col, (title, curves) in enumerate(panels.items()):
        top, bottom = axes[0][col], axes[1][col]
        for n, c in enumerate(curves):
            colour = f"C{n}"
            top.semilogy(c["t"], c["a"], "ox+s"[n % 4], ms=4, mfc="none", color=colour, label=c["label"])
            top.semilogy(c["t"], c["exact"], "-", lw=1, color=colour)
            bottom.semilogy(c["t"][1:], floor_log(c["a"][1:] / c["exact"][1:] - 1.0), "-", color=colour, lw=1,
                            label=f"{c['label']}: vs continuum")
            bottom.semilogy(c["t"][1:], floor_log(c["a"][1:] / c["discrete"][1:] - 1.0), ":", color=colour, lw=1,
                            label=f"{c['label']}: vs discrete")
        top.set_title(title, fontsize=9)
        top.set_xlabel("time")
        top.set_ylabel("amplitude / initial")
        top.legend(fontsize=7)
        bottom.set_xlabel("time")
        bottom.set_ylabel("|a / a_exact - 1|")
        bottom.legend(fontsize=6)
    save(fig, path)
