"""What a reader would trip over in a drawn figure, found from the figure itself, and the two repairs that
:func:`twoview.plotting.save` applies to every figure before writing it.

:func:`figure_problems` lists, after drawing the figure with its own renderer:

* tick labels of one axis whose text boxes overlap (each pair once), and legends that run off the figure or
  over another panel;
* a line drawn entirely under another (each of its points and segments within a pixel of the other's, and the
  upper one's line and markers at least as wide and as solid), where neither label says so ("equal", "hidden", "under", "same as");
* exact zeros lifted to :data:`FLOOR` on a log axis without the "exact 0" marker of :func:`mark_exact_zeros`, and
  values at or below zero on a log axis, which matplotlib leaves out without a word.

The repairs: :func:`mark_exact_zeros` draws a distinct marker on every exact zero lifted to the floor, with a
legend entry saying so; :func:`reveal_equal_series` draws the upper of two equal lines dashed (and its markers
smaller), its label saying which series it equals.
"""

from __future__ import annotations

import re

import numpy as np

FLOOR = 1e-18  # where twoview.plotting.floor_log draws an exact zero on a log axis
ZERO_GID = "exact-zero"
ZERO_LABEL = f"exact 0 (drawn at {FLOOR:g})"
SAYS_SO = ("equal", "hidden", "under", "same as", "exact 0")
_NO_LINE = ("None", "none", "", " ")
_NO_MARKER = (None, "None", "none", "", " ")


def renderer_of(fig):
    """The figure's renderer after a draw (the Agg canvas's, or the one any canvas lays out with)."""
    fig.draw_without_rendering()
    get = getattr(fig.canvas, "get_renderer", None)
    return get() if get is not None else fig._get_renderer()


def _axes_name(fig, ax) -> str:
    title = ax.get_title() or ax.get_ylabel() or ax.get_xlabel()
    k = fig.axes.index(ax) + 1
    return f"panel {k}" + (f" ({title!r})" if title else "")


def _label(artist) -> str:
    text = artist.get_label() or ""
    return "" if text.startswith("_") else text


# --- tick labels -----------------------------------------------------------------------------------------------

def _drawn_ticklabels(axis) -> list:
    """The tick labels the axis draws: inside the view interval, visible and not empty."""
    lo, hi = sorted(axis.get_view_interval())
    span = hi - lo
    out = []
    for ticks in (axis.get_major_ticks(len(axis.get_majorticklocs())),
                  axis.get_minor_ticks(len(axis.get_minorticklocs()))):
        for tick in ticks:
            loc = tick.get_loc()
            if loc is None or not (lo - 1e-9 * abs(span) <= loc <= hi + 1e-9 * abs(span)):
                continue
            for text in (tick.label1, tick.label2):
                if text.get_visible() and text.get_text().strip():
                    out.append(text)
    return out


def overlapping_tick_labels(fig, renderer, slack: float = 0.5) -> list[str]:
    """Pairs of tick labels of one axis whose boxes overlap by more than ``slack`` pixels both ways."""
    problems = []
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        for name, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
            texts = _drawn_ticklabels(axis)
            boxes = [t.get_window_extent(renderer) for t in texts]
            for i in range(len(boxes)):
                for j in range(i + 1, len(boxes)):
                    a, b = boxes[i], boxes[j]
                    w = min(a.x1, b.x1) - max(a.x0, b.x0)
                    h = min(a.y1, b.y1) - max(a.y0, b.y0)
                    if w > slack and h > slack:
                        problems.append(f"{_axes_name(fig, ax)}: {name} tick labels {texts[i].get_text()!r} and "
                                        f"{texts[j].get_text()!r} overlap ({w:.0f} x {h:.0f} px)")
    return problems


def _overlap(a, b) -> tuple[float, float]:
    return min(a.x1, b.x1) - max(a.x0, b.x0), min(a.y1, b.y1) - max(a.y0, b.y0)


def misplaced_legends(fig, renderer, slack: float = 2.0) -> list[str]:
    """Legends that run off the figure or over another panel."""
    problems = []
    whole = fig.bbox
    for ax in fig.axes:
        leg = ax.get_legend()
        if leg is None or not leg.get_visible():
            continue
        box = leg.get_window_extent(renderer)
        if (box.x0 < whole.x0 - slack or box.y0 < whole.y0 - slack or box.x1 > whole.x1 + slack
                or box.y1 > whole.y1 + slack):
            problems.append(f"{_axes_name(fig, ax)}: the legend runs off the figure")
        for other in fig.axes:
            if other is ax or not other.get_visible():
                continue
            w, h = _overlap(box, other.get_window_extent(renderer))
            if w > slack and h > slack:
                problems.append(f"{_axes_name(fig, ax)}: the legend lies over {_axes_name(fig, other)}")
    return problems


# --- series under series ---------------------------------------------------------------------------------------

def _has_line(line) -> bool:
    return line.get_linestyle() not in _NO_LINE and line.get_linewidth() > 0


def _has_marker(line) -> bool:
    return line.get_marker() not in _NO_MARKER and line.get_markersize() > 0


def _hollow(line) -> bool:
    face = line.get_markerfacecolor()
    return isinstance(face, str) and face.lower() == "none"


def covers(upper, lower) -> bool:
    """Whether ``upper``, drawn over the same points, hides every pixel of ``lower``: an opaque line at least as
    wide, solid or with the same dashes, and the same markers at least as large, filled or over hollow ones."""
    alpha = upper.get_alpha()
    if alpha is not None and alpha < 1:
        return False
    if _has_line(lower):
        if not _has_line(upper) or upper.get_linewidth() < lower.get_linewidth():
            return False
        if upper.get_linestyle() not in ("-", "solid", lower.get_linestyle()):
            return False
    if _has_marker(lower):
        if not _has_marker(upper) or upper.get_marker() != lower.get_marker():
            return False
        if upper.get_markersize() < lower.get_markersize() or (_hollow(upper) and not _hollow(lower)):
            return False
    return _has_line(lower) or _has_marker(lower)


def _pixels(line) -> np.ndarray | None:
    xy = np.ma.filled(np.ma.masked_invalid(np.column_stack([np.asarray(line.get_xdata(), float),
                                                            np.asarray(line.get_ydata(), float)])), np.nan)
    if not len(xy):
        return None
    with np.errstate(all="ignore"):
        return line.get_transform().transform(xy)


def _on_polyline(points: np.ndarray, path: np.ndarray, tol: float) -> bool:
    """Whether every point lies within ``tol`` pixels of the polyline ``path`` (its segments)."""
    a, b = path[:-1], path[1:]
    if not len(a):
        a = b = path
    d = b - a
    length2 = np.maximum(np.sum(d * d, axis=1), 1e-300)
    for chunk in np.array_split(points, max(1, len(points) * len(a) // 2_000_000 + 1)):
        u = np.clip(np.einsum("pmk,mk->pm", chunk[:, None, :] - a[None], d) / length2, 0.0, 1.0)
        nearest = a[None] + u[..., None] * d[None]
        if np.any(np.min(np.hypot(*(chunk[:, None, :] - nearest).transpose(2, 0, 1)), axis=1) > tol):
            return False
    return True


def _under(low: np.ndarray | None, up: np.ndarray | None, with_line: bool, tol: float = 1.0) -> bool:
    """Whether the points of ``low`` (pixels) all lie on those of ``up``, and, ``with_line``, its segments on
    ``up``'s polyline: the same points in the same order, or (for short series) any drawing that covers it, such
    as a series with one more point that repeats another."""
    if low is None or up is None:
        return False
    low, up = low[np.isfinite(low).all(axis=1)], up[np.isfinite(up).all(axis=1)]
    if not len(low) or not len(up):
        return False
    if low.shape == up.shape and np.max(np.abs(low - up)) <= tol:
        return True
    if len(low) * max(len(up), 1) > 4_000_000:
        return False  # long series: only the same points in the same order count
    vertex = np.min(np.hypot(*(low[:, None, :] - up[None]).transpose(2, 0, 1)), axis=1)
    if np.any(vertex > tol):
        return False
    if not with_line or len(low) < 2:
        return True
    t = np.linspace(0.0, 1.0, 9)[1:-1, None, None]
    samples = (low[:-1][None] + t * (low[1:] - low[:-1])[None]).reshape(-1, 2)
    return _on_polyline(samples, up, tol)


def _says_so(*lines) -> bool:
    return any(word in _label(line).lower() for line in lines for word in SAYS_SO)


def hidden_pairs(fig, renderer=None) -> list[tuple]:
    """(axes, lower, upper) for each line drawn entirely under a later (or higher) one."""
    if renderer is None:
        renderer = renderer_of(fig)
    out = []
    for ax in fig.axes:
        lines = [ln for ln in ax.get_lines() if ln.get_visible() and len(ln.get_xdata()) and ln.get_gid() != ZERO_GID]
        lines.sort(key=lambda ln: ln.get_zorder())  # stable: equal zorder keeps the drawing order
        pix = [_pixels(ln) for ln in lines]
        for i, low in enumerate(lines):
            for j in range(i + 1, len(lines)):
                if covers(lines[j], low) and _under(pix[i], pix[j], _has_line(low)):
                    out.append((ax, low, lines[j]))
                    break
    return out


def hidden_series(fig, renderer=None) -> list[str]:
    """Lines drawn entirely under another where neither label says so."""
    return [f"{_axes_name(fig, ax)}: series {_label(low) or '(unlabelled)'!r} is drawn entirely under "
            f"{_label(up) or '(unlabelled)'!r} (equal points, covering style) and neither label says so"
            for ax, low, up in hidden_pairs(fig, renderer) if not _says_so(low, up)]


# --- exact zeros -----------------------------------------------------------------------------------------------

def _data_lines(ax):
    return [ln for ln in ax.get_lines() if ln.get_transform() == ax.transData and len(ln.get_xdata())]


def _zero_points(line) -> np.ndarray:
    y = np.asarray(line.get_ydata(), float)
    return y == FLOOR


def unmarked_zeros(fig) -> list[str]:
    """On log y axes: floor values without the exact-zero marker, and values <= 0 that are not drawn at all."""
    problems = []
    for ax in fig.axes:
        if ax.get_yscale() != "log":
            continue
        marked = set()
        for ln in ax.get_lines():
            if ln.get_gid() == ZERO_GID:
                marked |= {float(x) for x in np.asarray(ln.get_xdata(), float)}
        for ln in _data_lines(ax):
            if ln.get_gid() == ZERO_GID:
                continue
            y = np.asarray(ln.get_ydata(), float)
            x = np.asarray(ln.get_xdata(), float)
            at = _zero_points(ln)
            if any(float(v) not in marked for v in x[at]):
                problems.append(f"{_axes_name(fig, ax)}: series {_label(ln) or '(unlabelled)'!r} draws "
                                f"{int(at.sum())} exact zeros at {FLOOR:g} without the exact-0 marker")
            if np.any(np.isfinite(y) & (y <= 0)):
                problems.append(f"{_axes_name(fig, ax)}: series {_label(ln) or '(unlabelled)'!r} has "
                                f"{int(np.sum(np.isfinite(y) & (y <= 0)))} values <= 0 that a log axis leaves out")
    return problems


def figure_problems(fig) -> list[str]:
    """Everything above, one line each; an empty list for a figure a reader can trust."""
    renderer = renderer_of(fig)
    return (overlapping_tick_labels(fig, renderer) + misplaced_legends(fig, renderer) + hidden_series(fig, renderer)
            + unmarked_zeros(fig))


# --- repairs ---------------------------------------------------------------------------------------------------

def _redo_legend(ax, renamed: dict, extra: list) -> None:
    """Rebuild ``ax``'s legend with the same entries (a renamed artist with its new style and label) and the
    ``extra`` handles; the font size, columns and place kept.  Without a legend, one of the extras alone."""
    leg = ax.get_legend()
    handles, labels = [], []
    if leg is not None:
        artists = {}
        for artist, text in zip(*ax.get_legend_handles_labels()):
            artists.setdefault(text, artist)
        for handle, text in zip(leg.legend_handles, (t.get_text() for t in leg.get_texts())):
            if text in renamed:
                handles.append(renamed[text])
                labels.append(_label(renamed[text]))
            else:
                handles.append(handle if text not in artists else artists[text])
                labels.append(text)
        size = leg.get_texts()[0].get_fontsize() if leg.get_texts() else 7
        kw = {"fontsize": size, "ncol": getattr(leg, "_ncols", 1), "loc": getattr(leg, "_loc", "best")}
    else:
        kw = {"fontsize": 7}
    if not handles and not extra:
        return
    ax.legend(handles + extra, labels + [_label(h) for h in extra], **kw)


def mark_exact_zeros(fig) -> int:
    """A downward triangle on each exact zero drawn at the floor of a log y axis, in its line's colour, and a
    legend entry "exact 0 (drawn at 1e-18)" on that axes; the number of points marked."""
    from matplotlib.lines import Line2D

    total = 0
    for ax in fig.axes:
        if ax.get_yscale() != "log":
            continue
        count = 0
        for ln in _data_lines(ax):
            if ln.get_gid() == ZERO_GID:
                continue
            at = _zero_points(ln)
            if at.any():
                x = np.asarray(ln.get_xdata(), float)[at]
                ax.plot(x, np.full(x.shape, FLOOR), ls="none", marker="v", ms=6, color=ln.get_color(),
                        gid=ZERO_GID, label="_exact zeros", zorder=ln.get_zorder() + 0.5, clip_on=False)
                count += int(at.sum())
        if count:
            proxy = Line2D([], [], ls="none", marker="v", ms=6, color="0.3", label=ZERO_LABEL)
            _redo_legend(ax, {}, [proxy])
            total += count
    return total


def _short_name(lower: str, upper: str, most: int = 24) -> str:
    """How an "equal to" names the lower series: its label if short, else what tells it from the upper one's (the
    words they share at the start and the end dropped), else "the line under it"."""
    if lower and len(lower) <= most:
        return lower
    a, b = re.split(r"(\W+)", lower), re.split(r"(\W+)", upper)
    start = 0
    while start < min(len(a), len(b)) and a[start] == b[start]:
        start += 1
    end = 0
    while end < min(len(a), len(b)) - start and a[-1 - end] == b[-1 - end]:
        end += 1
    core = "".join(a[start:len(a) - end]).strip(" ,:;/-")
    return core if core and len(core) <= most else "the line under it"


def reveal_equal_series(fig) -> int:
    """Each line hidden under an equal one (where no label says so) shows: the upper one is drawn dashed (dotted
    over a dashed one; markers alone stay without a line), its markers at 60 %, and its label gains "equal to
    LOWER" (no marker is added: it could cover a third series); the number of lines changed."""
    changed = 0
    for _ in range(4):  # a restyled line can leave a third equal one hidden: look again
        pairs = [(ax, low, up) for ax, low, up in hidden_pairs(fig) if not _says_so(low, up)]
        if not pairs:
            break
        changed += _reveal(pairs)
    return changed


def _reveal(pairs) -> int:
    for ax, low, up in pairs:
        old = _label(up)
        if _has_line(up):  # a series of markers alone gets no line
            up.set_linestyle(":" if low.get_linestyle() in ("--", "dashed") else "--")
        if _has_marker(up):
            up.set_markersize(0.6 * up.get_markersize())
        lower = _label(low)
        if old and "(equal to" not in old:
            up.set_label(f"{old} (equal to {_short_name(lower, old)})")
            if ax.get_legend() is not None:
                _redo_legend(ax, {old: up}, [])
        elif not old and lower and "(an equal series" not in lower:
            low.set_label(f"{lower} (an equal series dashed on top)")
            if ax.get_legend() is not None:
                _redo_legend(ax, {lower: low}, [])
    return len(pairs)
