"""Figures a reader can trust: no overlapping tick labels, no series hidden under another without a word, exact
zeros marked on log axes (twoview.plotting_review), on hand-made figures and on every figure of the validation
reports (each figure checked as it is written, after twoview.plotting.save's repairs and layout)."""

from __future__ import annotations

import contextlib
import io

import numpy as np
import pytest
from matplotlib.figure import Figure

from twoview import plotting
from twoview.plotting_review import (FLOOR, ZERO_LABEL, covers, figure_problems, hidden_series, mark_exact_zeros,
                                     overlapping_tick_labels, renderer_of, reveal_equal_series, unmarked_zeros)


def _fig(w=4.0, h=3.0):
    fig = Figure(figsize=(w, h))
    return fig, fig.subplots()


# --- the checker on figures made to fail -----------------------------------------------------------------------

def test_overlapping_tick_labels_are_reported_and_spaced_ones_are_not():
    fig, ax = _fig(3.0, 2.5)
    ax.set_xticks(range(4))
    ax.set_xticklabels(["reference-verlet", "lammps-verlet", "lammps-np2", "reference-rk4"])
    problems = overlapping_tick_labels(fig, renderer_of(fig))
    # four labels about 90 px wide each on a ~230 px axis: every neighbour pair overlaps (3 pairs), no others
    assert len(problems) == 3 and all("x tick labels" in p for p in problems), problems
    ax.set_xticklabels(["a", "b", "c", "d"])
    assert overlapping_tick_labels(fig, renderer_of(fig)) == []


def test_a_series_hidden_under_an_equal_one_is_reported_unless_a_label_says_so():
    t = np.linspace(0.0, 1.0, 40)
    fig, ax = _fig()
    ax.semilogy(t, np.exp(t), "o-", label="reference/verlet")
    ax.semilogy(t, np.exp(t) * (1 + 1e-12), "o-", label="lammps/verlet")  # equal to the eye
    problems = hidden_series(fig)
    assert len(problems) == 1 and "'reference/verlet' is drawn entirely under 'lammps/verlet'" in problems[0]
    ax.get_lines()[1].set_label("lammps/verlet (equal to reference/verlet)")
    assert hidden_series(fig) == []
    # not hidden: a dashed line over a solid one, a thinner one on top, different data, smaller markers on top
    for style in ({"ls": "--"}, {"lw": 0.5}, {"ms": 3.0}):
        fig, ax = _fig()
        ax.plot(t, t, "o-", lw=1.5, ms=6, label="a")
        ax.plot(t, t, **{"marker": "o", "ls": "-", "lw": 1.5, "ms": 6, "label": "b", **style})
        assert hidden_series(fig) == [], style
    fig, ax = _fig()
    ax.plot(t, t, label="a")
    ax.plot(t, t + 0.1, label="b")
    assert hidden_series(fig) == []


def test_covers_is_about_style():
    fig, ax = _fig()
    solid, = ax.plot([0, 1], [0, 1], "-", lw=2)
    thin, = ax.plot([0, 1], [0, 1], "-", lw=1)
    hollow, = ax.plot([0, 1], [0, 1], "o", mfc="none", ms=6)
    filled, = ax.plot([0, 1], [0, 1], "o", ms=6)
    assert covers(solid, thin) and not covers(thin, solid)
    assert covers(filled, hollow) and not covers(hollow, filled)  # a filled face shows through a hollow ring
    assert not covers(solid, hollow)  # a line does not hide markers


def test_exact_zeros_at_the_floor_are_reported_until_marked():
    t = np.linspace(0.0, 1.0, 11)
    d = np.where(t < 0.45, 0.0, 1e-3 * t)  # five exact zeros: t = 0, 0.1, ..., 0.4
    fig, ax = _fig()
    ax.semilogy(t, plotting.floor_log(d), label="max |dx|")
    ax.legend()
    problems = unmarked_zeros(fig)
    assert len(problems) == 1 and "5 exact zeros" in problems[0]
    assert mark_exact_zeros(fig) == 5
    assert unmarked_zeros(fig) == []
    assert ZERO_LABEL in [x.get_text() for x in ax.get_legend().get_texts()]
    assert "max |dx|" in [x.get_text() for x in ax.get_legend().get_texts()]  # the old entries kept
    # a value below zero on a log axis is left out by matplotlib: said too
    fig, ax = _fig()
    ax.semilogy([0, 1, 2], [1.0, -1.0, 2.0])
    assert any("values <= 0" in p for p in unmarked_zeros(fig))


def test_floor_log_lifts_only_exact_zeros():
    # |x| as it is, except 0 -> the floor: a tiny non-zero value is not drawn (or marked) as a zero
    assert list(plotting.floor_log([0.0, -2.0, 1e-30])) == [FLOOR, 2.0, 1e-30]


def test_save_reveals_an_equal_series_and_marks_zeros(tmp_path):
    t = np.linspace(0.0, 1.0, 30)
    fig, ax = _fig(6, 4)
    ax.semilogy(t, plotting.floor_log(np.where(t < 0.2, 0, t)), "o-", label="reference/verlet")
    ax.semilogy(t, plotting.floor_log(np.where(t < 0.2, 0, t)), "o-", label="lammps/verlet")
    ax.legend(fontsize=8)
    assert figure_problems(fig)  # hidden and unmarked before save
    seen = {}
    real = Figure.savefig

    def checking(self, *a, **k):
        seen["problems"] = figure_problems(self)
        return real(self, *a, **k)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Figure, "savefig", checking)
        plotting.save(fig, tmp_path / "f.png")
    assert seen["problems"] == []
    labels = [x.get_text() for x in ax.get_legend().get_texts()]
    assert "lammps/verlet (equal to reference/verlet)" in labels and ZERO_LABEL in labels
    assert ax.get_legend().get_texts()[0].get_fontsize() == 8


def test_penetration_wave_speed_panel_labels_do_not_overlap(tmp_path):
    from twoview.plotting_penetration import wave_figure

    # the labels twoview.scenes.penetration gives the four wave runs of validation/penetration.toml
    fronts = {}
    for k, label in enumerate(("p-wave reference", "p-wave lammps", "s-wave reference", "s-wave lammps")):
        t = np.linspace(0.0, 4.0, 12)
        fronts[label] = {"t": t, "x_peak": 5.0 + (2.0 + k) * t, "used": t > 1.0, "c": 2.0 + k, "c_err": 0.01,
                         "x0": 5.0}
    seen = []
    real = Figure.savefig

    def checking(self, *a, **k):
        seen.append(figure_problems(self))
        return real(self, *a, **k)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Figure, "savefig", checking)
        wave_figure(fronts, tmp_path / "w.png", exact={k: 2.0 + n + 0.01 for n, k in enumerate(fronts)})
    assert seen == [[]]


def test_hydrostatic_excluded_layers_are_visibly_lighter(tmp_path):
    """The layers left out of the hydrostatic check are drawn in an opaque lighter tint (no alpha: the 20 particles
    of a lattice row sit at one depth, and 20 dots at alpha 0.25 add up to an opaque one) and a shaded band."""
    from twoview.plotting_spam_column import hydrostatic_figure

    s = np.repeat(np.linspace(0.0, 20.0, 32), 20)
    rho = (2 + np.sqrt(1 + 6 * s / 32)) / 3
    bulk = (s > 3.0) & (s < 17.0)
    captured = []
    real = Figure.savefig

    def keep(self, *a, **k):
        captured.append(self)
        return real(self, *a, **k)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Figure, "savefig", keep)
        hydrostatic_figure(tmp_path / "h.png", {"640": {"s": s, "rho": rho + 1e-3, "rho_exact": rho, "bulk": bulk,
                                                        "max_abs": 1e-3}})
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = captured[0]
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    img = np.asarray(canvas.buffer_rgba())[..., :3].astype(float) / 255.0
    ax = fig.axes[1]

    def drawn(mask):  # the mean grey level of the pixels at the dots' centres, as rendered
        pts = ax.transData.transform(np.column_stack([s[mask], np.full(mask.sum(), 1e-3)]))
        return float(np.mean([img[int(round(img.shape[0] - y)), int(round(x))] for x, y in pts]))

    # measured before the change: excluded 0.39, bulk 0.43 (twenty dots at alpha 0.25 are opaque); now 0.75, 0.43
    assert drawn(~bulk) >= drawn(bulk) + 0.25
    assert any("excluded" in p.get_label() for p in ax.patches)  # the band, named in the legend


# --- every figure of the validation reports ---------------------------------------------------------------------

FAST = ("chain", "heat-conduction", "sph-gas")
SLOW = ("md-column", "spam-free-expansion", "free-expansion", "penetration", "shock-tube", "spam-column")


def _report_figures(scene: str, out) -> dict:
    """figure file name -> its problems, for every figure ``twoview validate SCENE --quick`` writes."""
    from twoview.workflows.validate import validate

    found = {}
    real = Figure.savefig

    def checking(self, path, *a, **k):
        found[str(path).rsplit("/", 1)[-1]] = figure_problems(self)
        return real(self, path, *a, **k)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Figure, "savefig", checking)
        with contextlib.redirect_stderr(io.StringIO()):
            record = validate(scene, out / scene, progress=False, quick=True)
    assert len(found) == len(record["figures"]), (sorted(found), record["figures"])
    return found


@pytest.mark.parametrize("scene", [*FAST, *(pytest.param(s, marks=pytest.mark.slow) for s in SLOW)])
def test_no_report_figure_has_overlapping_labels_hidden_series_or_unmarked_zeros(scene, tmp_path):
    found = _report_figures(scene, tmp_path)
    bad = {name: p for name, p in found.items() if p}
    assert not bad, bad


def test_a_series_with_a_repeated_point_is_still_hidden():
    # chain's Fig. 5 shape: lammps/verlet has the six dt of reference/verlet and the 2-rank run again at dt = 0.04,
    # the same point; drawn first, every point and segment of it lies under reference/verlet
    x = np.array([320, 640, 1280, 2560, 5120, 10240], float)
    y = 1e-3 * (320 / x) ** 2
    fig, ax = _fig()
    ax.loglog(np.append(x, 2560), np.append(y, y[3]), "o-", ms=4, label="lammps/verlet")
    ax.loglog(x, y, "o-", ms=4, label="reference/verlet")
    problems = hidden_series(fig)
    assert len(problems) == 1 and "'lammps/verlet' is drawn entirely under 'reference/verlet'" in problems[0]
    # one point off the upper line: visible
    fig, ax = _fig()
    ax.loglog(np.append(x, 2560), np.append(y, 10 * y[3]), "o-", ms=4, label="lammps/verlet")
    ax.loglog(x, y, "o-", ms=4, label="reference/verlet")
    assert hidden_series(fig) == []


def test_a_legend_over_another_panel_is_reported():
    fig = Figure(figsize=(6, 3))
    left, right = fig.subplots(1, 2)
    left.plot([0, 1], [0, 1], label="a label long enough to run across into the next panel and beyond it")
    left.legend(loc="upper left")
    problems = figure_problems(fig)
    assert any("the legend lies over panel 2" in p for p in problems), problems
    left.legend(["a"], loc="upper left")
    assert figure_problems(fig) == []


def test_spam_column_step_for_step_marks_and_explains_the_release(tmp_path):
    """The energy difference of spam-column's step-for-step figure jumps at the release: a dashed line there, and
    a caption that gives the jump as measured and says why (two energy accounts, positions still equal)."""
    from twoview.scenes.spam_column import _step_for_step_caption

    t = np.arange(51) * 0.05  # 20 damped steps, the release at t = 1, 30 free steps (validation/spam-column.toml)
    de = np.where(t < 1.0 - 1e-9, 1e-4 * t, 1.24)
    series = {"frame_time": t, "position_difference": np.full(t.shape, 2e-12), "velocity_difference": t * 0,
              "thermo_time": t, "energy_difference": de}
    caption = _step_for_step_caption(series, 1.0)
    # the largest difference before the release is 1e-4 * 0.95; after it 1.24, constant (varies by 0)
    assert "jumps at the release from 9.5e-05 to 1.24" in caption and "max |dx| 2e-12" in caption
    assert "internal energy e" in caption and "adiabat" in caption
    captured = []
    real = Figure.savefig

    def keep(self, *a, **k):
        captured.append((self, figure_problems(self)))
        return real(self, *a, **k)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Figure, "savefig", keep)
        plotting.comparison_figure(tmp_path / "s.png", series, ("reference/verlet", "lammps/verlet"),
                                   events=[(1.0, "release, t = 1")])
    fig, problems = captured[0]
    assert problems == []
    for ax in fig.axes:
        marks = [ln for ln in ax.get_lines() if ln.get_label() == "release, t = 1"]
        assert len(marks) == 1 and list(marks[0].get_xdata()) == [1.0, 1.0]


def test_equal_marker_series_stay_markers_when_revealed():
    t = np.linspace(0.0, 1.0, 20)
    fig, ax = _fig()
    ax.plot(t, t, "o", ms=5, mfc="none", label="reference")
    ax.plot(t, t, "o", ms=5, label="lammps")  # filled over hollow, the same size: hides it
    assert len(hidden_series(fig)) == 1
    assert reveal_equal_series(fig) == 1
    up = ax.get_lines()[1]
    assert up.get_linestyle() == "None" and up.get_markersize() == pytest.approx(3.0)  # 60 %, still no line
    assert hidden_series(fig) == [] and up.get_label() == "lammps (equal to reference)"


def test_a_third_equal_line_is_revealed_too():
    # penetration's wave figure: per engine a fitted line (solid) and an exact-speed line (black dashed, thinner)
    # that agree to the pixel, for two engines with equal fits: restyling one line must not leave another hidden
    t = np.linspace(1.5, 4.0, 12)
    fig, ax = _fig()
    for _ in ("reference", "lammps"):
        ax.plot(t, 5.6 * t, "-", color="C0", lw=1)
        ax.plot(t, 5.6 * t, "k--", lw=0.8)
    assert hidden_series(fig)
    reveal_equal_series(fig)
    assert hidden_series(fig) == []
