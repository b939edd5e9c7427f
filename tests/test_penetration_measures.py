"""The penetration measures (twoview.analysis.penetration) and the solid-block observables
(twoview.scenes.solid_block.block_observables) on synthetic run directories and synthetic histories whose answers
are known by construction: the ball and the plate along prescribed trajectories, a block stretched homogeneously
with prescribed stresses, Gaussian pulses sampled on lattice columns (where the log-parabola vertex is exact),
particles deleted or renumbered between frames, exact straight lines and a least-squares case worked by hand;
block_observables also on three tiny solid-block runs of the reference engine (~0.5 s each) and on made-up centre
histories put in place of the run's.  Every expected number is derived in a comment next to it (from the module
docstrings' definitions, from theory or from exact arithmetic on the inputs), never taken from the code's output.

(tests/test_penetration_analysis.py covers the main paths: a ball at constant velocity, a prescribed bowl and
plastic patch, the wave front, the uniaxial history of a homogeneous block; this file adds the rest.)"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

import twoview.scenes.solid_block as solid_block
from twoview.analysis.penetration import (_match, ball_history, ball_index, bottom_surface, compare_histories,
                                          fit_line, frames_at, history, lattice_spacing, nearest_steps,
                                          plate_measures, pulse_position, refine_peak, run_measures, time_key,
                                          uniaxial_history, wave_front)
from twoview.errors import ReadError
from twoview.scenes import load_scene
from twoview.trajio import Frame, iter_frames, write_frame
from twoview.workflows.run import run_scene

SOLID = ("ep", "sxx", "syy", "szz", "sxy", "seq")


# ------------------------------------------------------------------------------------------------ helpers

def write_run(path, frames, dt=None, parameters=None, solid=True):
    """A run directory: traj.dump from frames = [(step, ids, types, x (N, 2), v (N, 2), extra)] (the rows are
    written in the given order; the SOLID columns default to 0 unless ``solid`` is False) and, when ``dt`` is
    given, summary.json with dt and ``parameters``."""
    path.mkdir(parents=True, exist_ok=True)
    if dt is not None:
        (path / "summary.json").write_text(json.dumps({"dt": dt, "parameters": parameters or {}}))
    with (path / "traj.dump").open("w") as fh:
        for step, ids, types, x, v, extra in frames:
            x = np.asarray(x, float)
            lo, hi = x.min(axis=0) - 5.0, x.max(axis=0) + 5.0
            cols = {k: extra.get(k, np.zeros(len(ids))) for k in SOLID} if solid else dict(extra)
            write_frame(fh, step, [lo[0], lo[1], -0.5], [hi[0], hi[1], 0.5], (False, False, True), ids, types,
                        x, v, cols)
    return path


def frame(ids, types=None, step=0, **columns):
    """A trajio Frame built directly (ids sorted, as iter_frames returns them)."""
    ids = np.asarray(ids, np.int64)
    types = np.ones(len(ids), np.int64) if types is None else np.asarray(types, np.int64)
    cols = {k: np.asarray(v, float) for k, v in columns.items()}
    return Frame(step, (False, False, True), np.zeros(3), np.ones(3), ids, types, cols)


# The ball-and-plate run: a plate of 5 x 2 particles, spacing 0.5, x in {-1, -0.5, 0, 0.5, 1}, y in {0.25, -0.25}
# (top y_top = 0.25), and a ball of radius R = 1 (type 2, the highest id) on the trajectory
#   x_b = 0.5 + 0.2 t,  vx = 0.2;   y_b = 3 - t + t^2 / 4,  vy = -1 + t / 2   (it stops at t = 2, then rises)
# frames at every step of dt = 0.5 (times 0, 0.5, ..., 4: exact in binary).  depth = y_top - (y_b - R) = 1.25 - y_b.
R_BALL, DT, SPACING = 1.0, 0.5, 0.5
PLATE = np.array([[x, y] for y in (0.25, -0.25) for x in (-1.0, -0.5, 0.0, 0.5, 1.0)])


def ball_x(t):
    return 0.5 + 0.2 * t


def ball_y(t):
    return 3.0 - t + 0.25 * t * t


def ball_vy(t):
    return -1.0 + 0.5 * t


def depth(t):
    return 1.25 - ball_y(t)


def ball_frames(nframes=9, first_step=0):
    n = len(PLATE)
    ids, types = np.arange(1, n + 2), np.r_[np.ones(n, int), 2]
    out = []
    for k in range(nframes):
        step = first_step + k
        t = step * DT
        x = np.vstack([PLATE, [ball_x(t), ball_y(t)]])
        v = np.zeros((n + 1, 2))
        v[-1] = [0.2, ball_vy(t)]
        out.append((step, ids, types, x, v, {}))
    return out


def ball_run(path, nframes=9, first_step=0, parameters=None, summary=True):
    params = {"ball_radius": R_BALL, "spacing": SPACING} if parameters is None else parameters
    return write_run(path, ball_frames(nframes, first_step), DT if summary else None, params)


# ------------------------------------------------------------------------------------- small helpers

def test_time_key_of_negative_and_tiny_times():
    # the docstring's rule: "t" + the %g form of t with "-" -> "m" and "." -> "p"
    assert time_key(-0.5) == "tm0p5" and time_key(-3) == "tm3"
    assert time_key(1e-9) == "t1em09"  # %g of 1e-9 is "1e-09"


def test_ball_index_of_a_frame_holding_only_the_ball_and_of_an_empty_frame():
    # the ball is the row of the highest id, which must be of type 2: a lone ball is row 0
    assert ball_index(frame([7], [2], x=[0.0])) == 0
    with pytest.raises(ReadError, match=r"type 2 \(the ball\)"):
        ball_index(frame([], [], x=[]))


def test_ball_history_follows_x_and_y_and_uses_meta_without_a_summary(tmp_path):
    # no summary.json: (dt, parameters) come from meta; time = step dt with dt = 0.5 (not 1, so step / dt differs)
    run = ball_run(tmp_path / "run", summary=False)
    b = ball_history(run, meta=(DT, {"ball_radius": R_BALL}))
    t = np.arange(9) * DT
    assert np.array_equal(b["step"], np.arange(9)) and np.allclose(b["time"], t, rtol=0, atol=0)
    assert np.allclose(b["x"], ball_x(t), rtol=0, atol=1e-15)  # x, not y, of the ball
    assert np.allclose(b["y"], ball_y(t), rtol=0, atol=1e-15)
    assert np.allclose(b["vx"], 0.2, rtol=0, atol=0) and np.allclose(b["vy"], ball_vy(t), rtol=0, atol=1e-15)
    assert np.allclose(b["depth"], depth(t), rtol=0, atol=1e-15) and b["top"] == 0.25 and b["radius"] == R_BALL
    # frames_at: the first frame and the frames nearest 1.6 (-> t = 1.5, step 3) and 0.2 (-> t = 0, step 0),
    # labelled with their times step * dt
    first, picked = frames_at(run, (1.6, 0.2), meta=(DT, {}))
    assert first.step == 0 and [(tm, f.step) for tm, f in picked] == [(1.5, 3), (0.0, 0)]


def test_a_missing_parameter_raises_read_error_naming_it_and_the_summary(tmp_path):
    no_radius = ball_run(tmp_path / "a", parameters={"spacing": SPACING})
    no_spacing = ball_run(tmp_path / "b", parameters={"ball_radius": R_BALL})
    for run, fn, name in ((no_radius, ball_history, "ball_radius"),
                          (no_radius, lambda r: history(r, (1.0,)), "ball_radius"),
                          (no_spacing, lambda r: history(r, (1.0,)), "spacing")):
        # the message of analysis.penetration._parameter: "<run>/summary.json lacks parameters.<name>: ..."
        want = re.escape(f"{run / 'summary.json'} lacks parameters.{name}: not a penetration run")
        with pytest.raises(ReadError, match="^" + want + "$"):
            fn(run)


def test_an_empty_dump_is_a_read_error_naming_the_file(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "summary.json").write_text(json.dumps({"dt": 0.1, "parameters": {"ball_radius": 1.0}}))
    (run / "traj.dump").write_text("")
    dump = str(run / "traj.dump")
    with pytest.raises(ReadError, match=re.escape(f"{dump} holds no frame")):
        nearest_steps(run, (1.0,), 0.1)
    with pytest.raises(ReadError, match=re.escape(f"trajectory {dump!r} holds no frame")):
        ball_history(run)
    with pytest.raises(ReadError, match=re.escape(f"trajectory {dump!r} holds no frame")):
        uniaxial_history(run, region=1.0)


def test_a_run_of_only_the_ball_has_no_plate_top(tmp_path):
    # one particle, the ball (type 2, the highest id): ball_index accepts it, plate_top finds no type-1 particle
    run = write_run(tmp_path / "run", [(0, [1], [2], [[0.0, 1.0]], [[0.0, -1.0]], {})], 0.1, {"ball_radius": 1.0})
    with pytest.raises(ReadError, match="holds no plate particle"):
        ball_history(run)


# ------------------------------------------------------------------------------------------------- the plate

def test_bottom_surface_of_one_particle_and_of_a_distorted_lattice():
    assert bottom_surface([0.3], [-1.0], 0.5).tolist() == [True]  # a lone particle is its column's lowest
    assert bottom_surface([], [], 0.5).tolist() == []
    # columns are x0 rounded to the spacing from the leftmost particle: x0 - min = 0, 0.2, 1.0, 1.2 -> columns
    # 0, 0, 1, 1 (a lattice distorted by 0.2 s); in each the lower particle (y = -1) is the bottom one
    x0 = [0.2, 0.4, 1.2, 1.4]
    y0 = [0.0, -1.0, 0.0, -1.0]
    assert bottom_surface(x0, y0, 1.0).tolist() == [False, True, False, True]


def test_plate_measures_refuses_a_zero_spacing_and_a_frame_without_solid_columns(tmp_path):
    run = ball_run(tmp_path / "run", nframes=2)
    first, second = list(iter_frames(run / "traj.dump"))
    with pytest.raises(ValueError, match="spacing must be positive"):
        plate_measures(first, second, 0.0)
    bare = write_run(tmp_path / "bare", [(7, *ball_frames(1)[0][1:5], {})], solid=False)
    (f,) = iter_frames(bare / "traj.dump")
    with pytest.raises(ReadError, match=r"^dump: the frame at step 7 lacks the columns ep, seq$"):
        plate_measures(first, f, SPACING)
    # the plate's original top: the highest plate y of the first frame, 0.25 (the ball above it is not plate)
    assert plate_measures(first, second, SPACING)["top"] == 0.25


def test_plate_measures_match_particles_by_id(tmp_path):
    # The later frame is written in reverse row order, one extra particle (id 100, a fragment) is added, and the
    # plate particle at (0, 0.25) (id 3) has moved down by 0.125: matched by id, the deflection is 0.125 at x0 = 0.
    n = len(PLATE)
    ids, types = np.arange(1, n + 2), np.r_[np.ones(n, int), 2]
    x0 = np.vstack([PLATE, [0.5, 3.0]])
    x1 = x0.copy()
    x1[2, 1] -= 0.125
    ids1, types1 = np.r_[ids, 100][::-1], np.r_[types, 1][::-1]
    x1e = np.vstack([x1, [5.0, 5.0]])[::-1]
    run = write_run(tmp_path / "run", [(0, ids, types, x0, np.zeros((n + 1, 2)), {}),
                                       (1, ids1, types1, x1e, np.zeros((n + 2, 2)), {})], 0.5,
                    {"ball_radius": 1.0, "spacing": SPACING})
    first, later = list(iter_frames(run / "traj.dump"))
    m = plate_measures(first, later, SPACING)
    assert m["deflection"] == 0.125 and m["deflection_x"] == 0.0
    # a frame lacking a plate particle of the first frame (id 4, in the middle of the ids) is refused
    keep = ids != 4
    run2 = write_run(tmp_path / "run2", [(0, ids, types, x0, np.zeros((n + 1, 2)), {}),
                                         (1, ids[keep], types[keep], x0[keep], np.zeros((n, 2)), {})])
    first, lacking = list(iter_frames(run2 / "traj.dump"))
    with pytest.raises(ReadError, match="lacks plate particles of the first frame"):
        plate_measures(first, lacking, SPACING)


def test_match_returns_the_rows_of_the_ids_the_last_row_included():
    first = frame([2, 5, 9, 11], x=[0, 0, 0, 0])
    # the later frame gained id 7 and lost nothing: ids 2, 5, 9, 11 sit at rows 0, 1, 3, 4 (11 is the last row)
    later = frame([2, 5, 7, 9, 11], x=[0, 0, 0, 0, 0])
    assert _match(first, later, np.ones(4, bool)).tolist() == [0, 1, 3, 4]
    assert _match(first, later, np.array([False, False, True, True])).tolist() == [3, 4]
    with pytest.raises(ReadError):  # id 11 missing (beyond the last row)
        _match(first, frame([2, 5, 9], x=[0, 0, 0]), np.ones(4, bool))
    with pytest.raises(ReadError):  # id 5 missing (inside the range of ids)
        _match(first, frame([2, 9, 11], x=[0, 0, 0]), np.ones(4, bool))


# ------------------------------------------------------------------------------------- history, run_measures

def test_history_at_requested_times(tmp_path):
    run = ball_run(tmp_path / "run")
    # 1.6 -> the frame at 1.5 (step 3); 0.3 -> 0.5 (step 1; |0.5 - 0.3| = 0.2 < |0 - 0.3|)
    h = history(run, (1.6, 0.3))
    assert h["requested"].tolist() == [1.6, 0.3]
    assert h["step"].tolist() == [3, 1] and h["time"].tolist() == [1.5, 0.5]
    t = np.array([1.5, 0.5])
    assert np.allclose(h["ball_x"], ball_x(t), rtol=0, atol=1e-15)
    assert np.allclose(h["ball_y"], ball_y(t), rtol=0, atol=1e-15)
    assert np.allclose(h["ball_vx"], 0.2, rtol=0, atol=0) and np.allclose(h["ball_vy"], ball_vy(t), rtol=0, atol=0)
    assert np.allclose(h["depth"], depth(t), rtol=0, atol=1e-15)
    # the plate does not move: every plate measure is an array over the two times (deflection 0, top 0.25)
    assert h["deflection"].tolist() == [0.0, 0.0] and h["top"].tolist() == [0.25, 0.25]
    assert math.isnan(h["plastic_depth"][0])  # no plastic particle
    one = history(run, (2,))  # a single time (an integer): the frame at 2.0, step 4
    assert one["step"].tolist() == [4] and one["deflection"].tolist() == [0.0]
    assert len(one["ball"]["time"]) == 9  # the whole ball history rides along


def test_run_measures_keeps_times_with_a_frame_near_them(tmp_path):
    # frames every 0.5 from 0 to 4: half the median gap is 0.25, the reach of a frame
    run = ball_run(tmp_path / "run")
    edge = 4.25 + 2e-9  # past the last frame by 0.25 + 2e-9, inside 0.25 + 1e-9 * 4.25
    m = run_measures(run, times=(9.0, 1.25, 1.6, 4.5, 0.0, edge))
    # 9.0 (past the end by 5) and 4.5 (by 0.5) are left out, and leaving one out does not stop the others;
    # 1.25, midway between the frames 1.0 and 1.5 (0.25 from each), is kept with the earlier frame;
    # 1.6 -> 1.5; 0 -> 0; 4.25 + 2e-9 -> 4.0 (%g: key t4p25)
    assert {k for k in m if k.startswith("time_t")} == {"time_t1p25", "time_t1p6", "time_t0", "time_t4p25"}
    assert m["time_t1p25"] == 1.0 and m["time_t1p6"] == 1.5 and m["time_t0"] == 0.0 and m["time_t4p25"] == 4.0
    assert m["ball_vy_t1p6"] == ball_vy(1.5) and m["depth_t1p6"] == pytest.approx(depth(1.5), abs=1e-15)
    assert m["deflection_t1p6"] == 0.0 and m["plastic_area_t1p6"] == 0.0 and math.isnan(m["plastic_depth_t1p6"])
    # the whole run: vy -1 at t = 0 and 1 at t = 4; depth 1.25 - y_b is largest where the ball stops,
    # t = 2: y_b = 2, depth -0.75; at the end y_b(4) = 3, depth -1.75
    assert m["ball_vy_initial"] == -1.0 and m["ball_vy_final"] == 1.0
    assert m["time_final"] == 4.0 and m["depth_final"] == pytest.approx(-1.75, abs=1e-15)
    assert m["depth_max"] == pytest.approx(-0.75, abs=1e-15) and m["time_depth_max"] == 2.0
    # no times asked: only the whole-run measures
    assert set(run_measures(run, times=())) == {"ball_vy_initial", "ball_vy_final", "depth_final", "time_final",
                                                "depth_max", "time_depth_max"}


def test_run_measures_of_a_single_frame(tmp_path):
    # One frame (step 0): no gap, so a time counts only within the roundoff tolerance 1e-9 max(1, |t|) of the
    # frame's: 1e-9 (exactly at the tolerance) is kept, 1.5e-9 and 0.5 are left out.
    run = ball_run(tmp_path / "run", nframes=1)
    assert nearest_steps(run, (0.0, 7.0), DT) == [0, 0]
    m = run_measures(run, times=(0.0, 1e-9, 1.5e-9, 0.5))
    assert {k for k in m if k.startswith("time_t")} == {"time_t0", "time_t1em09"}
    assert m["ball_vy_initial"] == m["ball_vy_final"] == -1.0 and m["time_final"] == 0.0


# ------------------------------------------------------------------------------------------ compare_histories

def hist(t, vy, d):
    return {"time": t, "vy": vy, "depth": d}


def test_compare_histories_on_the_same_times():
    # a and b on the same times; |vy_a - vy_b| = 0, 0.01, 0.03, 0.02, 0 is largest at t = 1 (0.03), |depth_a -
    # depth_b| = 0, 0.05, 0.02, 0.01, 0 at t = 0.5 (0.05); max |vy_a| = 0.8, so the relative difference 0.03/0.8
    t = [0.0, 0.5, 1.0, 1.5, 2.0]
    vy_a, d_a = np.array([-0.8, -0.6, -0.4, -0.2, 0.0]), np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    b = hist(t, vy_a + [0.0, 0.01, 0.03, 0.02, 0.0], d_a - [0.0, 0.05, 0.02, 0.01, 0.0])
    d = compare_histories(hist(t, vy_a, d_a), b)
    assert not d["interpolated"] and d["n_times"] == 5 and d["t_start"] == 0.0 and d["t_end"] == 2.0
    assert d["max_vy_difference"] == pytest.approx(0.03, abs=1e-15) and d["time_max_vy_difference"] == 1.0
    assert d["max_depth_difference"] == pytest.approx(0.05, abs=1e-15) and d["time_max_depth_difference"] == 0.5
    assert d["max_vy_difference_rel"] == pytest.approx(0.03 / 0.8, rel=1e-13)
    # a ball at rest in a (max |vy_a| = 0): no scale for the relative difference, NaN
    rest = compare_histories(hist(t, np.zeros(5), d_a), b)
    assert rest["max_vy_difference"] == pytest.approx(0.8, abs=1e-15) and math.isnan(rest["max_vy_difference_rel"])


def test_compare_histories_same_times_up_to_roundoff_only():
    # "same frame times": equal to 1e-12 relative to the run's length (max(1, max |t|)); beyond, b is interpolated
    base = np.array([0.0, 0.5, 1.0])
    off = base.copy()
    off[0] = 1.5e-12  # 1.5e-12 apart at t <= 1: different
    d = compare_histories(hist(base, -base, base), hist(off, -off, off))
    assert d["interpolated"] and d["n_times"] == 3
    big = np.array([0.0, 100.0, 200.0])
    shifted = np.array([0.0, 100.0 + 1e-6, 200.0])  # 1e-8 relative: different
    assert compare_histories(hist(big, -big, big), hist(shifted, -shifted, shifted))["interpolated"]
    late = np.arange(0.0, 1001.0)
    rounded = late.copy()
    rounded[0] = 5e-10  # 5e-13 of a run 1000 long: the same times
    d = compare_histories(hist(late, -late, late), hist(rounded, -late, late))
    assert not d["interpolated"] and d["n_times"] == 1001 and d["max_vy_difference"] == 0.0
    # same number of frames, different times (shifted by 0.5): interpolated, b linear so the difference is exact
    ta, tb = np.array([0.0, 1.0, 2.0, 3.0]), np.array([0.5, 1.5, 2.5, 3.5])
    d = compare_histories(hist(ta, 2 * ta, ta), hist(tb, 2 * tb + 0.1, tb))
    # common times: a's within [0.5, 3.5]: 1, 2, 3; vy_b(t) = 2 t + 0.1 there, |difference| 0.1 everywhere
    assert d["interpolated"] and d["n_times"] == 3 and d["t_start"] == 1.0 and d["t_end"] == 3.0
    assert d["max_vy_difference"] == pytest.approx(0.1, abs=1e-14) and d["max_depth_difference"] == 0.0


def test_compare_histories_range_tolerance_and_edges():
    # b's range [0.25, 1] widened by the roundoff tolerance 1e-9 max(1, max |t_b|) = 1e-9 on each side, the
    # ends included: a's 0.25 - 1e-9 and 1 + 1e-9 are common times, 1 + 1.5e-9 is not
    tb = np.array([0.25, 0.5, 0.75, 1.0])
    ta = np.array([0.25 - 1e-9, 0.5, 1.0 + 1e-9, 1.0 + 1.5e-9])
    d = compare_histories(hist(ta, np.ones(4), ta), hist(tb, np.ones(4), tb))
    assert d["n_times"] == 3 and d["t_start"] == 0.25 - 1e-9 and d["t_end"] == 1.0 + 1e-9
    # the tolerance grows with the times: b up to 1000, a point 5e-7 past its end is common (1e-9 * 1000 = 1e-6)
    tb = np.linspace(0.0, 1000.0, 11)
    ta = np.array([0.0, 500.0, 1000.0 + 5e-7])
    d = compare_histories(hist(ta, ta, ta), hist(tb, tb, tb))
    assert d["n_times"] == 3 and d["max_vy_difference"] == pytest.approx(5e-7, rel=1e-6)  # b clamped at its end


def test_compare_histories_one_common_time_integer_times_and_none():
    # b = [2, 3] overlaps a = [0, 1, 2] at t = 2 only
    d = compare_histories(hist([0.0, 1.0, 2.0], [0.0, -1.0, -2.0], [0.0, 0.0, 0.0]),
                          hist([2.0, 3.0], [-2.5, -3.0], [0.25, 0.5]))
    assert d["n_times"] == 1 and d["t_start"] == d["t_end"] == 2.0
    assert d["max_vy_difference"] == 0.5 and d["max_depth_difference"] == 0.25
    # b's times given as integers (unit steps): b = a + 0.5 in vy, linear, so interpolation is exact
    ta = np.linspace(0.0, 4.0, 9)
    d = compare_histories(hist(ta, -ta, ta), hist([0, 1, 2, 3, 4], [0.5, -0.5, -1.5, -2.5, -3.5], [0, 1, 2, 3, 4]))
    assert d["interpolated"] and d["n_times"] == 9 and d["max_vy_difference"] == pytest.approx(0.5, abs=1e-15)
    with pytest.raises(ValueError, match="the two histories have no common time"):
        compare_histories(hist([0.0, 1.0], [0.0, 0.0], [0.0, 0.0]), hist([5.0, 6.0], [0.0, 0.0], [0.0, 0.0]))
    with pytest.raises(ValueError, match="the two histories have no common time"):  # an empty a
        compare_histories(hist([], [], []), hist([5.0, 6.0], [0.0, 0.0], [0.0, 0.0]))


# --------------------------------------------------------------------------------------------------- fit_line

def test_fit_line_exact_lines_and_a_hand_least_squares_case():
    # two points fix the line, x = 1 + 2 t; no residual degree of freedom for an error: NaN
    f = fit_line([1.0, 3.0], [3.0, 7.0])
    assert (f["c"], f["x0"], f["n"]) == (2.0, 1.0, 2) and math.isnan(f["c_err"])
    # t = 0, 1, 2, 3; x = 1, 2, 2, 4: tm = 1.5, xm = 2.25, Stt = 2.25 + 0.25 + 0.25 + 2.25 = 5,
    # Stx = (-1.5)(-1.25) + (-0.5)(-0.25) + (0.5)(-0.25) + (1.5)(1.75) = 4.5: c = 0.9, x0 = 2.25 - 0.9 * 1.5 = 0.9;
    # residuals 0.1, 0.2, -0.7, 0.4, SSR = 0.7, c_err = sqrt(SSR / (n - 2) / Stt) = sqrt(0.07)
    f = fit_line([0, 1, 2, 3], [1, 2, 2, 4])
    assert f["c"] == pytest.approx(0.9, rel=1e-14) and f["x0"] == pytest.approx(0.9, rel=1e-14) and f["n"] == 4
    assert f["c_err"] == pytest.approx(math.sqrt(0.07), rel=1e-13)
    # three points t = 0, 1, 2, x = 0, 2, 1: tm = xm = 1, Stt = 2, Stx = 1: c = 0.5, x0 = 0.5; residuals -0.5, 1,
    # -0.5, SSR = 1.5, c_err = sqrt(1.5 / 1 / 2) = sqrt(0.75)
    f = fit_line([0.0, 1.0, 2.0], [0.0, 2.0, 1.0])
    assert (f["c"], f["x0"], f["n"]) == (0.5, 0.5, 3) and f["c_err"] == pytest.approx(math.sqrt(0.75), rel=1e-14)
    # t = 0, 0, 1, 1 (Stt = 4 * 0.25 = 1 exactly), x = 1, 3, 2, 4: tm = 0.5, xm = 2.5,
    # Stx = 0.75 - 0.25 - 0.25 + 0.75 = 1: c = 1, x0 = 2; residuals -1, 1, -1, 1, SSR = 4, c_err = sqrt(4 / 2 / 1)
    f = fit_line([0.0, 0.0, 1.0, 1.0], [1.0, 3.0, 2.0, 4.0])
    assert (f["c"], f["x0"]) == (1.0, 2.0) and f["c_err"] == pytest.approx(math.sqrt(2.0), rel=1e-14)


def test_fit_line_degenerate_inputs():
    one = fit_line([1.0], [2.0])
    assert one["n"] == 1 and all(math.isnan(one[k]) for k in ("c", "c_err", "x0"))
    same_t = fit_line([2.0, 2.0, 2.0], [1.0, 2.0, 3.0])  # Stt = 0: no slope
    assert same_t["n"] == 3 and all(math.isnan(same_t[k]) for k in ("c", "c_err", "x0"))


def test_fit_line_far_from_the_origin_loses_no_precision():
    # The centred sums cancel an offset exactly: with t = 2^20 + k/2 (exact in binary, t - tm exact) and
    # x = 0.1 k, or with t = 0.1 k and x = 2^20 + k/2, the only errors are the few-ulp roundings of the small
    # coordinate: |dc| / c <~ 1e-15.
    k = np.arange(10)
    f = fit_line(2.0**20 + 0.5 * k, 0.1 * k)
    assert f["c"] == pytest.approx(0.2, rel=1e-12)
    g = fit_line(0.1 * k, 2.0**20 + 0.5 * k)
    assert g["c"] == pytest.approx(5.0, rel=1e-12) and g["x0"] == pytest.approx(2.0**20, rel=1e-15)


# ------------------------------------------------------------------------------------------ uniaxial_history

def block_frames(X, ids, times, rate, fields, dt, positions=None, order=None):
    """Frames of a block with reference positions X (N, 2): x = (1 + rate t) X (or ``positions(t)``),
    vx = rate X, the per-particle columns fields(t) -> dict; step = round(t / dt)."""
    out = []
    for t in times:
        x = X * [1.0 + rate * t, 1.0] if positions is None else positions(t)
        v = np.column_stack([rate * X[:, 0], np.zeros(len(X))])
        out.append((int(round(t / dt)), ids, np.ones(len(X), int), x, v, fields(t)))
    return out


# a lattice of spacing 0.5 off the origin: X = 0.1 + 0.5 i (i = -6..6), Y = 0.25 + 0.5 j (j = -6..5);
# the default region, two spacings (|X|, |Y| < 1), holds X in {-0.9, -0.4, 0.1, 0.6} (mean -0.15, not 0) and
# Y in {-0.75, -0.25, 0.25, 0.75}: 16 particles, every one at least 0.1 inside or outside the bound
GX, GY = np.meshgrid(0.1 + 0.5 * np.arange(-6, 7), 0.25 + 0.5 * np.arange(-6, 6))
LATTICE = np.column_stack([GX.ravel(), GY.ravel()])


def test_uniaxial_history_of_an_elastic_stretch_off_centre(tmp_path):
    rate, dt = 0.01, 0.25
    X = LATTICE
    n = len(X)
    region = (np.abs(X[:, 0]) < 1.0) & (np.abs(X[:, 1]) < 1.0)
    assert region.sum() == 16
    # prescribed fields, linear in X so their region means are the values at the mean X0 = -0.15 (ep = 0: no yield)
    def fields(t):
        return {"sxx": 0.2 * t + 0.01 * X[:, 0], "syy": 0.1 * t - 0.02 * X[:, 0], "szz": 0.05 * t + 0 * X[:, 0],
                "seq": 0.3 * t + 0.001 * X[:, 1]}
    times = np.arange(9) * dt
    run = write_run(tmp_path / "run", block_frames(X, np.arange(1, n + 1), times, rate, fields, dt), dt, {})
    u = uniaxial_history(run)
    assert u["region"] == pytest.approx(1.0, rel=1e-15) and u["n_region"] == 16  # two lattice spacings
    assert np.allclose(u["time"], times, rtol=0, atol=0)
    assert np.allclose(u["sxx"], 0.2 * times - 0.0015, rtol=0, atol=1e-15)
    assert np.allclose(u["syy"], 0.1 * times + 0.003, rtol=0, atol=1e-15)
    assert np.allclose(u["szz"], 0.05 * times, rtol=0, atol=1e-15)
    assert np.allclose(u["seq"], 0.3 * times, rtol=0, atol=1e-15)  # mean Y of the region is 0
    assert np.all(u["ep"] == 0.0)
    # homogeneous stretch: the rms x-spread about the (non-zero) mean scales by 1 + rate t
    assert u["strain"][0] == 0.0 and np.allclose(u["strain"], np.log1p(rate * times), rtol=0, atol=1e-14)
    assert u["rate"] == pytest.approx(rate, rel=1e-13)  # vx = rate X
    # never yielded: the yield point is NaN
    for key in ("yield_time", "yield_time_before", "yield_sxx", "yield_strain"):
        assert math.isnan(u[key])
    with pytest.raises(ValueError, match=r"no particle lies within \|x\|, \|y\| < 0.05"):
        uniaxial_history(run, region=0.05)  # the nearest particle is at |X| = 0.1


def test_uniaxial_history_yield_point(tmp_path):
    # ep > 0 first at t = 0.75 (frame 3): yield_time 0.75, the frame before 0.5, sxx there, the log strain
    # ln(1 + rate t) of the homogeneous stretch
    rate, dt = -0.02, 0.25
    X = LATTICE
    ids = np.arange(1, len(X) + 1)
    def fields(t):
        return {"sxx": np.full(len(X), -t), "ep": np.full(len(X), 0.001 if t > 0.6 else 0.0)}
    run = write_run(tmp_path / "run", block_frames(X, ids, np.arange(6) * dt, rate, fields, dt), dt, {})
    u = uniaxial_history(run)
    assert u["yield_time"] == 0.75 and u["yield_time_before"] == 0.5 and u["yield_sxx"] == -0.75
    assert u["yield_strain"] == pytest.approx(math.log1p(rate * 0.75), abs=1e-14)
    # plastic already in the first frame: no frame before the yield point
    def early(t):
        return {"ep": np.full(len(X), 0.001)}
    run = write_run(tmp_path / "early", block_frames(X, ids, np.arange(3) * dt, rate, early, dt), dt, {})
    u = uniaxial_history(run)
    assert u["yield_time"] == 0.0 and math.isnan(u["yield_time_before"]) and u["yield_strain"] == 0.0


def test_uniaxial_history_follows_the_region_by_id(tmp_path):
    # 7 x 7 block of spacing 1, |X|, |Y| <= 3; the region |X|, |Y| < 2 holds the 9 particles |X|, |Y| <= 1.
    # sxx of particle `id` is -0.001 id (t-independent), so a region mean names the particles averaged.
    g = np.arange(-3.0, 4.0)
    gx, gy = np.meshgrid(g, g)
    X = np.column_stack([gx.ravel(), gy.ravel()])
    ids = np.arange(1, 50)
    region = (np.abs(X[:, 0]) < 2) & (np.abs(X[:, 1]) < 2)
    want = -0.001 * ids[region].mean()
    frames = [(0, ids, np.ones(49, int), X, np.zeros((49, 2)), {"sxx": -0.001 * ids})]
    # step 1: particle 1 (a corner, outside the region) deleted; rows written in reverse order
    k = ids != 1
    frames.append((1, ids[k][::-1], np.ones(48, int), X[k][::-1], np.zeros((48, 2)), {"sxx": -0.001 * ids[k][::-1]}))
    # step 2: as many particles as at first, but 1 replaced by a new particle 100 (the rows shift by one)
    ids2 = np.r_[ids[k], 100]
    X2 = np.vstack([X[k], [[10.0, 10.0]]])
    frames.append((2, ids2, np.ones(49, int), X2, np.zeros((49, 2)), {"sxx": -0.001 * ids2}))
    run = write_run(tmp_path / "run", frames, 0.1, {})
    u = uniaxial_history(run, region=2.0)
    assert u["n_region"] == 9
    assert np.allclose(u["sxx"], want, rtol=1e-14, atol=0)  # the same 9 particles in every frame
    assert np.all(u["strain"] == 0.0)  # they have not moved


def test_uniaxial_history_degenerate_spreads(tmp_path):
    # a single column X = 0 (Y = -2..2, spacing 1, region 2: Y in {-1, 0, 1}): no x-spread at first, so no log
    # strain (NaN, even once sheared to x = 0.01 Y), and sum X^2 = 0 leaves the rate undefined (NaN)
    Y = np.arange(-2.0, 3.0)
    X = np.column_stack([np.zeros(5), Y])
    ids = np.arange(1, 6)
    sheared = [(0, ids, np.ones(5, int), X, np.zeros((5, 2)), {}),
               (1, ids, np.ones(5, int), np.column_stack([0.01 * Y, Y]), np.zeros((5, 2)), {})]
    u = uniaxial_history(write_run(tmp_path / "column", sheared, 0.1, {}))
    assert u["n_region"] == 3 and math.isnan(u["rate"]) and np.all(np.isnan(u["strain"]))
    # a 3 x 3 region crushed to zero width (x = 0) in the second frame: ln 0 is no strain, NaN
    g = np.arange(-1.0, 2.0)
    gx, gy = np.meshgrid(g, g)
    X = np.column_stack([gx.ravel(), gy.ravel()])
    ids = np.arange(1, 10)
    crushed = [(0, ids, np.ones(9, int), X, np.zeros((9, 2)), {}),
               (1, ids, np.ones(9, int), X * [0.0, 1.0], np.zeros((9, 2)), {})]
    u = uniaxial_history(write_run(tmp_path / "crushed", crushed, 0.1, {}), region=2.0)
    assert u["strain"][0] == 0.0 and math.isnan(u["strain"][1])


def test_uniaxial_history_rate_of_a_small_block_and_missing_columns(tmp_path):
    # four particles at (+-0.25, +-0.25): sum X^2 = 0.25 (< 1), vx = -0.03 X gives rate -0.03
    X = np.array([[-0.25, -0.25], [0.25, -0.25], [-0.25, 0.25], [0.25, 0.25]])
    f = [(0, np.arange(1, 5), np.ones(4, int), X, np.column_stack([-0.03 * X[:, 0], np.zeros(4)]), {})]
    u = uniaxial_history(write_run(tmp_path / "small", f, 0.1, {}))
    assert u["rate"] == pytest.approx(-0.03, rel=1e-14) and u["n_region"] == 4
    bare = write_run(tmp_path / "bare", [(0, np.arange(1, 5), np.ones(4, int), X, np.zeros((4, 2)), {"ep": np.zeros(4)})],
                     0.1, {}, solid=False)
    dump = re.escape(str(bare / "traj.dump"))
    with pytest.raises(ReadError, match=f"^{dump}: the frame at step 0 lacks the columns sxx, syy, szz, seq$"):
        uniaxial_history(bare)


# ------------------------------------------------------------------------------- solid-block observables

E, NU, RHO, YS, RATE = 25.0, 0.3, 1.0, 0.5, -0.02  # inputs/solid-block.toml (the penetration material)
G_ = E / (2 * (1 + NU))  # 9.6154
K_ = E / (3 * (1 - 2 * NU))  # 20.833
M_ = K_ + 4 * G_ / 3  # 33.654 = E (1 - nu) / ((1 + nu)(1 - 2 nu))
EPS_Y = YS / (2 * G_)  # 0.026


def sxx_exact(t):
    """Uniaxial strain v_x = rate X (solid_theory's module docstring): eps = ln(1 + rate t), sxx = M eps while
    2G |eps| <= Y, then K eps + (2/3) Y sign(eps)."""
    eps = math.log1p(RATE * t)
    return M_ * eps if abs(eps) <= EPS_Y else K_ * eps + (2.0 / 3.0) * YS * math.copysign(1.0, eps)


BLOCK = ["size=24", "width=3", "spacing=1"]


@pytest.fixture(scope="module")
def block_runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("block")
    out = {}
    for case, time in (("p-wave", 1.0), ("s-wave", 1.0), ("uniaxial", 1.5)):
        scene = load_scene("solid-block", [f"case={case}", *BLOCK], {"time": time})
        assert run_scene(scene, root / case, "reference", progress=False)["status"] == "ok"
        out[case] = (scene, root / case)
    return out


@pytest.mark.parametrize("case,speed", [("p-wave", math.sqrt(M_ / RHO)), ("s-wave", math.sqrt(G_ / RHO))],
                         ids=["p-wave", "s-wave"])
def test_block_wave_observables_of_a_short_run(block_runs, case, speed):
    scene, run = block_runs[case]
    o = solid_block.block_observables(scene, run)
    assert set(o) == {"wave_speed", "wave_speed_stderr", "wave_speed_exact"}
    # c_p = sqrt((K + 4G/3) / rho) = 5.8012, c_s = sqrt(G / rho) = 3.1009
    assert o["wave_speed_exact"] == pytest.approx(speed, rel=1e-14)
    # by t = 1 a pulse has travelled at most c t <= 5.8 < 2 w = 6: the halves have not separated, nothing to fit
    assert o["wave_speed"] is None or math.isnan(o["wave_speed"])


def test_block_wave_observables_pass_the_band_and_c_p(monkeypatch):
    # the docstring: the pulse's speed along the centre band |y| < 5, the window ending when the release from the
    # free edges reaches it, which needs c_p; component x for the P wave, y for the S wave
    calls = []

    def fake(run_dir, component, band=None, window=None, c_p=None, width=None, half_length=None, bin_width=None,
             meta=None):
        calls.append((run_dir, component, band, c_p, meta))
        return {"c": 1.25, "c_err": 0.125}

    monkeypatch.setattr(solid_block, "wave_front", fake)
    for case, comp, speed in (("p-wave", "x", math.sqrt(M_)), ("s-wave", "y", math.sqrt(G_))):
        scene = load_scene("solid-block", [f"case={case}", *BLOCK])
        o = solid_block.block_observables(scene, "RUN")
        assert o == {"wave_speed": 1.25, "wave_speed_stderr": 0.125, "wave_speed_exact": pytest.approx(speed)}
        run_dir, component, band, c_p, meta = calls[-1]
        assert (run_dir, component, band) == ("RUN", comp, 5.0)
        assert c_p == pytest.approx(math.sqrt(M_ / RHO), rel=1e-14)
        assert meta == (scene.run.dt, scene.parameters)


def test_block_uniaxial_observables_of_a_short_run(block_runs):
    scene, run = block_runs["uniaxial"]
    o = solid_block.block_observables(scene, run)
    # yield at 1 + rate t = exp(-Y / 2G): t = 1.3, so by t = 1.5 every measure is there
    assert set(o) == {"uniaxial_modulus", "yield_equivalent_stress", "yield_onset_strain", "uniaxial_sxx_final",
                      "uniaxial_sxx_final_exact", "yield_sxx", "yield_sxx_error"}
    # the exact final value at t = 1.5: eps = ln(0.97) = -0.030459, past eps_y: K eps - (2/3) Y = -0.9679
    assert o["uniaxial_sxx_final_exact"] == pytest.approx(sxx_exact(1.5), rel=1e-13)
    assert o["yield_equivalent_stress"] == pytest.approx(YS, abs=1e-9)  # radial return: on the surface
    # the error is measured against the exact value at the first plastic frame, whose strain is the onset strain
    # (compression: eps = -onset)
    t_k = math.expm1(-o["yield_onset_strain"]) / RATE  # 1 + rate t_k = exp(eps_k), eps_k = -onset strain
    at = sxx_exact(t_k)
    assert o["yield_sxx_error"] == pytest.approx((o["yield_sxx"] - at) / abs(at), rel=1e-9, abs=1e-12)
    assert all(isinstance(v, float) and math.isfinite(v) for v in o.values())


def fake_history(t, sxx, seq, ep, calls):
    def fake(run_dir, region=None, meta=None):
        calls.append((run_dir, region, meta))
        return {"time": np.asarray(t, float), "sxx": np.asarray(sxx, float), "seq": np.asarray(seq, float),
                "ep": np.asarray(ep, float)}
    return fake


def test_block_uniaxial_observables_by_hand(monkeypatch):
    # A made-up centre history at t = 0, 0.5, 1, 1.5, 2: elastic (ep = 0) at 0.5 and 1 with sxx = M eps (the
    # exact elastic law, so the least-squares modulus through the origin is M), plastic from 1.5 with seq = Y;
    # sxx at 1.5 is 1 % beyond the exact value there, sxx at 2 is -1.
    scene = load_scene("solid-block", ["case=uniaxial", *BLOCK])
    t = np.array([0.0, 0.5, 1.0, 1.5, 2.0])
    eps = np.log1p(RATE * t)
    s15 = 1.01 * sxx_exact(1.5)
    sxx = [0.0, M_ * eps[1], M_ * eps[2], s15, -1.0]
    calls = []
    monkeypatch.setattr(solid_block, "uniaxial_history",
                        fake_history(t, sxx, [0.0, 0.1, 0.2, YS, YS], [0, 0, 0, 0.004, 0.01], calls))
    o = solid_block.block_observables(scene, "RUN")
    assert calls == [("RUN", 2.0, (scene.run.dt, scene.parameters))]  # the centre |x|, |y| < 2 (the docstring)
    assert o["uniaxial_modulus"] == pytest.approx(M_, rel=1e-13)  # two elastic frames after t = 0 suffice
    assert o["yield_equivalent_stress"] == YS and o["yield_onset_strain"] == pytest.approx(-eps[3], rel=1e-14)
    assert o["yield_sxx"] == s15
    # (1.01 s - s) / |s| = 0.01 sign(s) = -0.01 (compression)
    assert o["yield_sxx_error"] == pytest.approx(-0.01, rel=1e-12)
    assert o["uniaxial_sxx_final"] == -1.0
    # at t = 2: eps = ln(0.96) = -0.040822, plastic: K eps - (2/3) Y
    assert o["uniaxial_sxx_final_exact"] == pytest.approx(sxx_exact(2.0), rel=1e-13)
    # one elastic frame after t = 0 (t = 0 carries no strain): no modulus; NaN stresses (a run that failed at
    # its end) are reported as None (summary.json's null)
    monkeypatch.setattr(solid_block, "uniaxial_history",
                        fake_history([0.0, 0.5, 1.0], [0.0, M_ * eps[1], float("nan")], [0.0, 0.1, YS],
                                     [0.0, 0.0, 0.01], calls))
    o = solid_block.block_observables(scene, "RUN")
    assert "uniaxial_modulus" not in o
    assert o["uniaxial_sxx_final"] is None and o["yield_sxx"] is None and o["yield_sxx_error"] is None
    assert o["yield_equivalent_stress"] == YS


# ---------------------------------------------------------------------------- summary.json, lattice spacing

def test_parameters_that_are_not_a_dict_are_a_read_error(tmp_path):
    run = ball_run(tmp_path / "run")
    (run / "summary.json").write_text(json.dumps({"dt": DT, "parameters": [1, 2]}))
    with pytest.raises(ReadError, match="^" + re.escape(f"{run / 'summary.json'}: parameters is not a dict") + "$"):
        ball_history(run)


def test_lattice_spacing_of_two_particles_and_of_positions_with_z():
    # two particles: the distance between them; one is not enough
    assert lattice_spacing([[0.0, 0.0], [0.5, 0.0]]) == 0.5
    with pytest.raises(ValueError, match="need two particles or more for a spacing"):
        lattice_spacing([[0.0, 0.0]])
    # (N, 3) positions as Frame.x gives them: only x and y count (a square lattice of spacing 0.5 whose z
    # column holds anything)
    g = 0.5 * np.arange(4.0)
    gx, gy = np.meshgrid(g, g)
    z = np.linspace(0.0, 3.0, 16)
    assert lattice_spacing(np.column_stack([gx.ravel(), gy.ravel(), z])) == 0.5


# --------------------------------------------------------------------------- refine_peak, pulse_position

def gauss(x, centre, w=2.0):
    return np.exp(-((np.asarray(x, float) - centre) / w) ** 2)


def test_refine_peak_edges_flat_tops_zeros_and_clipping():
    # the log-parabola vertex is exact for Gaussian samples: ln g is a parabola; here at k = 1 of three samples
    # (the middle of a 3-array is no edge) of a Gaussian centred 0.3 bins to the right
    v = gauss([-1.0, 0.0, 1.0], 0.3)
    assert refine_peak(v, 1) == pytest.approx(0.3, abs=1e-12)
    assert refine_peak(v, 0) == 0.0 and refine_peak(v, 2) == 0.0  # edges of the array: 0
    assert refine_peak([1.0, 1.0, 1.0], 1) == 0.0  # a flat top: no curvature, no offset
    # a zero among the three: the parabola through the values themselves, vertex 0.5 (a - c) / (a - 2b + c)
    assert refine_peak([0.0, 1.0, 0.5], 1) == pytest.approx(0.5 * -0.5 / -1.5, rel=1e-14)
    assert refine_peak([0.5, 1.0, 0.0], 1) == pytest.approx(0.5 * 0.5 / -1.5, rel=1e-14)
    # the offset is held within [-1/2, 1/2] (the docstring), e.g. for a k that is no maximum: ln 1, ln 2, ln 3.5
    # has its vertex 4.7 bins away
    assert refine_peak([1.0, 2.0, 3.5], 1) == 0.5 and refine_peak([3.5, 2.0, 1.0], 1) == -0.5


def test_pulse_position_bins_from_the_origin():
    # integer columns -5..5, bins of width 1 about 0: a Gaussian at 0.6 peaks in bin 1, refined through bins
    # 0, 1, 2 to 0.6 exactly (bins from the origin, bin 0 included)
    x = np.arange(-5.0, 6.0)
    assert pulse_position(x, gauss(x, 0.6), 1.0) == pytest.approx(0.6, abs=1e-12)
    # bins of width 0.5 centred on origin 0.25 + 0.5 k, columns on them: a Gaussian at 0.25 + 0.5 * 3.3 = 1.9
    x = 0.25 + 0.5 * np.arange(-4, 11)
    assert pulse_position(x, gauss(x, 1.9), 0.5, origin=0.25) == pytest.approx(1.9, abs=1e-12)
    # bins holding 1, 2, 1, 3, 1 particles (each bin's particles share x): the means are the samples, 2.2 exactly
    x = np.array([0.0, 1.0, 1.0, 2.0, 3.0, 3.0, 3.0, 4.0])
    assert pulse_position(x, gauss(x, 2.2), 1.0) == pytest.approx(2.2, abs=1e-12)
    # an empty bin (x = 2) is never the peak: the peak at 4.1 is refined through bins 3, 4, 5
    x = np.array([0.0, 1.0, 3.0, 4.0, 5.0])
    assert pulse_position(x, gauss(x, 4.1), 1.0) == pytest.approx(4.1, abs=1e-12)
    # ... not even when every mean is negative (then the parabola through the values: a constant shift leaves
    # a - c and the curvature alone)
    v = gauss(x, 4.1) - 2.0
    a, b, c = v[2], v[3], v[4]
    assert pulse_position(x, v, 1.0) == pytest.approx(4.0 + 0.5 * (a - c) / (a - 2 * b + c), abs=1e-12)
    # the peak in the last bin is not refined (an edge): the bin centre
    x = np.arange(0.0, 6.0)
    assert pulse_position(x, gauss(x, 7.0), 1.0) == 5.0
    # nothing on the x >= origin side: NaN
    assert math.isnan(pulse_position([-3.0, -2.0, -1.0], [1.0, 2.0, 1.0], 1.0))


# -------------------------------------------------------------------------------------------------- wave_front

def pulse_run(path, xs, ys, times, centre, component="x", w=2.0, dt=0.25, other=None, edits=None):
    """A block on the lattice xs x ys (ids row by row), v_component = g(x - centre(t)) (one right-going Gaussian
    pulse of width w, so its peak is at centre(t) exactly); ``other(t)``: the centre of another pulse carried by
    the rows |y| >= 2 instead; ``edits(k, ids, x, v)`` -> (ids, x, v) changes frame k's particles."""
    gx, gy = np.meshgrid(np.asarray(xs, float), np.asarray(ys, float))
    X = np.column_stack([gx.ravel(), gy.ravel()])
    n = len(X)
    frames = []
    for k, t in enumerate(times):
        v = np.zeros((n, 2))
        bump = gauss(X[:, 0], centre(t), w)
        if other is not None:
            bump = np.where(np.abs(X[:, 1]) >= 2.0, gauss(X[:, 0], other(t), w), bump)
        v[:, "xy".index(component)] = bump
        ids, x = np.arange(1, n + 1), X.copy()
        if edits is not None:
            ids, x, v = edits(k, ids, x, v)
        frames.append((int(round(t / dt)), ids, np.ones(len(ids), int), x, v, {}))
    return write_run(path, frames, dt, {})


def test_wave_front_defaults_on_an_offset_lattice_of_spacing_half(tmp_path):
    # columns x = 0.25 + 0.5 i (-9.75..9.75), rows y = 0.25 + 0.5 j (-1.75..1.75): spacing s = 0.5, so the band
    # is |y| < 2 s = 1 (4 rows), bins of width s about the column nearest x = 0 (-0.25: on the columns, so the
    # log-parabola is exact), L/2 = max |x0| + s/2 = 10; the pulse at 0.3 + 1.5 t
    times = np.arange(25) * 0.25
    run = pulse_run(tmp_path / "run", 0.25 + 0.5 * np.arange(-20, 20), 0.25 + 0.5 * np.arange(-4, 4), times,
                    lambda t: 0.3 + 1.5 * t)
    f = wave_front(run, "x")
    assert f["band"] == 1.0 and f["bin_width"] == 0.5 and f["half_length"] == 10.0 and f["component"] == "x"
    ok = 0.3 + 1.5 * times >= 0.0  # every frame: the peak is on the x > 0 side
    assert np.allclose(f["x_peak"][ok], 0.3 + 1.5 * times[ok], rtol=0, atol=1e-10)
    assert f["c"] == pytest.approx(1.5, rel=1e-10) and f["x0"] == pytest.approx(0.3, abs=1e-9)
    # the default width: sqrt(2 <x^2>) of the first frame's pulse, <x^2> = w^2/2 + 0.3^2 (the lattice samples it
    # exactly to ~exp(-(pi w / s)^2); its tails beyond |x| = 9.75 are ~exp(-22))
    assert f["width"] == pytest.approx(math.sqrt(4.0 + 2 * 0.09), rel=1e-9)


def test_wave_front_takes_the_given_band_width_bins_and_length(tmp_path):
    times = np.arange(13) * 0.25
    run = pulse_run(tmp_path / "run", np.arange(-20.0, 21.0), np.arange(-3.0, 4.0), times, lambda t: 0.5 + 1.25 * t)
    f = wave_front(run, "x", band=1.5, width=2.0, bin_width=0.5, half_length=12.0)
    assert (f["band"], f["width"], f["bin_width"], f["half_length"]) == (1.5, 2.0, 0.5, 12.0)
    assert f["component"] == "x"


def test_wave_front_uses_only_the_rows_inside_the_band(tmp_path):
    # integer lattice, default band |y| < 2: rows |y| = 2, 3 carry a slower pulse (1.5 + 0.5 t); the band's
    # pulse, at 1.5 + 1.25 t (off the edge bin 0 from the start), is measured alone (exactly)
    times = np.arange(17) * 0.25
    run = pulse_run(tmp_path / "run", np.arange(-20.0, 21.0), np.arange(-3.0, 4.0), times, lambda t: 1.5 + 1.25 * t,
                    other=lambda t: 1.5 + 0.5 * t)
    f = wave_front(run, "x")
    assert f["band"] == 2.0
    assert np.allclose(f["x_peak"], 1.5 + 1.25 * times, rtol=0, atol=1e-10)
    assert f["n_used"] > 2 and f["c"] == pytest.approx(1.25, rel=1e-10)


def test_wave_front_follows_the_band_by_id(tmp_path):
    # frame 3: particle 1 (the corner (-20, -3), outside the band) deleted; frame 5: it is back as a new particle
    # 1000 (as many particles as at first, other ids): the band's particles are matched by id either way
    def edits(k, ids, x, v):
        if k == 3:
            return ids[1:], x[1:], v[1:]
        if k >= 5:
            return np.r_[ids[1:], 1000], np.vstack([x[1:], [[-20.0, -3.0]]]), np.vstack([v[1:], [[0.0, 0.0]]])
        return ids, x, v
    times = np.arange(13) * 0.25
    for comp in ("x", "y"):
        run = pulse_run(tmp_path / comp, np.arange(-20.0, 21.0), np.arange(-3.0, 4.0), times,
                        lambda t: 1.5 + 1.25 * t, component=comp, edits=edits)
        f = wave_front(run, comp, width=2.0)
        assert np.allclose(f["x_peak"], 1.5 + 1.25 * times, rtol=0, atol=1e-10)


def test_wave_front_window_edges(tmp_path):
    # One pulse at x = t on integer columns (frames at t = 0, 1, ..., 12): every sample is symmetric about a
    # column, so x_peak = t exactly.  width 2: separated once x_peak > 2 w = 4, from t = 5 (4 is not beyond);
    # L/2 = 10: the window ends at the first x_peak >= 0.8 L/2 = 8, t = 8 (excluded).
    times = np.arange(13.0)
    run = pulse_run(tmp_path / "run", np.arange(-20.0, 21.0), np.arange(-3.0, 4.0), times, lambda t: t, dt=1.0)
    f = wave_front(run, "x", width=2.0, half_length=10.0)
    assert np.array_equal(f["x_peak"], times)
    assert f["window"] == [5.0, 8.0] and f["n_used"] == 3 and f["c"] == pytest.approx(1.0, rel=1e-14)
    # L/2 = 5: 0.8 L/2 = 4 is passed already when the pulses separate (t = 5): the window ends where it starts
    g = wave_front(run, "x", width=2.0, half_length=5.0)
    assert g["window"] == [5.0, 5.0] and g["n_used"] == 0 and math.isnan(g["c"])


def test_wave_front_of_a_block_at_rest_and_bad_inputs(tmp_path):
    # no motion in the first frame: no width (NaN), no separated pulse, nothing fitted
    times = np.arange(5) * 0.25
    run = pulse_run(tmp_path / "rest", np.arange(-5.0, 6.0), np.arange(-2.0, 3.0), times, lambda t: 0.0)
    rest = write_run(tmp_path / "still", [(k, *fr[1:4], np.zeros_like(fr[4]), {}) for k, fr in
                                          enumerate(ball_frames(3))], 0.25, {})
    f = wave_front(rest, "x")
    assert math.isnan(f["width"]) and f["n_used"] == 0 and math.isnan(f["c"])
    with pytest.raises(ValueError, match="component must be 'x' or 'y', got 'z'"):
        wave_front(run, "z")
    with pytest.raises(ValueError, match=r"no particle lies in the band \|y\| < 0.1"):
        wave_front(pulse_run(tmp_path / "off", np.arange(-5.0, 6.0), [-0.5, 0.5], times, lambda t: 0.0), "x",
                   band=0.1)
    (run / "traj.dump").write_text("")
    with pytest.raises(ReadError, match=re.escape(f"trajectory {str(run / 'traj.dump')!r} holds no frame")):
        wave_front(run, "x")


def test_history_of_a_dump_that_restarts_from_an_earlier_step(tmp_path):
    # a dump whose steps go 0, 4, 3, 5 (appended after a restart from an earlier step): the reader yields each
    # step beyond the last read, 0, 4, 5, so the frame chosen for t = 1.5 (step 3 at dt = 0.5) must be one of
    # those: the nearest, step 4 (t = 2)
    frames = ball_frames(1) + ball_frames(1, first_step=4) + ball_frames(1, first_step=3) + ball_frames(1, first_step=5)
    run = write_run(tmp_path / "r", frames, DT, {"ball_radius": R_BALL, "spacing": SPACING})
    h = history(run, (1.5,))
    assert h["step"][0] == 4 and h["time"][0] == 2.0
    assert h["ball_vy"][0] == ball_vy(2.0)  # vy = -1 + t/2, exact in binary
