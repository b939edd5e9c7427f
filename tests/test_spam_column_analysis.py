"""SPAM column measures (Hoover 2007, section VI): expected values from hand derivations and brute-force sums."""

from __future__ import annotations

import math

import numpy as np
import pytest

from twoview.analysis.spam_column import (area_fraction, frame_pressure_maps, hydrostatic_deviation, mask_overlap,
                                          pressure_grid, string_measure, summation_density)
from twoview.plotting_spam_column import fig10_figure, hydrostatic_figure
from twoview.trajio import write_frame


def lucy(r, h):
    """Lucy's 2D weight written out: 5/(pi h^2) (1 - 6q^2 + 8q^3 - 3q^4) for q = r/h < 1."""
    q = np.asarray(r, float) / h
    return np.where(q < 1.0, 5.0 / (math.pi * h * h) * (1 - 6 * q**2 + 8 * q**3 - 3 * q**4), 0.0)


def square_lattice(nx, ny, a, origin=(0.0, 0.0)):
    gx, gy = np.meshgrid(origin[0] + a * (np.arange(nx) + 0.5), origin[1] + a * (np.arange(ny) + 0.5))
    return np.column_stack([gx.ravel(), gy.ravel()])


def brute_density_at(points, x, m, h, box=None):
    """sum_j m w(|p - x_j|) over every particle and, on a periodic box (Lx, Ly), its images within one box."""
    shifts = [(0.0, 0.0)] if box is None else [(i * box[0], j * box[1]) for i in (-1, 0, 1) for j in (-1, 0, 1)]
    out = np.zeros(len(points))
    for sx, sy in shifts:
        d = points[:, None, :] - (x[None, :, :] + np.array([sx, sy]))
        out += m * lucy(np.sqrt((d**2).sum(axis=2)), h).sum(axis=1)
    return out


# Summation density --------------------------------------------------------------------------------------------

def test_summation_density_periodic_lattice_equals_double_loop():
    # 8 x 8 square lattice of spacing 1 in a periodic 8 x 8 box, h = 2.5 < 4 (half the box): each particle sees
    # its partners through at most one image.  A plain double loop over particles and the 9 image boxes, self
    # term (w(0) = 5/(pi h^2)) included, must give the same density.
    m, h, box = 1.0, 2.5, (8.0, 8.0)
    x = square_lattice(8, 8, 1.0)
    rho = summation_density(x, m, h, [0, 0], box, (True, True))
    expected = np.zeros(len(x))
    for i in range(len(x)):
        for j in range(len(x)):
            for sx in (-8.0, 0.0, 8.0):
                for sy in (-8.0, 0.0, 8.0):
                    r = math.hypot(x[i, 0] - x[j, 0] - sx, x[i, 1] - x[j, 1] - sy)
                    expected[i] += m * float(lucy(r, h))
    assert np.allclose(rho, expected, rtol=0, atol=1e-13)
    # Every site of a perfect periodic lattice is equivalent, and the lattice sum approximates the continuum
    # integral of m w over area 1 per particle, i.e. 1, to a fraction of a percent at h = 2.5 spacings.
    assert np.ptp(rho) < 1e-13
    assert abs(rho[0] - 1.0) < 0.02


def test_summation_density_open_random_set_and_3d_box_vectors():
    # Open box: brute force without images; frame-style 3-vectors for lo, hi, periodic use the first two axes.
    rng = np.random.default_rng(3)
    x = rng.uniform(0, 6, (60, 2))
    m, h = 0.7, 1.8
    rho = summation_density(x, m, h, [0, 0, -0.5], [6, 6, 0.5], (False, False, True))
    assert np.allclose(rho, brute_density_at(x, x, m, h), rtol=0, atol=1e-13)


# Hydrostatic deviation ----------------------------------------------------------------------------------------

def mass_above_test(s, g):
    """Int_0^s rho ds' with rho = (2 + sqrt(1 + 6 g s'))/3: (2/3) s + ((1 + 6 g s)^(3/2) - 1) / (27 g)."""
    return 2.0 * s / 3.0 + ((1.0 + 6.0 * g * s) ** 1.5 - 1.0) / (27.0 * g)


def depth_for_mass(mu, g):
    """Bisection on mass_above_test(s) = mu; rho >= 1 so the root lies in [0, mu]."""
    lo, hi = 0.0, mu
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mass_above_test(mid, g) < mu:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def exact_rho(s, g):
    return (2.0 + np.sqrt(1.0 + 6.0 * g * np.asarray(s, float))) / 3.0


def row_column(n=10, rows=30, m=1.0, width=10.0, g=0.02):
    """Rows of n particles, each row carrying n m / width per width; row k centred at the depth carrying
    (k + 1/2) n m / width.  Returns x, the row depths, the total depth and the row index of each particle."""
    per_row = n * m / width
    depth = depth_for_mass(rows * per_row, g)
    s_rows = np.array([depth_for_mass((k + 0.5) * per_row, g) for k in range(rows)])
    xs = (np.arange(n) + 0.5) * width / n
    x = np.array([[xi, depth - s] for s in s_rows for xi in xs])
    row = np.repeat(np.arange(rows), n)
    return x, s_rows, depth, row


def test_hydrostatic_deviation_vanishes_on_the_exact_column():
    g, m, width, h = 0.02, 1.0, 10.0, 1.5
    x, s_rows, depth, row = row_column(g=g, m=m, width=width)
    rho = exact_rho(s_rows[row], g)
    res = hydrostatic_deviation(x, rho, m, g, width, h, floor=0.0, exclude=2.0)
    assert res["max_abs"] < 1e-12 and res["rms"] < 1e-12 and res["max_rel"] < 1e-12
    assert np.allclose(res["s"], s_rows[row], rtol=0, atol=1e-10)
    # The exact column's bottom is at the floor, so each particle's exact height D - s is its own height.
    assert np.allclose(res["y_exact"], x[:, 1], rtol=0, atol=1e-10)
    assert res["depth"] == pytest.approx(depth, abs=1e-10)
    # Bulk: rows at least 2 h = 3 below the top and above the floor, counted here from the row depths.
    bulk_rows = (s_rows >= 3.0) & (depth - s_rows >= 3.0)
    assert res["n_bulk"] == 10 * int(bulk_rows.sum())
    assert np.array_equal(res["bulk"], bulk_rows[row])


def test_hydrostatic_deviation_one_particle_per_row_uses_count_above_plus_half():
    # One particle per unit width: the k-th from the top has k particles above, mass (k + 1/2) m / width.
    g, m, width = 0.05, 1.0, 1.0
    x, s_rows, _, row = row_column(n=1, rows=40, m=m, width=width, g=g)
    res = hydrostatic_deviation(x, exact_rho(s_rows[row], g), m, g, width, h=2.0)
    assert res["max_abs"] < 1e-12
    assert np.allclose(res["mu"], (np.arange(40) + 0.5) * m / width, rtol=0, atol=1e-12)


def test_hydrostatic_deviation_sees_a_perturbed_bulk_particle_and_ignores_excluded_layers():
    g, m, width, h = 0.02, 1.0, 10.0, 1.5
    x, s_rows, depth, row = row_column(g=g, m=m, width=width)
    rho = exact_rho(s_rows[row], g)
    base = hydrostatic_deviation(x, rho, m, g, width, h)
    k = 15 * 10 + 3  # row 15 lies mid-column, deep inside the bulk
    assert base["bulk"][k]
    bumped = rho.copy()
    bumped[k] += 0.01
    res = hydrostatic_deviation(x, bumped, m, g, width, h)
    assert res["max_abs"] == pytest.approx(0.01, abs=1e-12)
    assert res["rms"] == pytest.approx(0.01 / math.sqrt(res["n_bulk"]), abs=1e-12)
    assert res["max_rel"] == pytest.approx(0.01 / rho[k], abs=1e-12)
    # Top row (depth s_0 < 3) and bottom row (D - s < 3) are excluded: a large error there does not count.
    outer = rho.copy()
    outer[row == 0] -= 0.3
    outer[row == 29] += 0.3
    assert not base["bulk"][row == 0].any() and not base["bulk"][row == 29].any()
    assert hydrostatic_deviation(x, outer, m, g, width, h)["max_abs"] < 1e-12
    # With no exclusion they are in, and the error is 0.3.
    assert hydrostatic_deviation(x, outer, m, g, width, h, exclude=0.0)["max_abs"] == pytest.approx(0.3, abs=1e-12)


def test_hydrostatic_deviation_scattered_rows_layer_restores_the_row_level():
    # Rows whose heights scatter by up to 1e-3: ranking one by one spreads a row of 10 over mass 1 per width,
    # so the exact density moves by up to g * (9/2) (m/width) / (3 rho^2 - 2 rho) against the density at the
    # particle's own height: 0.009 at the top (rho = 1), 0.0034 at the floor (D = 25, rho = (2 + 2)/3).  Spreading
    # each particle over a slab 1 high (more than the scatter, less than twice the row spacing 1/rho >= 3/4)
    # makes the mass above linear in height inside the row: errors of order g * 1e-3.
    g, m, width, h = 0.02, 1.0, 10.0, 1.5
    x, s_rows, depth, row = row_column(g=g, m=m, width=width)
    x[:, 1] += np.random.default_rng(1).uniform(-1e-3, 1e-3, len(x))
    rho = exact_rho(depth - x[:, 1], g)
    ranked = hydrostatic_deviation(x, rho, m, g, width, h)
    assert ranked["max_abs"] > 5.5e-3
    spacing = np.diff(s_rows)
    assert 0.75 < spacing.min() and spacing.max() < 1.0  # one row carries mass 1 per width at density 1 to 4/3
    layered = hydrostatic_deviation(x, rho, m, g, width, h, layer=1.0)
    assert layered["max_abs"] < 5e-5


# Pressure grid ------------------------------------------------------------------------------------------------

def test_pressure_grid_stress_free_lattice_is_inside_with_zero_pressure():
    # 24 x 24 lattice of spacing 1 (density 1) and rho_j = 1 exactly: P_j = 0, so P_g = 0 exactly.  Away from the
    # lattice edge (more than h) the interpolated density is the lattice sum, within 2% of 1 at h = 3.
    x = square_lattice(24, 24, 1.0)
    h = 3.0
    grid = pressure_grid(x, np.ones(len(x)), 1.0, h, (4.0, 20.0, 4.0, 20.0), (16, 16))
    assert grid["rho"].shape == (16, 16) and grid["xc"][0] == pytest.approx(4.5) and grid["yc"][-1] == 19.5
    assert np.all(grid["P"] == 0.0)
    assert grid["inside"].all() and not grid["positive"].any() and not grid["tensile"].any()
    assert np.abs(grid["rho"] - 1.0).max() < 0.02
    # The summation densities of the same lattice (periodic box 24 x 24) give P_g = P_j rho_g / rho_j for the
    # common P_j: the lattice sum's small error, not zero.
    rho = summation_density(x, 1.0, h, [0, 0], [24, 24], (True, True))
    p_j = rho[0] ** 3 - rho[0] ** 2
    grid = pressure_grid(x, rho, 1.0, h, (4.0, 20.0, 4.0, 20.0), (16, 16))
    assert np.allclose(grid["P"], p_j * grid["rho"] / rho[0], rtol=1e-12, atol=1e-15)
    assert np.abs(grid["P"]).max() < 0.03


def test_pressure_grid_compressed_lattice_and_periodic_images():
    # Density 1.2: spacing sqrt(1/1.2), rho_j = 1.2, P_j = 1.2^3 - 1.2^2 = 0.288.  Then
    # P_g = sum_j (m/rho_j) P_j w = 0.288 rho_g / 1.2, with rho_g the lattice sum (brute force with images).
    a = math.sqrt(1.0 / 1.2)
    n, h = 20, 2.5
    box = (n * a, n * a)
    x = square_lattice(n, n, a)
    rho = np.full(len(x), 1.2)
    window, cells = (0.0, box[0], 0.0, box[1]), (9, 7)
    grid = pressure_grid(x, rho, 1.0, h, window, cells, lo=[0, 0], hi=box, periodic=(True, True))
    gx, gy = np.meshgrid(grid["xc"], grid["yc"])
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    expected = brute_density_at(pts, x, 1.0, h, box).reshape(7, 9)
    assert np.allclose(grid["rho"], expected, rtol=0, atol=1e-12)
    assert np.allclose(grid["P"], 0.288 * expected / 1.2, rtol=0, atol=1e-12)
    assert np.abs(grid["P"] / 0.288 - 1.0).max() < 0.02  # the lattice sum's accuracy at h ~ 2.7 spacings
    assert grid["positive"].all()
    # Without the images, the window's edge cells (half a cell, 0.6, from the lattice's edge, h = 2.5) lose the
    # partners across the boundary: several percent of the density.
    open_grid = pressure_grid(x, rho, 1.0, h, window, cells)
    assert np.all(open_grid["rho"][:, 0] < expected[:, 0] - 0.05)
    # A window reaching a box beyond the periodic one sees the same periodic material.
    shifted = pressure_grid(x, rho, 1.0, h, (box[0], 2 * box[0], 0.0, box[1]), cells, lo=[0, 0], hi=box,
                            periodic=(True, True))
    assert np.allclose(shifted["rho"], expected, rtol=0, atol=1e-12)


def test_pressure_grid_tension_compression_and_vacuum():
    # Left half stretched (rho_j = 0.9, P = 0.729 - 0.81 = -0.081), right half compressed (1.2, P = 0.288), a
    # 20 x 20 patch in a larger window: cells more than h from the interface take one sign; cells more than h
    # outside the patch are vacuum (rho_g = 0).
    x = square_lattice(20, 20, 1.0)
    rho = np.where(x[:, 0] < 10.0, 0.9, 1.2)
    grid = pressure_grid(x, rho, 1.0, 2.0, (-10.0, 30.0, -10.0, 30.0), (40, 40))
    xc, yc = np.meshgrid(grid["xc"], grid["yc"])
    core = (yc > 3) & (yc < 17)
    assert grid["tensile"][core & (xc > 3) & (xc < 7)].all()
    assert grid["positive"][core & (xc > 13) & (xc < 17)].all()
    far = (xc < -2.5) | (xc > 22.5) | (yc < -2.5) | (yc > 22.5)
    assert np.all(grid["rho"][far] == 0.0) and not grid["inside"][far].any()
    assert not (grid["positive"] & grid["tensile"]).any()
    assert np.array_equal(grid["positive"] | grid["tensile"], grid["inside"] & (grid["P"] != 0))


def test_pressure_grid_is_fast_enough_for_fig10_sizes():
    # 10240 particles at spacing 1 and h = 3 onto 200 x 200 cells.
    import time

    x = square_lattice(128, 80, 1.0)
    rho = np.full(len(x), 1.05)
    t0 = time.perf_counter()
    grid = pressure_grid(x, rho, 1.0, 3.0, (-20.0, 150.0, -5.0, 100.0), (200, 200))
    assert time.perf_counter() - t0 < 10.0
    assert grid["inside"].any()


# Masks --------------------------------------------------------------------------------------------------------

def test_mask_overlap_and_area_fraction():
    a = np.zeros((4, 10), bool)
    a[:, :6] = True  # columns 0-5
    b = np.zeros((4, 10), bool)
    b[:, 3:9] = True  # columns 3-8
    assert mask_overlap(a, a) == 1.0
    assert mask_overlap(a[:, :3], ~a[:, :3]) == 0.0
    assert mask_overlap(a, b) == pytest.approx(3 / 9)  # common columns 3-5, union 0-8
    assert mask_overlap(np.zeros(5, bool), np.zeros(5, bool)) == 1.0
    inside = np.zeros((4, 10), bool)
    inside[:, :8] = True
    assert area_fraction(b, inside) == pytest.approx(5 / 8)  # columns 3-7 of b lie in columns 0-7
    assert math.isnan(area_fraction(a, np.zeros_like(a)))
    with pytest.raises(ValueError):
        mask_overlap(a, b[:, :5])


# String measure -----------------------------------------------------------------------------------------------

def test_string_measure_square_lattice_is_isotropic():
    # Periodic square lattice: reach 1.5 sees 4 neighbours at 1 and 4 at sqrt(2); 4-fold symmetry makes T a
    # multiple of the identity, so a = 0.
    x = square_lattice(12, 12, 1.0)
    res = string_measure(x, 1.0, [0, 0], [12, 12], (True, True))
    assert res["reach"] == 1.5
    assert np.abs(res["per_particle"]).max() < 1e-12
    assert res["fraction_stringy"] == 0.0 and res["n_isolated"] == 0


def test_string_measure_straight_line_is_one():
    # All neighbours on one line: T = e e^T, lambda_min = 0, a = 1 (ends included).  Mass 4 makes the reach
    # 1.5 sqrt(4) = 3: a spacing of 2 reaches the nearest neighbour only.
    x = np.column_stack([2.0 * np.arange(15), np.full(15, 5.0)])
    res = string_measure(x, 4.0, [0, 0], [30, 10], (False, False))
    assert res["reach"] == 3.0
    assert np.allclose(res["per_particle"], 1.0, rtol=0, atol=1e-12)
    assert res["fraction_stringy"] == 1.0 and res["mean_anisotropy"] == pytest.approx(1.0)
    # Two such strings 3 apart do not see each other (reach 1.5 at m = 1): still one particle thick.
    two = np.vstack([square_lattice(20, 1, 1.0), square_lattice(20, 1, 1.0, origin=(0.0, 3.0))])
    assert np.allclose(string_measure(two, 1.0, [0, 0], [20, 5], (True, False))["per_particle"], 1.0)


def test_string_measure_patch_with_a_free_surface():
    # Open 12 x 12 patch: particles off the edge rows keep all 8 neighbours, a = 0.  A particle in the middle
    # of the top edge has neighbours at (+-1, 0), (0, -1) with weight w1 = w(1) and (+-1, -1) with w2 = w(sqrt 2):
    # T_xx = (2 w1 + w2) / S, T_yy = (w1 + w2) / S, T_xy = 0, so a = 1 - (w1 + w2)/(2 w1 + w2) = w1 / (2 w1 + w2).
    x = square_lattice(12, 12, 1.0)
    res = string_measure(x, 1.0, [0, 0], [12, 12], (False, False))
    a = res["per_particle"].reshape(12, 12)
    assert np.abs(a[1:-1, 1:-1]).max() < 1e-12
    w1, w2 = float(lucy(1.0, 1.5)), float(lucy(math.sqrt(2.0), 1.5))
    assert np.allclose(a[-1, 1:-1], w1 / (2 * w1 + w2), rtol=0, atol=1e-12)
    assert w1 / (2 * w1 + w2) < 0.5  # just below the string threshold
    assert res["fraction_stringy"] == 0.0
    # An isolated particle has no neighbours: NaN, left out of the averages.
    res = string_measure(np.vstack([x, [[40.0, 40.0]]]), 1.0, [0, 0], [12, 12], (False, False))
    assert math.isnan(res["per_particle"][-1]) and res["n_isolated"] == 1
    assert res["mean_anisotropy"] == pytest.approx(np.mean(a))


# Frames -------------------------------------------------------------------------------------------------------

def write_run(tmp_path, with_rho):
    x = square_lattice(16, 8, 1.0)
    ids = np.arange(1, len(x) + 1)
    lo, hi = [0.0, 0.0, -0.5], [16.0, 12.0, 0.5]
    with (tmp_path / "traj.dump").open("w") as fh:
        for step in (0, 100, 200):
            xs = x + np.array([0.0, 0.01 * step / 100])
            extra = {"rho": np.full(len(x), 1.0 + step / 1000)} if with_rho else None
            write_frame(fh, step, lo, hi, (True, False, True), ids, np.ones(len(x)), xs, np.zeros_like(xs), extra)
    return x, lo, hi


def test_frame_pressure_maps_picks_nearest_frames_and_densities(tmp_path):
    dt = 0.01  # frames at t = 0, 1, 2
    x, lo, hi = write_run(tmp_path, with_rho=True)
    maps = frame_pressure_maps(tmp_path, 1.0, 2.0, [2.4, 0.9], (0, 16, 0, 12), (8, 6), dt)
    assert [t for t, *_ in maps] == [2.0, 1.0]
    assert np.all(maps[0][2] == 1.2) and np.all(maps[1][2] == 1.1)  # the dumped rho column
    assert np.allclose(maps[1][1], x + [0.0, 0.01])
    # Without a rho column: the summation density in the frame's box, periodic along x only.
    run = tmp_path / "lammps"
    run.mkdir()
    write_run(run, with_rho=False)
    (t, xf, rho, grid), = frame_pressure_maps(run, 1.0, 2.0, [0.0], (0, 16, 0, 12), (8, 6), dt)
    assert t == 0.0
    box = (16.0, 1e9)  # periodic in x; a huge y period is the same as open
    assert np.allclose(rho, brute_density_at(xf, xf, 1.0, 2.0, box), rtol=0, atol=1e-12)
    # Periodic in x: the grid's edge columns see the images, so the left and right columns agree by symmetry.
    assert np.allclose(grid["rho"][:, 0], grid["rho"][:, -1], rtol=0, atol=1e-12)


# Figures ------------------------------------------------------------------------------------------------------

def png_ok(path):
    data = path.read_bytes()
    return data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


def test_fig10_figure_writes_a_png(tmp_path):
    rng = np.random.default_rng(0)
    window = (-5.0, 25.0, -2.0, 18.0)
    panels = {}
    for label, n in (("64", 8), ("256", 16)):
        a = 10.0 / n
        frames = []
        for t in (0.0, 35.0):
            x = square_lattice(n, n, a) + rng.normal(0, 0.05 * a, (n * n, 2)) + [t / 5, 0.0]
            rho = 1.0 + 0.2 * (x[:, 1] < 5) - 0.1 * (x[:, 1] > 6)
            frames.append((t, x, rho, pressure_grid(x, rho, a * a, 2.5 * a, window, (60, 40))))
        panels[label] = frames
    out = tmp_path / "fig10.png"
    fig10_figure(out, panels, window, title="SPAM column")
    assert png_ok(out)
    with pytest.raises(ValueError):
        fig10_figure(tmp_path / "bad.png", {"a": panels["64"], "b": panels["256"][:1]}, window)


def test_hydrostatic_figure_writes_a_png(tmp_path):
    g = 0.02
    curves = {}
    for n in (5, 10):
        x, s_rows, _, row = row_column(n=n, width=float(n), g=g)
        rho = exact_rho(s_rows[row], g) + np.random.default_rng(n).normal(0, 0.003, len(x))
        curves[str(len(x))] = hydrostatic_deviation(x, rho, 1.0, g, float(n), 1.5)
    out = tmp_path / "hydro.png"
    hydrostatic_figure(out, curves)
    assert png_ok(out)


def test_clumping_measure_counts_pairs_and_strings_not_packings():
    from twoview.analysis.spam_column import clumping_measure
    lo, hi = np.array([0.0, 0.0]), np.array([10.0, 10.0])
    i, j = np.meshgrid(np.arange(10), np.arange(10), indexing="ij")
    square = np.column_stack([i.ravel() + 0.5, j.ravel() + 0.5])
    # periodic square lattice: four nearest neighbours at 1, so d3/d1 = 1 everywhere, edges included
    r = clumping_measure(square, lo, hi, (True, True))
    assert r["fraction"] == 0.0 and r["median_ratio"] == pytest.approx(1.0, abs=1e-12)
    # open, the corner particles keep two neighbours at 1 and the third at sqrt 2: 1.41 < 1.5, still compact
    assert clumping_measure(square, lo, hi, (False, False))["fraction"] == 0.0
    # the same lattice in a box that does not start at 0: the images are shifted by the box length, not its ends
    shifted = clumping_measure(square + 5.0, lo + 5.0, hi + 5.0, (True, True))
    assert shifted["fraction"] == 0.0 and shifted["median_ratio"] == pytest.approx(1.0, abs=1e-12)
    # the same sites occupied by pairs 0.1 apart: the partner at 0.1, the next at ~0.9: every particle paired
    pairs = np.concatenate([square, square + [0.1, 0.0]])
    assert clumping_measure(pairs, lo, hi, (True, True))["fraction"] == 1.0
    # a chain of spacing 1: neighbours at 1, 1, 2 (d3/d1 = 2), the ends 1, 2, 3
    chain = np.column_stack([np.arange(20.0), np.zeros(20)])
    c = clumping_measure(chain, [0, -1], [20, 1], (False, False))
    assert c["fraction"] == 1.0 and c["median_ratio"] == pytest.approx(2.0, abs=1e-12)
    # open, its two ends see 1, 2, 3; closed on itself through the periodic x, every particle sees 1, 1, 2
    assert sorted(c["per_particle"])[-2:] == pytest.approx([3.0, 3.0], abs=1e-12)
    ring = clumping_measure(chain + [3.0, 0.0], [3, -1], [23, 1], (True, False))
    assert np.allclose(ring["per_particle"], 2.0, rtol=0, atol=1e-12)


def test_energy_after_control_is_the_record_of_the_free_part(tmp_path):
    from twoview.rundir import read_thermo
    from twoview.scenes import load_scene
    from twoview.workflows.run import run_scene
    scene = load_scene("spam-column", ["equilibration=1", "collapse=1"], {"integrator": "verlet", "thermo_every": 1,
                                                                         "dump_every": 20})
    s = run_scene(scene, tmp_path / "r", "reference", progress=False)
    t = read_thermo(tmp_path / "r")
    after = s["energy_after_control"]
    assert after["from_step"] == 20
    e = t["etotal"][t["step"] >= 20]
    scale = max(abs(e[0]), abs(t["ke"][t["step"] == 20][0]) + abs(t["pe"][t["step"] == 20][0]))
    assert after["initial"] == e[0] and after["max_abs_rel_error"] == pytest.approx(np.max(np.abs(e - e[0])) / scale,
                                                                                   rel=1e-12)
    # the damping removes energy before step 20: the whole run's record sees that, the free part does not
    assert s["energy"]["max_abs_rel_error"] > 10 * after["max_abs_rel_error"]


def test_hydrostatic_deviation_refuses_bad_arguments_and_uses_a_given_mass_coordinate():
    from twoview.analysis.spam_column import hydrostatic_deviation
    from twoview.physics.spam_column import column_depth, density_at_depth
    x = np.column_stack([np.zeros(3), [3.0, 2.0, 1.0]])
    rho = np.ones(3)
    for g, w, h in ((0.0, 1.0, 1.0), (0.1, 0.0, 1.0), (0.1, 1.0, 0.0)):
        with pytest.raises(ValueError, match="positive"):
            hydrostatic_deviation(x, rho, 1.0, g, w, h)
    for bad_x, bad_rho in ((x, np.ones(2)), (np.zeros((0, 2)), np.ones(0))):
        with pytest.raises(ValueError, match="one density per particle"):
            hydrostatic_deviation(bad_x, bad_rho, 1.0, 0.1, 1.0, 1.0)
    # a row of 10 particles (mass 1 each, width 10) whose heights scatter: ranked one by one they spread over
    # the row's mass; given the row's own mass coordinate (half the row above its middle: mu = 0.5) each has
    # exactly the exact density there
    g, n = 0.1, 10
    y = 5.0 + np.linspace(-0.01, 0.01, n)
    xs = np.column_stack([np.arange(n) + 0.5, y])
    exact = float(density_at_depth(column_depth(0.5, g), g))
    given = hydrostatic_deviation(xs, np.full(n, exact), 1.0, g, float(n), 0.01, exclude=0.0, mu=np.full(n, 0.5))
    assert given["max_abs"] < 1e-12
    ranked = hydrostatic_deviation(xs, np.full(n, exact), 1.0, g, float(n), 0.01, exclude=0.0)
    assert ranked["max_abs"] > 1e-3


def test_clip_to_cell_clears_periodic_images_along_y_too_and_masks_must_match():
    from types import SimpleNamespace

    from twoview.analysis.spam_column import _clip_to_cell, area_fraction, mask_overlap
    grid = {"xc": np.array([-1.0, 0.5, 1.5]), "yc": np.array([-0.5, 0.5, 2.5])}
    for key in ("inside", "positive", "tensile"):
        grid[key] = np.ones((3, 3), bool)  # rows in y, columns in x
    _clip_to_cell(grid, SimpleNamespace(periodic=(False, True, False), lo=np.array([0.0, 0.0]),
                                        hi=np.array([2.0, 2.0])))
    # y periodic on [0, 2): the rows at y = -0.5 and 2.5 go, x is left alone
    assert grid["inside"].tolist() == [[False] * 3, [True] * 3, [False] * 3]
    with pytest.raises(ValueError, match="differ in shape"):
        mask_overlap(np.ones((2, 2), bool), np.ones((2, 3), bool))
    with pytest.raises(ValueError, match="differ in shape"):
        area_fraction(np.ones((2, 2), bool), np.ones(4, bool))
    assert np.isnan(area_fraction(np.zeros((2, 2), bool), np.zeros((2, 2), bool)))
