"""Unit tests of the small analysis functions: Lyapunov growth fits, plateaus, the energy partition,
interpenetration, column measurements and the speed/accuracy trade.

Every expected number is derived in the test (closed forms, exact arithmetic or an independent
brute-force computation); each numeric assertion states its tolerance and where the number comes from.
"""

import math
import warnings

import numpy as np
import pytest

from twoview.analysis import column
from twoview.analysis.column import (column_height, density_profile, evaporated, front_speed, half_width,
                                     smoothed_density, voids)
from twoview.analysis.lyapunov import doubling_time, growth_rate
from twoview.analysis.mixing import interpenetration
from twoview.analysis.partition import MEAN_FIELD, partition_from_thermo
from twoview.analysis.series import PLATEAU_TAIL, plateau, plateau_window
from twoview.analysis.tradeoff import (ROUNDOFF_FLOOR, TARGETS, advice, crossover, fit_slope, pareto_front,
                                       summary_row)
from twoview.errors import InputError, ReadError

LN2 = math.log(2.0)


# ----------------------------------------------------------------------------------------------------
# lyapunov.growth_rate, doubling_time
# ----------------------------------------------------------------------------------------------------

def test_growth_rate_recovers_the_exponent_of_a_pure_exponential():
    lam, d0 = 3.7, 1e-14
    t = np.linspace(0.0, 10.0, 101)
    d = d0 * np.exp(lam * t)
    lo, hi = 1e-11, 1e-3
    out = growth_rate(t, d, lo, hi)
    # Independent brute force: d is increasing, so the window is the contiguous run lo <= d <= hi.
    inside = np.flatnonzero((d >= lo) & (d <= hi))
    assert np.all(np.diff(inside) == 1)
    i, j = inside[0], inside[-1]
    # ln d = ln d0 + lam t exactly (up to rounding of exp/log): slope lam to 1e-12 relative.
    assert out["rate"] == pytest.approx(lam, rel=1e-12)
    # A perfect line: residuals are rounding only, R^2 = 1 to 1e-12.
    assert out["r2"] == pytest.approx(1.0, abs=1e-12)
    # decades = log10(d_last / d_first) over the window (exact arithmetic on the constructed values, 1e-12).
    assert out["decades"] == pytest.approx(math.log10(d[j]) - math.log10(d[i]), abs=1e-12)
    # and that equals lam (t_j - t_i) / ln 10 by construction.
    assert out["decades"] == pytest.approx(lam * (t[j] - t[i]) / math.log(10.0), rel=1e-12)
    assert out["window"] == [t[i], t[j]]
    assert out["points"] == j - i + 1
    assert out["lo"] == lo and out["hi"] == hi


def test_growth_rate_window_bounds_are_inclusive_and_end_at_the_first_point_above_hi():
    # One decade per unit time: d = 1e-13 10^t for t = 0..9, then the curve falls back into the window.
    t = np.arange(13, dtype=float)
    d = 1e-13 * 10.0 ** t[:10]
    d = np.concatenate([d, d[[5, 6, 7]]])   # t = 10, 11, 12 fall back to 1e-8, 1e-7, 1e-6 (inside [lo, hi])
    lo, hi = d[2], d[8]                     # exactly equal to two samples: both ends must be kept (>=, <=)
    out = growth_rate(t, d, lo, hi)
    # Window: t = 2 .. 8 (7 points); t = 9 is above hi and the fall-back at t >= 10 must not extend it.
    assert out["window"] == [2.0, 8.0]
    assert out["points"] == 7
    # slope of ln d against t is ln 10 exactly by construction (tolerance 1e-12 relative, rounding only).
    assert out["rate"] == pytest.approx(math.log(10.0), rel=1e-12)
    assert out["r2"] == pytest.approx(1.0, abs=1e-12)
    # six decades from d[2] to d[8] (exact arithmetic, 1e-12).
    assert out["decades"] == pytest.approx(6.0, abs=1e-12)


def test_growth_rate_drops_points_below_lo_and_nonfinite_after_the_entry():
    lam = 0.9
    t = np.arange(10, dtype=float)
    d = 1e-10 * np.exp(lam * t)
    d[0] = 1e-13          # before the entry: below lo
    d[4] = 1e-13          # a dip below lo after the entry: dropped, the window goes on
    d[6] = np.nan         # not finite: dropped
    out = growth_rate(t, d, 1e-11, 1e-3)
    # Kept: t = 1, 2, 3, 5, 7, 8, 9 -- all on the exact exponential, so the slope is lam (1e-12 relative).
    assert out["points"] == 7
    assert out["window"] == [1.0, 9.0]
    assert out["rate"] == pytest.approx(lam, rel=1e-12)
    assert out["r2"] == pytest.approx(1.0, abs=1e-12)
    # span of the kept points: lam (9 - 1) / ln 10 decades (exact, 1e-12).
    assert out["decades"] == pytest.approx(lam * 8.0 / math.log(10.0), rel=1e-12)


def test_growth_rate_needs_three_points():
    t = np.arange(6, dtype=float)
    d = 1e-13 * 10.0 ** t  # 1e-13 .. 1e-8
    # exactly two points inside [d[1], d[2]]: None
    assert growth_rate(t, d, d[1], d[2]) is None
    # exactly three points: a fit, over t = 1..3
    out = growth_rate(t, d, d[1], d[3])
    assert out is not None and out["points"] == 3 and out["window"] == [1.0, 3.0]
    # three points pass lo <= d <= hi overall, but only two in the first contiguous phase: None
    d2 = np.array([1e-8, 1e-7, 1e-1, 1e-6, 1e-5])
    assert growth_rate(np.arange(5.0), d2, 1e-11, 1e-3) is None
    # nothing in the window at all
    assert growth_rate(t, d, 1.0, 2.0) is None


def test_growth_rate_r2_fails_for_a_power_law_over_six_decades():
    # d = c t^1 on t = 10^k, k uniform on [0, 6]: ln d = ln c + k ln 10 is linear in k, while t = 10^k is
    # exponential in k.  R^2 of the fit of ln d on t is corr(k, 10^k)^2, invariant to affine maps; for k
    # uniform on [0, K] with a = ln 10, dropping terms of order exp(-aK):
    #   cov(k, v) = e^{aK}/(aK) (K/2 - 1/a),  var v = e^{2aK}/(aK) (1/2 - 1/(aK)),  var k = K^2/12,
    #   R^2 = 12 (K/2 - 1/a)^2 / (K^2 (aK/2 - 1)) = 0.372 for K = 6
    # (121 samples instead of the continuum: within 0.01).  Most of the weight of t sits in the last points.
    k = np.linspace(0.0, 6.0, 121)
    t = 10.0 ** k
    d = 1e-10 * t  # 1e-10 .. 1e-4, inside the default window [1e-11, 1e-3]
    out = growth_rate(t, d)
    assert out["points"] == 121
    assert out["r2"] < 0.5  # the derivation gives ~0.37: clearly below the 0.9 a growth fit would need
    # Independent brute force: R^2 of a straight-line fit is the squared Pearson correlation (1e-9).
    assert out["r2"] == pytest.approx(np.corrcoef(t, np.log(d))[0, 1] ** 2, abs=1e-9)
    a, kk = math.log(10.0), 6.0
    assert out["r2"] == pytest.approx(12 * (kk / 2 - 1 / a) ** 2 / (kk**2 * (a * kk / 2 - 1)), abs=0.01)
    # six decades exactly (exact arithmetic, 1e-12)
    assert out["decades"] == pytest.approx(6.0, abs=1e-12)


def test_growth_rate_constant_distance_has_zero_r2():
    t = np.arange(10, dtype=float)
    out = growth_rate(t, np.full(10, 1e-6))
    # ln d has no spread: R^2 is defined as 0, slope 0 (rounding only, 1e-12), 0 decades.
    assert out["r2"] == 0.0
    assert out["rate"] == pytest.approx(0.0, abs=1e-12)
    assert out["decades"] == 0.0
    assert out["points"] == 10


def test_doubling_time():
    # ln 2 / lambda (exact arithmetic, 1e-15 relative)
    assert doubling_time(LN2) == pytest.approx(1.0, rel=1e-15)
    assert doubling_time(2.5) == pytest.approx(LN2 / 2.5, rel=1e-15)
    # no growth or decay: never doubles (and no division by zero behind the infinity)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert doubling_time(0.0) == math.inf
        assert doubling_time(-1.0) == math.inf


# ----------------------------------------------------------------------------------------------------
# series.plateau_window, plateau
# ----------------------------------------------------------------------------------------------------

# Asymmetric grid starting at 100: tail 0.25 puts the boundary at 100 + 0.75 * 20 = 115 (a grid point),
# tail 0.75 at 105 (between grid points), and forgetting t_first would put it at 15.
T_ASYM = 100.0 + np.array([0.0, 1.0, 2.0, 4.0, 7.0, 11.0, 15.0, 17.0, 20.0])


def test_plateau_window_step_at_the_boundary():
    y = np.where(T_ASYM >= 115.0, 1.0, 0.0)  # the step sits exactly on the tail-0.25 boundary
    assert PLATEAU_TAIL == 0.25
    win = plateau_window(T_ASYM)
    assert win.tolist() == [False] * 6 + [True] * 3
    out = plateau(T_ASYM, y)
    # post-step value exactly, and no spread, only if the boundary is 115 (exact arithmetic)
    assert out["mean"] == 1.0 and out["std"] == 0.0
    assert out["window"] == [115.0, 120.0]  # the boundary row itself is in (>=)
    assert out["rows"] == 3


def test_plateau_tail_three_quarters_differs():
    y = np.where(T_ASYM >= 115.0, 1.0, 0.0)
    out = plateau(T_ASYM, y, tail=0.75)
    # boundary 100 + 0.25 * 20 = 105: rows t = 107, 111, 115, 117, 120 with y = 0, 0, 1, 1, 1:
    # mean 3/5, population std sqrt(p (1 - p)) = sqrt(0.24) (Bernoulli closed form, 1e-12)
    assert out["rows"] == 5
    assert out["window"] == [107.0, 120.0]
    assert out["mean"] == pytest.approx(0.6, abs=1e-12)
    assert out["std"] == pytest.approx(math.sqrt(0.24), abs=1e-12)


def test_plateau_whole_run_with_tail_one():
    win = plateau_window(T_ASYM, 1.0)
    assert win.all()  # tail 1 is allowed and keeps the first row


def test_plateau_alternating_sequence_closed_forms():
    a, b = 3.0, 0.5
    # even count: t = 0..39, tail 0.5 -> boundary 19.5 -> rows 20..39 (20 rows), y = a +- b: mean a, std b
    t = np.arange(40, dtype=float)
    y = a + b * (-1.0) ** np.arange(40)
    out = plateau(t, y, 0.5)
    assert out["rows"] == 20
    assert out["mean"] == pytest.approx(a, abs=1e-12)   # closed form, rounding only
    assert out["std"] == pytest.approx(b, abs=1e-12)    # population std (ddof = 0) of +-b is b
    # odd count: t = 0..40, tail 0.5 -> boundary 20 -> rows 20..40 (21 rows), 11 of a + b and 10 of a - b:
    # mean a + b/n, variance b^2 (1 - 1/n^2)
    t = np.arange(41, dtype=float)
    y = a + b * (-1.0) ** np.arange(41)
    out = plateau(t, y, 0.5)
    n = 21
    assert out["rows"] == n
    assert out["mean"] == pytest.approx(a + b / n, abs=1e-12)
    assert out["std"] == pytest.approx(b * math.sqrt(1.0 - 1.0 / n**2), abs=1e-12)


@pytest.mark.parametrize("tail", [0.0, -0.25, 1.0 + 1e-12, 1.5, float("nan"), float("inf")])
def test_plateau_bad_tail_raises(tail):
    with pytest.raises(InputError):
        plateau_window(T_ASYM, tail)
    with pytest.raises(InputError):
        plateau(T_ASYM, np.zeros_like(T_ASYM), tail)


def test_plateau_empty_raises():
    with pytest.raises(InputError):
        plateau_window(np.array([]))
    with pytest.raises(InputError):
        plateau(np.array([]), np.array([]))


# ----------------------------------------------------------------------------------------------------
# partition.partition_from_thermo
# ----------------------------------------------------------------------------------------------------

def synthetic_thermo(n):
    """t = 0..100; before t = 75 K/N ramps 0 -> 1.2 with Phi/N = 2 - K/N; from t = 75 on (26 rows)
    K/N = 1.5 + 0.1 (-1)^k and Phi/N = 0.5 - 0.1 (-1)^k, so E/N = 2 throughout."""
    t = np.arange(101, dtype=float)
    k_n = np.where(t < 75, 1.2 * t / 75.0, 1.5 + 0.1 * (-1.0) ** (t - 75))
    p_n = np.where(t < 75, 2.0 - k_n, 0.5 - 0.1 * (-1.0) ** (t - 75))
    ke, pe = n * k_n, n * p_n
    return {"step": np.arange(101) * 10, "time": t, "ke": ke, "pe": pe, "etotal": ke + pe}, k_n, p_n


def test_partition_columns_and_plateaus():
    n = 50
    th, k_n, p_n = synthetic_thermo(n)
    out = partition_from_thermo(th, n)
    # per-particle columns: the constructed K/N, Phi/N and E/N = etotal/N (rounding of n * x / n, 1e-13)
    np.testing.assert_allclose(out["ke_per_particle"], k_n, rtol=0, atol=1e-13)
    np.testing.assert_allclose(out["pe_per_particle"], p_n, rtol=0, atol=1e-13)
    np.testing.assert_allclose(out["e_per_particle"], th["etotal"] / n, rtol=0, atol=1e-13)
    np.testing.assert_array_equal(out["time"], th["time"])
    assert out["n_particles"] == n and out["tail"] == 0.25
    pl = out["plateau"]
    # window t >= 0 + 0.75 * 100 = 75: 26 rows, an even count of +-0.1 alternations (closed form, 1e-12)
    assert pl["window"] == [75.0, 100.0] and pl["rows"] == 26
    assert pl["ke_per_particle"]["mean"] == pytest.approx(1.5, abs=1e-12)
    assert pl["ke_per_particle"]["std"] == pytest.approx(0.1, abs=1e-12)
    assert pl["pe_per_particle"]["mean"] == pytest.approx(0.5, abs=1e-12)
    assert pl["pe_per_particle"]["std"] == pytest.approx(0.1, abs=1e-12)
    assert pl["e_per_particle"]["mean"] == pytest.approx(2.0, abs=1e-12)
    assert pl["e_per_particle"]["std"] == pytest.approx(0.0, abs=1e-12)  # K + Phi is constant by construction


def test_partition_other_tail():
    n = 8
    th, k_n, _ = synthetic_thermo(n)
    out = partition_from_thermo(th, n, tail=0.5)
    # window t >= 50: 51 rows; K/N there is 1.2 t / 75 for t = 50..74 and 1.5 +- 0.1 for t = 75..100
    # (independent brute-force mean over the constructed values, 1e-12)
    assert out["plateau"]["window"] == [50.0, 100.0] and out["plateau"]["rows"] == 51
    assert out["plateau"]["ke_per_particle"]["mean"] == pytest.approx(np.mean(k_n[50:]), abs=1e-12)
    assert out["tail"] == 0.5


def test_partition_errors():
    th, _, _ = synthetic_thermo(4)
    with pytest.raises(InputError):
        partition_from_thermo(th, 4, tail=0.0)
    empty = {k: np.array([]) for k in ("step", "time", "ke", "pe", "etotal")}
    with pytest.raises(ReadError):
        partition_from_thermo(empty, 4)


def test_mean_field_record_is_hoovers_section_iii():
    # Mean-field Lucy fluid: Phi/N = rho/2 and E/N = 2 fixed.  Expanded state rho = 1: Phi/N = 1/2,
    # K/N = 2 - 1/2 = 3/2.  Compressed start rho = 4: Phi/N = 2, K/N = 0.  (exact arithmetic)
    th, _, _ = synthetic_thermo(3)
    mf = partition_from_thermo(th, 3)["mean_field"]
    assert mf is MEAN_FIELD
    e = 2.0
    for state, rho in ((mf, 1.0), (mf["initial"], 4.0)):
        assert state["rho"] == rho
        assert state["pe_per_particle"] == rho / 2
        assert state["ke_per_particle"] == e - rho / 2
        assert state["e_per_particle"] == e
    assert (mf["ke_per_particle"], mf["pe_per_particle"], mf["e_per_particle"]) == (1.5, 0.5, 2.0)


# ----------------------------------------------------------------------------------------------------
# mixing.interpenetration
# ----------------------------------------------------------------------------------------------------

def hmix_bits(f):
    """H(f) / ln 2 for the test's own reference."""
    return -sum(p * math.log(p) for p in (f, 1 - f) if p > 0) / LN2


BOX = dict(lo=(0.0, 0.0), hi=(4.0, 4.0), h=1.0)  # 4 x 4 cells of side 1


def test_interpenetration_separate_cells_is_zero():
    x = np.array([[0.5, 0.5], [0.7, 0.2], [2.5, 3.5], [2.2, 3.9]])
    labels = np.array([1, 1, 2, 2])
    assert interpenetration(x, labels, **BOX) == pytest.approx(0.0, abs=1e-15)  # each cell pure: H = 0


def test_interpenetration_equal_mass_in_every_cell_is_one():
    x = np.array([[0.5, 0.5], [0.6, 0.6],                          # cell (0, 0): one of each
                  [1.5, 2.5], [1.2, 2.2], [1.8, 2.8], [1.4, 2.1],  # cell (1, 2): two of each
                  [3.5, 3.5], [3.2, 3.4]])                         # cell (3, 3): masses 3 and 3
    labels = np.array([1, 2, 1, 1, 2, 2, 1, 2])
    m = np.array([1, 1, 1, 1, 1, 1, 3, 3], float)
    # f = 1/2 in every occupied cell: H(1/2) / ln 2 = 1 (exact up to rounding, 1e-14)
    assert interpenetration(x, labels, **BOX, masses=m) == pytest.approx(1.0, abs=1e-14)


def test_interpenetration_single_cell_quarter():
    # One cell, f = 1/4: H = (1/4) ln 4 + (3/4) ln(4/3) = 2 ln 2 - (3/4) ln 3, so I = 2 - (3/4) log2 3 = 0.8113
    expected = 2.0 - 0.75 * math.log2(3.0)
    assert expected == pytest.approx(hmix_bits(0.25), abs=1e-15)
    x = np.array([[0.1, 0.1], [0.5, 0.5], [0.9, 0.9], [0.3, 0.7]])
    labels = np.array([1, 1, 1, 2])
    assert interpenetration(x, labels, **BOX) == pytest.approx(expected, abs=1e-14)  # closed form


def test_interpenetration_masses_weight_the_fractions():
    x = np.array([[0.2, 0.2], [0.8, 0.8]])
    labels = np.array([1, 2])
    # unweighted: f = 1/2 -> 1; label-1 particle three times heavier: f = 1/4 -> 2 - (3/4) log2 3
    assert interpenetration(x, labels, **BOX) == pytest.approx(1.0, abs=1e-14)
    assert interpenetration(x, labels, **BOX, masses=[3.0, 1.0]) == pytest.approx(2.0 - 0.75 * math.log2(3.0),
                                                                                  abs=1e-14)
    # heavy label-2 particle instead: f = 3/4, H symmetric -> same value
    assert interpenetration(x, labels, **BOX, masses=[1.0, 3.0]) == pytest.approx(2.0 - 0.75 * math.log2(3.0),
                                                                                  abs=1e-14)


def test_interpenetration_is_mass_weighted_over_cells():
    # cell (0,0): 3 of label 1 and 1 of label 2 (M = 4, f = 1/4); cell (2,2): one of each (M = 2, f = 1/2):
    # I = (4 H(1/4) + 2 H(1/2)) / (6 ln 2) = (4 (2 - 0.75 log2 3) + 2) / 6  (an unweighted cell mean would differ)
    x = np.array([[0.1, 0.1], [0.5, 0.5], [0.9, 0.9], [0.3, 0.7], [2.5, 2.5], [2.4, 2.6]])
    labels = np.array([1, 1, 1, 2, 1, 2])
    expected = (4 * (2.0 - 0.75 * math.log2(3.0)) + 2.0) / 6.0
    assert interpenetration(x, labels, **BOX) == pytest.approx(expected, abs=1e-14)


def test_interpenetration_cell_count_is_rounded():
    y = 0.5
    # L = 4, h = 4/2.6: round(2.6) = 3 cells (edges 4/3, 8/3); floor gives 2 (edge 2), 4 cells an edge at 2.
    # Particles at 1.8 and 2.2 share a cell only with 3 cells -> I = 1 (exact); otherwise 0.
    x = np.array([[1.8, y], [2.2, y]])
    assert interpenetration(x, [1, 2], (0, 0), (4, 4), 4 / 2.6) == pytest.approx(1.0, abs=1e-14)
    # h = 4/2.4: round(2.4) = 2 cells (edge 2); ceil gives 3 (edge 4/3).  1.2 and 1.5 share a cell only with 2.
    x = np.array([[1.2, y], [1.5, y]])
    assert interpenetration(x, [1, 2], (0, 0), (4, 4), 4 / 2.4) == pytest.approx(1.0, abs=1e-14)
    # and with h = 1 (4 cells, edge at 1.333 not present: edges 1, 2, 3) they do share cell 1 ...
    assert interpenetration(x, [1, 2], (0, 0), (4, 4), 1.0) == pytest.approx(1.0, abs=1e-14)
    # ... while 1.8 and 2.2 do not
    x = np.array([[1.8, y], [2.2, y]])
    assert interpenetration(x, [1, 2], (0, 0), (4, 4), 1.0) == pytest.approx(0.0, abs=1e-15)
    # h larger than the box: at least one cell, so everything mixes
    x = np.array([[0.5, 0.5], [3.5, 3.5]])
    assert interpenetration(x, [1, 2], (0, 0), (4, 4), 10.0) == pytest.approx(1.0, abs=1e-14)


def test_interpenetration_wraps_positions_into_the_periodic_box():
    lo, hi = (-2.0, -1.0), (2.0, 3.0)  # L = 4 on each axis, 4 x 4 cells
    base = np.array([[-1.5, -0.5], [-1.5, -0.5], [-1.5, -0.5]])
    labels = [1, 2, 2]  # f = 2/3: H(2/3)/ln 2 = log2 3 - 2/3 = 0.918
    expected = math.log2(3.0) - 2.0 / 3.0
    assert expected == pytest.approx(hmix_bits(2 / 3), abs=1e-15)
    assert interpenetration(base, labels, lo, hi, 1.0) == pytest.approx(expected, abs=1e-14)
    # the same particles shifted by whole box lengths (and one exactly on hi, which wraps to lo)
    shifted = base + np.array([[0.0, 0.0], [4.0, 0.0], [-4.0, 8.0]])
    assert interpenetration(shifted, labels, lo, hi, 1.0) == pytest.approx(expected, abs=1e-14)
    on_hi = np.array([[-2.0, -1.0], [2.0, 3.0]])  # lo corner and hi corner: the same cell after wrapping
    assert interpenetration(on_hi, [1, 2], lo, hi, 1.0) == pytest.approx(1.0, abs=1e-14)
    # a hair below lo wraps to the top cell; np.mod(-1e-17, 4) rounds to 4.0 exactly, which must still land
    # in the last cell (index 3), next to a particle at 3.9
    x = np.array([[-1e-17, 0.5], [3.9, 0.5]])
    assert np.mod(-1e-17, 4.0) == 4.0
    assert interpenetration(x, [1, 2], (0, 0), (4, 4), 1.0) == pytest.approx(1.0, abs=1e-14)


def test_interpenetration_non_square_grid_keeps_cells_apart():
    # 4 x 2 cells; label 1 in cell (2, 0), label 2 in cell (0, 1).  A flat index that mixed up the axes
    # (i + j * ny = 2 for both) would merge them.
    x = np.array([[2.5, 0.5], [0.5, 1.5]])
    assert interpenetration(x, [1, 2], (0, 0), (4, 2), 1.0) == pytest.approx(0.0, abs=1e-15)
    # and two particles in cell (1, 1) vs (3, 0) likewise; a mixed cell (3, 1) gives the mass-weighted mean
    x = np.array([[1.5, 1.5], [3.5, 0.5], [3.5, 1.5], [3.6, 1.6]])
    # cells: (1,1) pure 1, (3,0) pure 2, (3,1) one of each: I = (1*0 + 1*0 + 2*1) / 4 = 1/2 (exact)
    assert interpenetration(x, [1, 2, 1, 2], (0, 0), (4, 2), 1.0) == pytest.approx(0.5, abs=1e-14)


# ----------------------------------------------------------------------------------------------------
# column: density_profile, column_height, half_width, front_speed, smoothed_density, voids, evaporated
# ----------------------------------------------------------------------------------------------------

def rows_of(counts, width):
    """Particles in slabs: row r holds counts[r] particles at y = r + 0.5, evenly spread across the width."""
    pts = [((k + 0.5) * width / c, r + 0.5) for r, c in enumerate(counts) for k in range(c)]
    return np.array(pts, float)


def square_lattice(nx, ny):
    """Filled square lattice of spacing 1 (number density 1) at (i + 0.5, j + 0.5)."""
    return np.stack(np.meshgrid(np.arange(nx) + 0.5, np.arange(ny) + 0.5, indexing="ij"), -1).reshape(-1, 2)


def test_density_profile_counts_per_area():
    x = square_lattice(10, 8)
    yc, rho = density_profile(x, 10.0)
    # slabs [0,1) .. [7,8], 10 particles each over width 10, height 1: density 1 (exact)
    np.testing.assert_array_equal(yc, np.arange(8) + 0.5)
    np.testing.assert_array_equal(rho, np.ones(8))
    # dy = 0.5 with rows at y = k + 0.3 (top 7.3): edges 0, 0.5, .., 7.5 -> 15 slabs; row k falls in
    # [k, k + 0.5), so slabs alternate 10 / (10 * 0.5) = 2 and 0, starting and ending with 2 (exact)
    x3 = x - [0.0, 0.2]
    yc, rho = density_profile(x3, 10.0, dy=0.5)
    np.testing.assert_allclose(yc, np.arange(15) * 0.5 + 0.25, atol=1e-12)
    np.testing.assert_array_equal(rho, np.tile([2.0, 0.0], 8)[:15])
    # width 5 doubles the density (exact)
    assert density_profile(x, 5.0)[1].tolist() == [2.0] * 8


def test_density_profile_top_row_on_a_slab_edge():
    # rows of 10 at y = 0, 1, .., 8: with half-open slabs [k, k+1) each slab holds one row -> 9 slabs of
    # density 1 (exact), and the column height is the top of slab 8 = 9
    x = np.stack(np.meshgrid(np.arange(10) + 0.5, np.arange(9.0), indexing="ij"), -1).reshape(-1, 2)
    yc, rho = density_profile(x, 10.0)
    assert rho.tolist() == [1.0] * 9  # actual: eight slabs, the last at 2.0
    assert column_height(x, 10.0)[0] == 9.0


def test_column_height_uses_the_lower_third_for_the_bulk():
    # 10 slabs (W = 10).  Lower third (10 // 3 = 3 slabs): 10, 12, 12 -> median 12 -> bulk 1.2, half 0.6.
    # Slab 8 holds 5 (0.5): below 0.6, so the highest dense slab is slab 6 -> height 7.
    # A lower-half bulk (10, 12, 12, 8, 8 -> 1.0) or the whole median (0.9) would keep slab 8 -> height 9.
    x = rows_of([10, 12, 12, 8, 8, 10, 10, 3, 5, 1], 10.0)
    height, bulk = column_height(x, 10.0)
    assert bulk == pytest.approx(1.2, abs=1e-12)  # 12 / (10 * 1)
    assert height == 7.0                           # top of slab 6, [6, 7]


def test_column_height_is_the_highest_slab_at_or_above_half_the_bulk():
    # Bulk 1.0 (lower third 10, 10, 10); slab 7 holds 4 (0.4 < 0.5) but slab 8 holds exactly 5 (= half the
    # bulk, kept by >=) -> height is the top of slab 8 = 9, even with a thin slab below it.
    x = rows_of([10, 10, 10, 10, 10, 10, 10, 4, 5, 1], 10.0)
    height, bulk = column_height(x, 10.0)
    assert bulk == 1.0
    assert height == 9.0
    # with slab 8 at 4 too, the highest dense slab is slab 6: height 7
    height, _ = column_height(rows_of([10, 10, 10, 10, 10, 10, 10, 4, 4, 1], 10.0), 10.0)
    assert height == 7.0


def test_half_width_is_half_the_1_to_99_percentile_range():
    rng = np.random.default_rng(1)
    xs = rng.permutation(np.arange(101.0))
    x = np.column_stack([xs, rng.uniform(-1e3, 1e3, 101)])  # y must not matter
    # linear-interpolated percentiles of 0..100: p1 = 1, p99 = 99 -> (99 - 1) / 2 = 49 (exact)
    assert half_width(x) == pytest.approx(49.0, abs=1e-12)


def test_front_speed_fits_from_the_second_frame():
    t = np.array([0.0, 1.0, 2.0, 3.0, 5.0])
    w = 3.0 + 2.0 * t
    w[0] = 100.0  # the release frame, off the line: must be left out
    # slope of the exact line through frames 1.. (exact arithmetic, 1e-12)
    assert front_speed({"time": t, "half_width": w}) == pytest.approx(2.0, abs=1e-12)
    # three frames: the line through the last two
    assert front_speed({"time": t[:3], "half_width": w[:3]}) == pytest.approx(2.0, abs=1e-12)
    assert front_speed({"time": t[:2], "half_width": w[:2]}) is None
    assert front_speed({"time": t[:0], "half_width": w[:0]}) is None


def test_smoothed_density_single_particle_and_bulk():
    # one particle: grid = extent 0 plus a margin h + cell on each side = 5 / 0.5 = 10 cells per axis;
    # the particle's cell holds w(0) = C_2 / h^2 = 5 / (pi h^2) (Lucy's 2D normalisation, exact, 1e-14)
    rho = smoothed_density(np.array([[3.0, -7.0]]))
    assert rho.shape == (10, 10)
    assert rho.max() == pytest.approx(5.0 / (math.pi * 4.0), abs=1e-14)
    # Riemann sum over cells of 0.5 of a unit-integral kernel of range 2: 1 to well under 2 %
    assert rho.sum() * 0.25 == pytest.approx(1.0, abs=0.02)
    # a unit lattice (density 1): far from its edges the smoothed density is 1 to a few percent (lattice
    # sampling of a C^2 kernel spanning 2 spacings; 5 % is generous, 0.5 x or 2 x bugs fail)
    rho = smoothed_density(square_lattice(30, 30))
    inner = rho[15:-15, 15:-15]
    assert np.all(np.abs(inner - 1.0) < 0.05)


def r_bounds_area(r, pad=1.0):
    """Area bounds pi (R - pad)^2 .. pi (R + pad)^2 for a hole of radius R cut from a unit lattice."""
    return math.pi * (r - pad) ** 2, math.pi * (r + pad) ** 2


# Where the 0.5-bulk contour of a round hole lies.  Removing lattice points closer than R to the centre removes
# ~pi R^2 points (Gauss circle count), each standing for a unit cell: the continuum hole has radius R.  For a
# straight edge a symmetric kernel gives exactly half the bulk on the edge; the curvature of a hole of radius R
# raises it by (1/2R) int w(s) s^2 ds = 0.24/(2R) ~ 0.015 (R = 8, h = 2) against a gradient int w ds = 4/(pi h)
# = 0.64, moving the contour in by ~0.02.  Binning positions onto cells of 0.5 moves points by up to 0.35 and the
# lattice-sum ripple (a few %) shifts the contour by a few hundredths, and the area is counted in cells of 0.25.
# So R' = R within a few tenths; we allow |R' - R| <= 1 (area within pi (R +- 1)^2), generous but a factor 2 in
# the cell area, a threshold of bulk instead of half the bulk, or a hole of radius R - h would fail.


def test_voids_filled_lattice_has_none():
    out = voids(square_lattice(40, 40), 1.0)
    assert out == {"count": 0, "area": 0.0}  # the only low region is the vacuum margin around the grid


def test_voids_one_round_hole():
    r = 8.0
    x = square_lattice(40, 40)
    x = x[np.hypot(*(x - 20.0).T) >= r]
    out = voids(x, 1.0)
    assert out["count"] == 1
    lo, hi = r_bounds_area(r)
    assert lo < out["area"] < hi  # pi (R +- 1)^2: see the derivation above


def test_voids_two_separated_holes():
    r = 5.0
    x = square_lattice(40, 40)
    keep = (np.hypot(*(x - [10.0, 20.0]).T) >= r) & (np.hypot(*(x - [30.0, 20.0]).T) >= r)
    out = voids(x[keep], 1.0)
    assert out["count"] == 2
    lo, hi = r_bounds_area(r)
    assert 2 * lo < out["area"] < 2 * hi


def test_voids_hole_open_to_the_outside_is_not_a_void_but_a_thin_wall_keeps_it():
    # The grid extends h + cell = 2.5 beyond the particles, so its outer ring always has zero density and is
    # low; a low region is discarded only if it connects to that ring.
    x = square_lattice(40, 40)
    # Hole of radius 6 centred at x = 6: it cuts through the column's left face (lattice points at x = 0.5,
    # |y - 20| < 2.4 are removed), so the hole merges with the outside vacuum: no void.
    open_hole = x[np.hypot(*(x - [6.0, 20.0]).T) >= 6.0]
    assert voids(open_hole, 1.0)["count"] == 0
    # Centred at x = 6.5 the hole touches the face but leaves the single row x = 0.5 standing (distance
    # sqrt(36 + 0.25) > 6 from the centre).  A row of unit-spaced particles smooths to int w ds = 4/(pi h) = 0.64
    # > 0.5 on its line, so it seals the hole: it counts as one void of about pi R^2.
    walled = x[np.hypot(*(x - [6.5, 20.0]).T) >= 6.0]
    out = voids(walled, 1.0)
    assert out["count"] == 1
    lo, hi = r_bounds_area(6.0)
    assert lo < out["area"] < hi


def test_voids_smooth_at_range_2_on_cells_of_half(monkeypatch):
    # the module's stated resolution: Lucy's weight of range 2 on cells of 0.5 (module docstring)
    seen = []
    monkeypatch.setattr(column, "smoothed_density", lambda x, h, cell: seen.append((h, cell)) or np.ones((5, 5)))
    voids(np.zeros((1, 2)), 1.0)
    assert seen == [(2.0, 0.5)]


def test_voids_single_vacancy_is_not_a_void():
    # Removing one particle lowers the smoothed density at its site by w(0) = 5/(pi h^2) = 0.40 (h = 2): the
    # site keeps ~0.6 of the bulk (lattice ripple a few %), above one half.
    x = square_lattice(30, 30)
    x = x[np.hypot(*(x - 15.5).T) > 0.1]
    assert len(x) == 899
    assert voids(x, 1.0) == {"count": 0, "area": 0.0}


def fake_density(monkeypatch, rho):
    monkeypatch.setattr(column, "smoothed_density", lambda x, h, cell: np.asarray(rho, float))


def test_voids_threshold_minimum_size_and_edge_on_a_given_density(monkeypatch):
    rho = np.ones((9, 9))
    rho[2, 2:4] = 0.49      # two cells below half the bulk, inside: a void of 2 cells
    rho[5, 5] = 0.49        # one cell: smaller than 2 cells, ignored
    rho[5, 2] = 0.5         # exactly half the bulk: not low (<)
    rho[0, 6] = rho[1, 6] = 0.0  # low but touching the grid edge: the outside, ignored
    rho[7, 1] = rho[6, 2] = 0.1  # diagonal neighbours are not connected (4-connectivity): two 1-cell regions
    rho[4:6, 8] = 0.0            # 2-cell regions on each of the other three sides of the grid: ignored
    rho[8, 4:6] = 0.0
    rho[3, 0:2] = 0.0
    fake_density(monkeypatch, rho)
    out = voids(np.zeros((1, 2)), 1.0, cell=0.5)
    # one void of 2 cells of 0.5 x 0.5: area 0.5 (exact)
    assert out == {"count": 1, "area": 0.5}
    out = voids(np.zeros((1, 2)), 1.0, cell=1.0)
    assert out == {"count": 1, "area": 2.0}  # 2 cells of area 1
    # bulk 2 lifts the threshold to 1.0: the 0.5 cell at (5, 2) is now low and joins its neighbour (6, 2):
    # voids (2,2)-(2,3) and (5,2)-(6,2), 2 + 2 cells of 0.25 (exact).  (At bulk 1 a <= threshold would have
    # made that pair already.)
    out = voids(np.zeros((1, 2)), 2.0, cell=0.5)
    assert out == {"count": 2, "area": 1.0}
    # and with bulk 2.1 every cell (1.0 < 1.05) is low and the whole grid touches the edge: nothing
    assert voids(np.zeros((1, 2)), 2.1, cell=0.5) == {"count": 0, "area": 0.0}


def test_voids_sums_areas_of_several_regions(monkeypatch):
    rho = np.ones((10, 10))
    rho[2:4, 2:4] = 0.0   # 4 cells
    rho[6, 3:6] = 0.2     # 3 cells
    fake_density(monkeypatch, rho)
    # 2 voids, area (4 + 3) cells x 0.25 = 1.75 (exact)
    assert voids(np.zeros((1, 2)), 1.0) == {"count": 2, "area": 1.75}


def test_evaporated_counts_isolated_particles():
    lattice = square_lattice(20, 20)  # spacing 1 < 1.5: one cluster
    assert evaporated(lattice) == 0
    far = np.array([[-5.0, -5.0], [30.0, 30.0], [-5.0, 12.0]])  # > 1.5 from the lattice and from each other
    assert evaporated(np.vstack([lattice, far])) == 3
    # a detached dimer (1.0 apart) far away: both are outside the largest cluster
    dimer = np.array([[40.0, 40.0], [41.0, 40.0]])
    assert evaporated(np.vstack([lattice, far, dimer])) == 5


def test_evaporated_bond_length_is_one_and_a_half():
    lattice = square_lattice(20, 20)  # left column at x = 0.5
    near = np.array([[0.5 - 1.49, 10.5]])   # 1.49 from (0.5, 10.5): bonded
    away = np.array([[0.5 - 1.51, 5.5]])    # 1.51: evaporated
    exact = np.array([[20.0 - 0.5 + 1.5, 15.5]])  # exactly 1.5 from (19.5, 15.5): "closer than 1.5" is strict
    assert evaporated(np.vstack([lattice, near])) == 0
    assert evaporated(np.vstack([lattice, away])) == 1
    assert evaporated(np.vstack([lattice, exact])) == 1
    assert evaporated(np.vstack([lattice, near, away, exact])) == 2


# ----------------------------------------------------------------------------------------------------
# tradeoff: fit_slope, pareto_front, crossover, advice, summary_row
# ----------------------------------------------------------------------------------------------------

def test_fit_slope_power_law():
    dt = np.array([0.1, 0.05, 0.025, 0.0125])
    err = 3.0 * dt**4
    s, c, used = fit_slope(dt, err, [100, 200, 400, 800])
    # log10 err = log10 3 + 4 log10 dt exactly (rounding only, 1e-10)
    assert s == pytest.approx(4.0, abs=1e-10)
    assert c == pytest.approx(math.log10(3.0), abs=1e-10)
    assert used == dt.tolist()
    # the sign of the error does not matter (|err|)
    assert fit_slope(dt, -err, [100, 200, 400, 800])[0] == pytest.approx(4.0, abs=1e-10)


def test_fit_slope_leaves_out_the_rounding_floor():
    dt = np.array([0.1, 0.05, 0.025, 0.0125, 0.00625])
    steps = np.array([100, 200, 400, 800, 1600], float)
    err = 2.0 * dt**2
    err[3] = ROUNDOFF_FLOOR * steps[3]         # exactly at the floor: left out (strict >)
    err[4] = 0.5 * ROUNDOFF_FLOOR * steps[4]   # below the floor: left out
    s, c, used = fit_slope(dt, err, steps)
    assert used == dt[:3].tolist()
    assert s == pytest.approx(2.0, abs=1e-10) and c == pytest.approx(math.log10(2.0), abs=1e-10)
    # a point just above the floor (steps x 1e-15 x 1.5) counts, and pulls the slope away from 2
    err[3] = 1.5 * ROUNDOFF_FLOOR * steps[3]
    s, _, used = fit_slope(dt, err, steps)
    assert len(used) == 4 and s > 3.0  # the tiny point steepens the fit far beyond 2
    # nan and inf are not usable points
    for bad in (np.nan, np.inf):
        err2 = 2.0 * dt**2
        err2[0] = bad
        s, _, used = fit_slope(dt, err2, steps)
        assert used == dt[1:].tolist() and s == pytest.approx(2.0, abs=1e-10)


def test_fit_slope_needs_two_points():
    dt = [0.1, 0.05, 0.025]
    steps = [10, 20, 40]
    assert fit_slope(dt, [1e-3, 1e-20, 1e-20], steps) is None
    out = fit_slope(dt, [1e-3, 1e-4, 1e-20], steps)
    # two points: the line through them, slope log10(1e-3/1e-4) / log10(0.1/0.05) = 1 / log10 2 (1e-10)
    assert out[0] == pytest.approx(1.0 / math.log10(2.0), abs=1e-10)
    assert out[2] == [0.1, 0.05]


def row(fe, err, engine="reference", integrator="verlet", status="ok", steps=None, wall=1.0, dt=0.01,
        time=10.0, key="err"):
    return {"engine": engine, "integrator": integrator, "dt": dt, "steps": fe if steps is None else steps,
            "time": time, "force_evaluations": fe, "wall_seconds": wall, "status": status, key: err}


def test_pareto_front_against_brute_force():
    rng = np.random.default_rng(7)
    n = 40
    costs = rng.permutation(np.arange(100, 100 + 13 * n, 13))
    errs = 10.0 ** rng.uniform(-10, -1, n)
    status = np.where(rng.uniform(size=n) < 0.15, "unstable", "ok")
    rows = [row(int(c), float(e), status=str(s)) for c, e, s in zip(costs, errs, status)]
    rows[3]["err"] = None
    # brute force: a usable row is on the front if no other usable row is at most as costly and at most as wrong
    ok = [i for i, r in enumerate(rows) if r["status"] == "ok" and r["err"] is not None]
    expected = [i for i in ok if not any(j != i and rows[j]["force_evaluations"] <= rows[i]["force_evaluations"]
                                         and rows[j]["err"] <= rows[i]["err"] for j in ok)]
    expected.sort(key=lambda i: rows[i]["force_evaluations"])
    got = pareto_front(rows, "err")
    assert got == expected
    assert len(got) >= 3  # the random set has a non-trivial front


def test_pareto_front_ties_and_exclusions():
    rows = [row(200, 1e-3),            # 0: beaten by 2 (same cost, smaller error)
            row(400, 1e-3),            # 1: costs more for the same error as 2: not on the front
            row(200, 1e-4),            # 2: front
            row(100, 1e-2),            # 3: front (cheapest)
            row(50, 1e-9, status="unstable"),  # 4: failed runs do not count
            row(800, 1e-6),            # 5: front
            row(60, None),             # 6: no error measured
            row(300, 1e-4),            # 7: same error as 2 at a higher cost: not on the front (strict <)
            row(200, 1e-4)]            # 8: an exact duplicate of 2: only the first is kept
    assert pareto_front(rows, "err") == [3, 2, 5]


def crossover_rows():
    # reference/verlet: err = 1e2 F^-2; reference/rk4: err = 1e6 F^-4 (steps = F/4).
    # Crossing: 1e2 F^-2 = 1e6 F^-4 -> F^2 = 1e4 -> F = 100, err = 1e2 / 1e4 = 1e-2 (by hand).
    rows = [row(f, 1e2 * f**-2.0) for f in (200, 1000, 5000)]
    rows += [row(f, 1e6 * f**-4.0, integrator="rk4", steps=f // 4) for f in (400, 1000, 4000, 8000)]
    # (F = 8000: err = 2.4e-10, above its floor 1e-15 x 2000 = 2e-12, so it is used -- and lies on the line.)
    # Distractors, all off the lines, that would spoil the fits if they were used:
    rows += [row(20000, ROUNDOFF_FLOOR * 5000, integrator="rk4", steps=5000),   # exactly at the floor
             row(40000, 0.5 * ROUNDOFF_FLOOR * 10000, integrator="rk4", steps=10000),  # below the floor
             row(3000, 0.5, integrator="rk4", status="unstable"),    # failed
             row(3000, 0.5, integrator="verlet", status="unstable"),
             row(3000, 0.5, integrator="verlet", engine="lammps"),   # another engine
             row(3000, 0.5, integrator="rk4", engine="lammps"),
             row(500, None, integrator="verlet"),                    # no measurement
             row(700, 0.0, integrator="verlet")]                     # zero error: left out
    return rows


def test_crossover_of_two_power_laws():
    out = crossover(crossover_rows(), "err")
    assert out["force_evaluations"] == pytest.approx(100.0, rel=1e-9)   # by hand, above (exact lines: 1e-9)
    assert out["error"] == pytest.approx(1e-2, rel=1e-9)
    assert out["fits"]["verlet"]["slope"] == pytest.approx(-2.0, abs=1e-10)
    assert out["fits"]["verlet"]["intercept"] == pytest.approx(2.0, abs=1e-10)
    assert out["fits"]["rk4"]["slope"] == pytest.approx(-4.0, abs=1e-10)
    assert out["fits"]["rk4"]["intercept"] == pytest.approx(6.0, abs=1e-10)
    assert "err" in out["meaning"]


def test_crossover_other_engine_and_none_cases():
    # lammps: verlet err = 10 F^-1, rk4 err = 1e4 F^-3: 10/F = 1e4/F^3 -> F^2 = 1e3 -> F = 10^1.5,
    # err = 10^(1 - 1.5) = 10^-0.5 (by hand)
    rows = [row(f, 10.0 / f, engine="lammps") for f in (10, 100, 1000)]
    rows += [row(f, 1e4 / f**3, engine="lammps", integrator="rk4", steps=f // 4) for f in (20, 40, 200)]
    out = crossover(rows, "err", engine="lammps")
    assert out["force_evaluations"] == pytest.approx(10**1.5, rel=1e-9)
    assert out["error"] == pytest.approx(10**-0.5, rel=1e-9)
    assert crossover(rows, "err") is None  # no reference rows
    # two points per method are enough for a line each: the same crossing
    two = [r for r in rows if r["force_evaluations"] in (10, 1000, 20, 200)]
    assert len(two) == 4
    assert crossover(two, "err", engine="lammps")["force_evaluations"] == pytest.approx(10**1.5, rel=1e-9)
    # one rk4 point only: no fit
    assert crossover(rows[:4], "err", engine="lammps") is None
    # parallel lines never cross
    par = [row(f, 1.0 / f**2) for f in (10, 100)] + [row(f, 1e-2 / f**2, integrator="rk4", steps=f) for f in (10, 100)]
    assert crossover(par, "err") is None


def test_advice_picks_the_cheapest_run_meeting_each_target():
    assert TARGETS == (1e-3, 1e-6, 1e-9)
    rows = [row(1000, 5e-4, wall=2.0, dt=0.01),
            row(900, 1e-3, wall=1.5, dt=0.02, integrator="rk4"),        # exactly at 1e-3: meets it, cheapest
            row(5000, 1e-7, wall=5.0, dt=0.002),
            row(4000, 9.876e-7, wall=3.0, dt=0.004, engine="lammps"),   # cheapest for 1e-6
            row(20, 1e-12, wall=0.1, status="unstable"),                # failed: ignored
            row(10, None, wall=0.01)]                                   # not measured: ignored
    out = advice(rows, "err", "energy error")
    assert out == [
        "for energy error below 0.001, use reference/rk4 at dt = 0.02: measured 0.001, 1.5 s and 900 force "
        "evaluations over t = 10",
        "for energy error below 1e-06, use lammps/verlet at dt = 0.004: measured 9.9e-07, 3 s and 4000 force "
        "evaluations over t = 10",
        "for energy error below 1e-09: no run in this study reached it",
    ]


def test_advice_cost_is_wall_time():
    # the run with fewer force evaluations but more wall time loses: "cheapest" is measured in seconds
    rows = [row(100, 1e-4, wall=9.0, dt=0.1), row(10000, 1e-4, wall=1.0, dt=0.001)]
    assert "dt = 0.001" in advice(rows, "err", "e")[0]
    assert all("no run" in line for line in advice([], "err", "e"))


def test_summary_row():
    summary = {"engine": "reference", "integrator": "rk4", "dt": 0.005, "steps": 2000, "time": 10.0,
               "energy": {"max_abs_rel_error": 3e-9, "drift": 1e-10}, "wall_seconds": 4.2,
               "force_evaluations": 8000, "status": "ok", "scene": "ignored"}
    out = summary_row(summary, label="a", dt_scale=2)
    assert out == {"engine": "reference", "integrator": "rk4", "dt": 0.005, "steps": 2000, "time": 10.0,
                   "max_abs_rel_error": 3e-9, "wall_seconds": 4.2, "force_evaluations": 8000, "status": "ok",
                   "label": "a", "dt_scale": 2}
