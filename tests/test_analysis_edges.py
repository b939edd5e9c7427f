"""Edges of the analysis functions: non-square boxes away from the origin, the empty and cold cases, the column
series over a hand-written run, the Lyapunov window, error messages.  Expected values are worked by hand in the
comments."""

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from twoview.analysis import column as col
from twoview.analysis.entropy import _particle_estimates, cell_entropy, cells_per_side, entropy_series
from twoview.analysis.fields import cell_fields, fields_at_times, grid_fields, particle_fields
from twoview.analysis.lyapunov import doubling_time, growth_rate
from twoview.analysis.mixing import interpenetration
from twoview.analysis.partition import energy_partition, partition_from_thermo
from twoview.analysis.series import plateau_window
from twoview.analysis.tradeoff import TARGETS, advice, crossover
from twoview.errors import InputError, ReadError
from twoview.physics.kernels import lucy_weight
from twoview.trajio import write_frame


# ---------------------------------------------------------------- cell and grid fields


def test_cell_fields_on_a_shifted_non_square_grid():
    # box [-1, 5) x [2, 6): 6 x 4, cells (3, 2) of 2 x 2 (area 4); centres x = 0, 2, 4 and y = 3, 5
    x = np.array([[-0.5, 2.5], [0.5, 3.9],   # cell (0, 0)
                  [2.5, 4.5],                # cell (1, 1)
                  [4.9, 5.9],                # cell (2, 1)
                  [5.5, 8.5],                # wraps to (-0.5, 4.5): cell (0, 1)
                  [1.0, 2.0]])               # on the edge x = 1 -> (1 - (-1)) / 2 = 1: cell (1, 0)
    v = np.array([[1.0, 0.0], [3.0, 2.0], [0.0, 1.0], [1.0, 1.0], [2.0, 2.0], [5.0, 5.0]])
    m = np.array([1.0, 3.0, 2.0, 2.0, 1.0, 2.0])
    c = cell_fields(x, v, m, [-1.0, 2.0], [5.0, 6.0], (3, 2))
    assert c["xc"].tolist() == [0.0, 2.0, 4.0] and c["yc"].tolist() == [3.0, 5.0]
    assert c["count"].tolist() == [[2, 1], [1, 1], [0, 1]] and c["count"].dtype == np.int64
    assert c["rho"].tolist() == [[1.0, 0.25], [0.5, 0.5], [0.0, 0.5]]  # cell mass / 4
    # cell (0, 0): mass 4, momentum (1 + 9, 0 + 6) -> v = (2.5, 1.5); K = (1 + 3 * 13) / 2 = 20,
    # T = (K - M |v|^2 / 2) / count = (20 - 2 * 8.5) / 2 = 1.5
    assert c["vx"][0, 0] == pytest.approx(2.5, rel=1e-15) and c["vy"][0, 0] == pytest.approx(1.5, rel=1e-15)
    assert c["temperature"][0, 0] == pytest.approx(1.5, rel=1e-14)
    single = c["count"] < 2  # one particle or none: no velocity, no temperature
    for key in ("vx", "vy", "temperature"):
        assert np.all(np.isnan(c[key][single]))


def test_cell_fields_cells_argument():
    x, v = np.array([[0.5, 0.5], [1.5, 1.5]]), np.zeros((2, 2))
    one = cell_fields(x, v, 1.0, [0, 0], [2, 2], 1)
    assert one["count"].tolist() == [[2]]
    for bad in (0, (2, 0), 2.5, -1):
        with pytest.raises(InputError, match=r"^cells must be a positive integer \(or a pair of them\); got "):
            cell_fields(x, v, 1.0, [0, 0], [2, 2], bad)


def test_grid_fields_on_a_shifted_non_square_box():
    # box [-2, 10) x [1, 7): 12 x 6, G = 4: spacings 3 and 1.5; points x = -0.5, 2.5, 5.5, 8.5, y = 1.75 .. 6.25
    h = 2.0
    g = grid_fields(np.array([[2.5, 3.25]]), np.zeros((1, 2)), 1.0, [-2.0, 1.0], [10.0, 7.0], 4, h)
    assert g["xg"].tolist() == [-0.5, 2.5, 5.5, 8.5] and g["yg"].tolist() == [1.75, 3.25, 4.75, 6.25]
    # the particle sits on grid point (1, 1); (1, 0) and (1, 2) are 1.5 away in y, (0, 1) and (2, 1) 3 away in x
    w0, w15 = float(lucy_weight(0.0, h, 2)), float(lucy_weight(1.5, h, 2))
    assert g["rho"][1, 1] == pytest.approx(w0, rel=1e-14)
    assert g["rho"][1, 0] == pytest.approx(w15, rel=1e-13) and g["rho"][1, 2] == pytest.approx(w15, rel=1e-13)
    assert g["rho"][0, 1] == 0.0 and g["rho"][2, 1] == 0.0
    assert np.count_nonzero(g["rho"]) == 3
    np.testing.assert_array_equal(g["weight"], g["rho"])  # unit mass


def test_field_inputs_are_checked():
    x, v = np.array([[1.0, 1.0], [2.0, 2.0]]), np.zeros((2, 2))
    box_msg = r"^the box needs lo < hi on both axes; got lo = \[0.0, 0.0\], hi = "
    for lo, hi in (([0, 0], [8, 0]), ([0, 0], [0, 8]), ([0, 0], [-1, 8]), ([0, 0, 0], [8]), ([0], [8, 8])):
        with pytest.raises(InputError, match=box_msg if len(lo) == 2 and len(hi) == 2 else "^the box needs"):
            cell_fields(x, v, 1.0, lo, hi, 2)
    assert cell_fields(x, v, 1.0, [0, 0], [0.5, 0.5], 1)["count"].tolist() == [[2]]  # a box under 1 is fine
    for bad_x, bad_v, m in ((np.array([[np.nan, 1.0], [2.0, 2.0]]), v, 1.0), (x, np.array([[0, np.inf], [0, 0]]), 1.0),
                            (x, v, [1.0, np.nan])):
        with pytest.raises(InputError, match="^positions, velocities and masses must be finite$"):
            cell_fields(bad_x, bad_v, m, [0, 0], [8, 8], 2)
    with pytest.raises(InputError, match=r"^masses must be a scalar or have shape \(2,\); got \(3,\)$"):
        cell_fields(x, v, [1.0, 2.0, 3.0], [0, 0], [8, 8], 2)
    # h: positive, at most half the smaller box side (8 x 6 here: h = 3 is the largest allowed)
    assert particle_fields(x, v, 1.0, [0, 0], [8, 6], 3.0)["neighbours"].tolist() == [2, 2]
    assert particle_fields(x, v, 1.0, [0, 0], [8, 6], 0.5)["neighbours"].tolist() == [1, 1]
    for h in (3.01, 0.0, -1.0):
        with pytest.raises(InputError, match=rf"^the smoothing length h = {h:g} must be positive and at most half "
                                             r"the box side 6$"):
            particle_fields(x, v, 1.0, [0, 0], [8, 6], h)


def test_grid_fields_grid_and_dimension_errors():
    x = np.array([[1.0, 1.0]])
    assert grid_fields(x, np.zeros((1, 2)), 1.0, [0, 0], [8, 8], 1, 2.0)["rho"].shape == (1, 1)
    for bad in (0, -3):
        with pytest.raises(InputError, match=rf"^grid must be a positive number of points per axis; got {bad}$"):
            grid_fields(x, np.zeros((1, 2)), 1.0, [0, 0], [8, 8], bad, 2.0)
    with pytest.raises(InputError, match="^grid_fields works in two dimensions; got dim = 3$"):
        grid_fields(x, np.zeros((1, 2)), 1.0, [0, 0], [8, 8], 4, 2.0, dim=3)
    with pytest.raises(InputError, match="^particle_fields works in two dimensions; got dim = 1$"):
        particle_fields(x, np.zeros((1, 2)), 1.0, [0, 0], [8, 8], 2.0, dim=1)


def test_particle_fields_weight_is_the_sum_of_weights():
    h = 2.0
    x = np.array([[1.0, 1.0], [2.0, 1.0], [6.0, 6.0]])
    p = particle_fields(x, np.zeros((3, 2)), 3.0, [0, 0], [10, 10], h)
    w0, w1 = float(lucy_weight(0.0, h, 2)), float(lucy_weight(1.0, h, 2))
    assert p["weight"] == pytest.approx([w0 + w1, w0 + w1, w0], rel=1e-14)
    assert p["rho"] == pytest.approx(3.0 * np.array([w0 + w1, w0 + w1, w0]), rel=1e-14)
    assert p["neighbours"].tolist() == [2, 2, 1]


def write_dump_run(run, frames, lo, hi, dt, summary=None):
    run.mkdir()
    with (run / "traj.dump").open("w") as fh:
        for step, x, v in frames:
            n = len(x)
            write_frame(fh, step, [lo[0], lo[1], -0.5], [hi[0], hi[1], 0.5], (True, True, True),
                        np.arange(1, n + 1), np.ones(n, int), x, v)
    (run / "summary.json").write_text(json.dumps({"dt": dt, **(summary or {})}))
    return run


def test_fields_at_times_defaults_and_picked_frames(tmp_path):
    # 6 frames of 2 particles in a 40 x 20 box; masses 2 from the summary; v = (k, 0) at frame k
    frames = [(k, np.array([[10.0, 5.0], [30.0, 15.0]]), np.array([[k, 0.0], [0.0, 1.0]])) for k in range(6)]
    run = write_dump_run(tmp_path / "r", frames, (0, 0), (40, 20), 0.5, {"masses_by_type": {"1": 2.0}})
    out = fields_at_times(run, times=[1.0, 2.4])  # nearest frames 2 (t = 1.0) and 5 (t = 2.5)
    assert out["frames"] == [2, 5] and out["times"].tolist() == [1.0, 2.5]
    assert sorted(out["fields"]) == [2, 5]  # only the picked frames are read
    f = out["fields"][2]
    assert f["rho"].shape == (64, 64)  # default grid 64
    # default h = 3: the grid point nearest particle 1 (10.0 -> 9.6875 or 10.3125 in x, 5.0 -> 4.84375 in y)
    ix, iy = int(np.argmin(np.abs(f["xg"] - 10.0))), int(np.argmin(np.abs(f["yg"] - 5.0)))
    r = math.hypot(f["xg"][ix] - 10.0, f["yg"][iy] - 5.0)
    assert f["rho"][ix, iy] == pytest.approx(2.0 * float(lucy_weight(r, 3.0, 2)), rel=1e-6)  # float32 positions
    # K = sum m v^2 / 2 = 2 * (k^2 + 1) / 2 = k^2 + 1 with m = 2
    assert out["kinetic_energy"][2] == pytest.approx(5.0, rel=1e-12)
    assert out["kinetic_energy"][5] == pytest.approx(26.0, rel=1e-12)
    assert out["lo"].tolist() == [0.0, 0.0] and out["hi"].tolist() == [40.0, 20.0]
    assert out["n"] == 2 and out["frames_in_trajectory"] == 6


# ---------------------------------------------------------------- entropy


def test_cells_per_side_uses_the_box_lengths():
    # box [-3, 9) x [10, 14): 12 x 4; h = 2.5 -> round(4.8) = 5, round(1.6) = 2
    assert cells_per_side([-3.0, 10.0, -1.0], [9.0, 14.0, 1.0], 2.5) == (5, 2)
    # a box smaller than h still has one cell
    assert cells_per_side([0.0, 0.0], [1.0, 1.0], 5.0) == (1, 1)


def test_particle_estimates_count_a_pair_and_leave_out_isolated_particles():
    # neighbours counts self: 2 = one partner (kept), 1 = isolated (left out)
    f = {"neighbours": np.array([2, 2, 1, 1]), "temperature": np.array([2.0, 8.0, 5.0, 5.0]),
         "temperature_total": np.array([4.0, 4.0, 1.0, 1.0]), "rho": np.array([1.0, 2.0, 9.0, 9.0])}
    out = _particle_estimates(f)
    # particle: mean(ln 2, ln 4) = 1.5 ln 2; total_ke: mean(ln 4, ln 2) = 1.5 ln 2; mean T = 5
    assert out["particle"] == pytest.approx(1.5 * math.log(2), rel=1e-15)
    assert out["total_ke"] == pytest.approx(1.5 * math.log(2), rel=1e-15)
    assert out["isolated"] == 2 and out["mean_temperature"] == 5.0


def test_particle_estimates_without_any_pair_are_nan_with_every_key():
    f = {"neighbours": np.array([1, 1, 1]), "temperature": np.zeros(3), "temperature_total": np.zeros(3),
         "rho": np.ones(3)}
    out = _particle_estimates(f)
    assert sorted(out) == ["isolated", "mean_temperature", "particle", "total_ke"]
    assert out["isolated"] == 3
    assert all(math.isnan(out[k]) for k in ("particle", "total_ke", "mean_temperature"))


def test_cold_pairs_give_minus_infinity_without_warnings():
    # two particles at one velocity: T = 0, ln(T / rho) = -inf (pytest turns RuntimeWarnings into errors)
    x, v = np.array([[1.0, 1.0], [1.5, 1.0]]), np.ones((2, 2))
    f = particle_fields(x, v, 1.0, [0, 0], [10, 10], 2.0)
    out = _particle_estimates(f)
    assert out["particle"] == -math.inf and out["isolated"] == 0
    assert cell_entropy(x, v, 1.0, [0, 0], [10, 10], 2.0, cells=2) == -math.inf
    assert math.isnan(cell_entropy(np.array([[1.0, 1.0]]), np.ones((1, 2)), 1.0, [0, 0], [10, 10], 2.0))


def test_entropy_series_integer_columns_and_a_shifted_box(tmp_path):
    rng = np.random.default_rng(3)
    x0 = rng.uniform([-4.0, 2.0], [4.0, 10.0], (40, 2))
    frames = [(k, x0, rng.normal(size=(40, 2))) for k in (0, 2)]
    run = write_dump_run(tmp_path / "r", frames, (-4.0, 2.0), (4.0, 10.0), 0.25)
    s = entropy_series(run, 2.0)
    assert s["frame"].dtype == np.int64 and s["isolated"].dtype == np.int64
    assert s["time"].dtype == np.float64 and s["time"].tolist() == [0.0, 0.5]
    # the series is the frame estimators on the box [-4, 4) x [2, 10): 4 x 4 cells of 2
    xs = x0.astype(np.float32).astype(float)  # what MDAnalysis hands back
    c = cell_entropy(xs + 0.0, frames[0][2], 1.0, [-4.0, 2.0], [4.0, 10.0], 2.0, cells=4)
    assert s["cell"][0] == pytest.approx(c, rel=1e-5)


# ---------------------------------------------------------------- interpenetration


def test_interpenetration_cells_start_at_lo():
    # box [0.5, 4.5) x [0, 2), h = 2: cells [0.5, 2.5) and [2.5, 4.5); each holds one label
    x = np.array([[1.0, 1.0], [2.0, 1.0], [3.0, 1.0], [4.0, 1.0]])
    assert interpenetration(x, [1, 1, 2, 2], [0.5, 0.0], [4.5, 2.0], 2.0) == 0.0


def test_interpenetration_on_a_shifted_box():
    # box [1, 5) x [-2, 0): h = 2 -> cells 2 x 1; left cell [1, 3), right [3, 5)
    x = np.array([[1.5, -1.0], [2.5, -1.0], [3.5, -1.0], [4.5, -1.0]])
    assert interpenetration(x, [1, 1, 2, 2], [1.0, -2.0], [5.0, 0.0], 2.0) == 0.0
    assert interpenetration(x, [1, 2, 2, 2], [1.0, -2.0], [5.0, 0.0], 2.0) == pytest.approx(0.5, rel=1e-14)
    # a particle one box length to the left wraps into the left cell
    xw = x - np.array([[4.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    assert interpenetration(xw, [1, 1, 2, 2], [1.0, -2.0], [5.0, 0.0], 2.0) == 0.0


# ---------------------------------------------------------------- column series


def lattice(width, rows, dy):
    """width x rows particles at x = 0.5, 1.5, ..., y = dy/2, 3 dy/2, ..."""
    return np.array([[i + 0.5, (j + 0.5) * dy] for j in range(rows) for i in range(width)])


def column_run(tmp_path, steps):
    run = tmp_path / "col"
    run.mkdir()
    dense, loose = lattice(4, 6, 0.5), lattice(4, 6, 1.0)
    with (run / "traj.dump").open("w") as fh:
        for step in steps:
            x = dense if step == 0 else loose
            write_frame(fh, step, [0, 0, -0.5], [4, 50, 0.5], (True, False, False), np.arange(1, 25),
                        np.ones(24, int), x, np.zeros_like(x))
    return run, dense, loose


def fake_scene(steps, release_at):
    release = SimpleNamespace(at_step=release_at) if release_at is not None else None
    return SimpleNamespace(control=lambda name: release if name == "lateral_release" else None,
                           box=SimpleNamespace(lengths=(4.0, 50.0)), run=SimpleNamespace(steps=steps, dt=0.5))


def test_column_series_height_at_the_release_frame_and_the_collapse_after(tmp_path):
    run, dense, loose = column_run(tmp_path, (0, 10, 20))
    s = col.column_series(fake_scene(20, 10), run)
    # the release frame (step 10) is the loose lattice: 4 particles per slab of 4 x 1 -> bulk 1, height 6
    assert s["bulk_density"] == 1.0 and s["height"] == 6.0
    assert s["profile_y"].tolist() == [0.5, 1.5, 2.5, 3.5, 4.5, 5.5]
    assert s["profile_rho"].tolist() == [1.0] * 6
    # the collapse: frames at steps 10 and 20 (t = 5, 10); the x percentiles 1 and 99 of 0.5 .. 3.5 are 0.5, 3.5
    assert s["time"].tolist() == [5.0, 10.0]
    assert s["half_width"].tolist() == [1.5, 1.5]
    assert s["evaporated"].tolist() == [0, 0]  # spacing 1 < 1.5: one cluster
    vd = col.voids(loose, 1.0)
    assert s["void_count"].tolist() == [vd["count"]] * 2 and s["void_area"].tolist() == [vd["area"]] * 2
    assert s["void_area"].dtype == np.float64


def test_column_series_without_a_release_ends_at_the_last_step(tmp_path):
    run, dense, loose = column_run(tmp_path, (0, 20))
    s = col.column_series(fake_scene(20, None), run)
    assert s["time"].tolist() == [10.0] and s["height"] == 6.0
    # a release after the last frame: every frame is equilibration, the height is the last frame's
    (tmp_path / "b").mkdir()
    run2, _, _ = column_run(tmp_path / "b", (0,))
    s2 = col.column_series(fake_scene(20, 30), run2)
    # the dense lattice: 8 particles per slab of 4 -> bulk 2, slabs [0, 1) .. [2, 3) -> height 3
    assert s2["bulk_density"] == 2.0 and s2["height"] == 3.0 and s2["time"].size == 0


def test_column_height_of_a_short_profile_and_an_empty_top():
    # two slabs: the lower third is the first slab only (max(1, 2 // 3) = 1)
    x = np.array([[0.5, 0.5], [1.5, 0.5], [0.5, 1.5]])  # slab densities 2/2 = 1 and 1/2 = 0.5 (width 2)
    height, bulk = col.column_height(x, 2.0)
    assert bulk == 1.0 and height == 2.0  # 0.5 >= half the bulk: the second slab counts
    x = np.array([[0.5, 0.5], [1.5, 0.5], [0.5, 0.4], [0.5, 2.5]])  # 3/2, 0, 1/2 -> bulk 1.5, top slab below 0.75
    height, bulk = col.column_height(x, 2.0)
    assert bulk == 1.5 and height == 1.0
    yc, rho = col.density_profile(np.array([[0.5, 0.25]]), 1.0)  # a particle below y = 1: still one slab
    assert yc.tolist() == [0.5] and rho.tolist() == [1.0]


def test_column_observables_final_counts(tmp_path, monkeypatch):
    series = {"height": 6.0, "bulk_density": 1.0, "time": np.array([0.0, 1.0, 2.0]),
              "half_width": np.array([1.0, 2.0, 3.0]), "void_count": np.array([4, 7]),
              "evaporated": np.array([1, 3])}
    monkeypatch.setattr(col, "column_series", lambda scene, run_dir: series)
    out = col.column_observables(None, None)
    assert out["void_count_final"] == 7 and out["evaporated_count_final"] == 3
    assert out["front_speed"] == pytest.approx(1.0, rel=1e-12)


def test_evaporated_counts_particles_outside_the_largest_cluster_anywhere():
    # a cluster of three far from the origin, a pair, and a lone particle: 3 outside the cluster of three
    x = np.array([[100.0, -50.0], [101.0, -50.0], [101.0, -49.0], [0.0, 0.0], [1.2, 0.0], [-30.0, 7.0]])
    assert col.evaporated(x) == 3
    assert col.evaporated(x[:3]) == 0


# ---------------------------------------------------------------- Lyapunov, series, partition, trade-off


def test_growth_rate_starts_at_the_first_entry_into_the_window():
    # d starts above hi (a transient), drops below lo, then grows as 1e-10 e^t: the fit covers the growth only
    t = np.arange(12, dtype=float)
    d = np.concatenate([[1e-2, 1e-13], 1e-10 * np.exp(t[2:] - 2.0)])
    out = growth_rate(t, d)
    assert out["lo"] == 1e-11 and out["hi"] == 1e-3  # the defaults
    # in the window: 1e-10 e^k for k = 0 .. 9 (e^9 = 8103 -> 8.1e-7 <= 1e-3)
    assert out["rate"] == pytest.approx(1.0, rel=1e-12) and out["points"] == 10
    assert out["window"] == [2.0, 11.0]


def test_growth_rate_r2_of_a_short_span():
    # an exact exponential spanning less than a factor e (ptp(ln d) = 0.5): R^2 = 1 all the same
    t = np.linspace(0.0, 1.0, 5)
    out = growth_rate(t, 1e-6 * np.exp(0.5 * t))
    assert out["r2"] == pytest.approx(1.0, abs=1e-12) and out["decades"] == pytest.approx(0.5 / math.log(10))
    assert doubling_time(0.0) == math.inf and doubling_time(-1.0) == math.inf


def test_plateau_window_and_partition_messages(tmp_path):
    with pytest.raises(ReadError, match="^the trajectory holds no frame$"):
        from twoview.analysis.frames import pick_frames
        pick_frames(np.array([]))
    with pytest.raises(InputError, match="^times must be a non-empty list of finite numbers$"):
        pick_frames(np.array([0.0, 1.0]), [])
    with pytest.raises(InputError, match="^a plateau needs at least one row$"):
        plateau_window(np.array([]))
    with pytest.raises(ReadError, match="^thermo.csv has no rows$"):
        partition_from_thermo({"step": np.array([]), "time": np.array([]), "ke": np.array([]),
                               "pe": np.array([]), "etotal": np.array([])}, 4)
    run = tmp_path / "r"
    run.mkdir()
    (run / "thermo.csv").write_text("step,time,ke,pe,etotal\n0,0.0,1.0,2.0,3.0\n")
    (run / "summary.json").write_text(json.dumps({"dt": 0.1}))
    with pytest.raises(ReadError, match=rf"^{run / 'summary.json'} lacks a valid n_particles$"):
        energy_partition(run)
    (run / "summary.json").write_text(json.dumps({"dt": 0.1, "n_particles": 0}))
    with pytest.raises(ReadError, match=rf"^{run / 'summary.json'}: n_particles = 0$"):
        energy_partition(run)


def trade_row(fe, err, integrator="verlet"):
    return {"engine": "reference", "integrator": integrator, "status": "ok", "force_evaluations": fe,
            "steps": fe, "err": err, "wall_seconds": 1.0, "dt": 0.1, "time": 1.0}


def test_advice_reports_every_target_even_when_none_is_reached():
    out = advice([trade_row(100, 0.5)], "err", "the error")
    assert len(out) == len(TARGETS)
    assert all("no run in this study reached it" in line for line in out)


def test_crossover_of_slopes_less_than_one_apart():
    # verlet: err = F^-2, rk4: err = 10 F^-2.5: F^-2 = 10 F^-2.5 -> F^0.5 = 10 -> F = 100, err = 1e-4 (by hand)
    rows = [trade_row(f, f**-2.0) for f in (10, 1000)]
    rows += [trade_row(f, 10 * f**-2.5, "rk4") for f in (10, 1000)]
    out = crossover(rows, "err")
    assert out["force_evaluations"] == pytest.approx(100.0, rel=1e-9)
    assert out["error"] == pytest.approx(1e-4, rel=1e-9)
