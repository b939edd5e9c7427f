"""Run-directory readers of analysis.frames and the interpenetration series, on tiny hand-written runs.

Every expected value follows from the positions written here by hand."""

import json
import math

import numpy as np
import pytest

from twoview.analysis.frames import dump_geometry, frame_times, pick_frames, run_masses, snapshots, stream_frames
from twoview.analysis.mixing import interpenetration_series
from twoview.errors import InputError, ReadError
from twoview.trajio import write_frame


def write_run(path, frames, dt=0.5, box=(4.0, 2.0), summary=None, periodic=(True, True, False), z=None):
    """frames: list of (step, ids, types, x (n, 2)); velocities are x / 10."""
    path.mkdir(parents=True, exist_ok=True)
    with (path / "traj.dump").open("w") as fh:
        for step, ids, types, x in frames:
            x = np.asarray(x, float)
            x3 = np.column_stack([x, np.zeros(len(x)) if z is None else z])
            write_frame(fh, step, [0, 0, -0.5], [box[0], box[1], 0.5], periodic, ids, types, x3, x3 / 10)
    (path / "summary.json").write_text(json.dumps({"dt": dt, **(summary or {})}))
    return path


# Two cells of width 2 along x (box 4 x 2, h = 2): particles 1, 2 in the left cell, 3, 4 in the right.
LEFT_RIGHT = np.array([[0.5, 1.0], [1.5, 1.0], [2.5, 1.0], [3.5, 1.0]])


def test_interpenetration_series_times_and_values(tmp_path):
    ids = np.arange(1, 5)
    separated = (10, ids, [1, 1, 2, 2], LEFT_RIGHT)
    mixed = (30, ids, [1, 2, 1, 2], LEFT_RIGHT)
    run = write_run(tmp_path / "run", [separated, mixed], dt=0.25)
    s = interpenetration_series(run, h=2.0)
    # times are step * dt; separated labels give 0, one of each label in both cells gives H(1/2)/ln 2 = 1
    assert s["time"].tolist() == [2.5, 7.5]
    assert s["interpenetration"][0] == 0.0
    assert s["interpenetration"][1] == pytest.approx(1.0, abs=1e-15)
    assert s["last_frame"].step == 30


def test_interpenetration_series_weights_by_the_summary_masses(tmp_path):
    # Left cell: type 1 (mass 3) and type 2 (mass 1), so f = 1/4; right cell holds type 1 only.
    # I = (4 H(1/4) + 0) / (4 + 3) / ln 2 with cell masses 4 and 3.
    ids = np.arange(1, 5)
    run = write_run(tmp_path / "run", [(0, ids, [1, 2, 1, 1], LEFT_RIGHT)],
                    summary={"masses_by_type": {"1": 3.0, "2": 1.0}})
    f = 0.25
    hmix = -(f * math.log(f) + (1 - f) * math.log(1 - f))
    expected = 4 * hmix / 10.0 / math.log(2)
    assert interpenetration_series(run, 2.0)["interpenetration"][0] == pytest.approx(expected, rel=1e-14)
    # without the record every particle weighs 1: left cell f = 1/2, cells of mass 2 and 2
    plain = write_run(tmp_path / "plain", [(0, ids, [1, 2, 1, 1], LEFT_RIGHT)])
    assert interpenetration_series(plain, 2.0)["interpenetration"][0] == pytest.approx(0.5, rel=1e-14)


def test_interpenetration_series_of_an_empty_dump_is_refused(tmp_path):
    run = write_run(tmp_path / "run", [])
    with pytest.raises(ReadError) as err:
        interpenetration_series(run, 1.0)
    assert str(err.value) == f"trajectory {str(run / 'traj.dump')!r} holds no frame"


def test_snapshots_picks_the_nearest_frame_to_each_time(tmp_path):
    ids = np.arange(1, 3)
    frames = [(k, ids, [1, 1], [[0.1 * k, 0.2], [0.3, 0.05 * k]]) for k in (0, 4, 8, 12)]
    run = write_run(tmp_path / "run", frames)
    # dt = 0.5: frame times 0, 2, 4, 6; 2.9 is nearest 2 (step 4), 4.2 nearest 4 (step 8), 100 nearest 6
    got = snapshots(run, 0.5, [2.9, 4.2, 100.0, 0.0])
    assert [t for t, _ in got] == [2.0, 4.0, 6.0, 0.0]
    np.testing.assert_array_equal(got[0][1], [[0.4, 0.2], [0.3, 0.2]])
    np.testing.assert_array_equal(got[1][1], [[0.8, 0.2], [0.3, 0.4]])
    assert got[2][1].shape == (2, 2)
    # a tie (1.0 between 0 and 2) keeps the earlier frame
    assert snapshots(run, 0.5, [1.0])[0][0] == 0.0


def test_snapshots_positions_are_copies_in_id_order(tmp_path):
    run = write_run(tmp_path / "run", [(0, [2, 1], [1, 1], [[1.0, 1.5], [0.25, 0.75]])])
    (t, x), = snapshots(run, 1.0, [0.0])
    np.testing.assert_array_equal(x, [[0.25, 0.75], [1.0, 1.5]])
    assert x.flags.c_contiguous and x.base is None


def test_run_masses_from_summary_default_and_given(tmp_path):
    run = write_run(tmp_path / "run", [], summary={"masses_by_type": {"1": 2.5, "2": 0.5}})
    np.testing.assert_array_equal(run_masses(run, [2, 1, 1]), [0.5, 2.5, 2.5])
    np.testing.assert_array_equal(run_masses(run, [1, 2], masses=7.0), [7.0, 7.0])
    np.testing.assert_array_equal(run_masses(run, [1, 2], masses=[1.0, 3.0]), [1.0, 3.0])
    plain = write_run(tmp_path / "plain", [])
    out = run_masses(plain, [1, 2, 3])
    np.testing.assert_array_equal(out, [1.0, 1.0, 1.0])
    out[0] = 9.0  # a writable copy, not a broadcast view
    assert out.dtype == np.float64


def test_run_masses_errors_name_the_problem(tmp_path):
    run = write_run(tmp_path / "run", [], summary={"masses_by_type": {"1": 2.5}})
    with pytest.raises(ReadError, match=r"summary.json: masses_by_type \{'1': 2.5\} does not cover the types"):
        run_masses(run, [1, 2])
    with pytest.raises(InputError, match="^2 masses given for a trajectory of 3 particles$"):
        run_masses(run, [1, 1, 1], masses=[1.0, 2.0])


def test_dump_geometry_reads_the_first_frame(tmp_path):
    run = write_run(tmp_path / "run", [(0, [1, 2], [2, 1], [[0.5, 0.5], [1.0, 1.0]]),
                                       (5, [1, 2], [2, 1], [[0.6, 0.5], [1.0, 1.1]])], box=(3.0, 7.0))
    geo = dump_geometry(run / "traj.dump")
    assert geo["lo"].tolist() == [0.0, 0.0, -0.5] and geo["hi"].tolist() == [3.0, 7.0, 0.5]
    assert geo["periodic"] == (True, True, False)
    assert geo["n"] == 2 and geo["types"].tolist() == [2, 1]


def test_dump_geometry_refusals(tmp_path):
    empty = write_run(tmp_path / "empty", [])
    with pytest.raises(ReadError) as err:
        dump_geometry(empty / "traj.dump")
    assert str(err.value) == f"trajectory {str(empty / 'traj.dump')!r} holds no frame"
    walls = write_run(tmp_path / "walls", [(0, [1], [1], [[0.5, 0.5]])], periodic=(True, False, False))
    with pytest.raises(InputError, match="needs a box periodic in x and y"):
        dump_geometry(walls / "traj.dump")
    walls_x = write_run(tmp_path / "wallsx", [(0, [1], [1], [[0.5, 0.5]])], periodic=(False, True, False))
    with pytest.raises(InputError, match="needs a box periodic in x and y"):
        dump_geometry(walls_x / "traj.dump")
    thick = write_run(tmp_path / "thick", [(0, [1, 2], [1, 1], [[0.5, 0.5], [1, 1]])], z=[0.0, 0.1])
    with pytest.raises(InputError, match="two-dimensional, but particles have different z"):
        dump_geometry(thick / "traj.dump")
    flat = write_run(tmp_path / "flat", [(0, [1, 2], [1, 1], [[0.5, 0.5], [1, 1]])], z=[0.2, 0.2])
    assert dump_geometry(flat / "traj.dump")["n"] == 2


def test_frame_times_are_steps_times_dt(tmp_path):
    run = write_run(tmp_path / "run", [(k, [1], [1], [[0.5, 0.5]]) for k in (0, 3, 10)], dt=0.125)
    assert frame_times(run).tolist() == [0.0, 0.375, 1.25]


def test_pick_frames_default_and_nearest():
    times = np.arange(11) * 0.5  # 0 .. 5
    assert pick_frames(times) == [0, 2, 5, 8, 10]  # round(linspace(0, 10, 5)) = 0, 2.5->2, 5, 7.5->8, 10
    assert pick_frames(np.array([0.0, 1.0, 2.0])) == [0, 1, 2]
    assert pick_frames(times, [0.74, 0.76, 9.0]) == [1, 2, 10]
    assert pick_frames(times, 2.0) == [4]
    with pytest.raises(ReadError, match="holds no frame"):
        pick_frames(np.array([]))
    for bad in ([], [float("nan")], [1.0, float("inf")]):
        with pytest.raises(InputError, match="non-empty list of finite numbers"):
            pick_frames(times, bad)


def test_stream_frames_float64_id_order_and_every(tmp_path):
    frames = [(k, [2, 1], [1, 1], [[1.0 + k, 0.5], [0.25, 1.5]]) for k in range(4)]
    run = write_run(tmp_path / "run", frames, dt=0.5, box=(8.0, 2.0))
    got = list(stream_frames(run))
    assert [g[0] for g in got] == [0, 1, 2, 3]
    assert [g[1] for g in got] == pytest.approx([0.0, 0.5, 1.0, 1.5])
    x, v = got[2][2], got[2][3]
    assert x.dtype == np.float64 and x.shape == (2, 2)
    np.testing.assert_allclose(x, [[0.25, 1.5], [3.0, 0.5]], atol=1e-6)  # float32 through MDAnalysis
    np.testing.assert_allclose(v, [[0.025, 0.15], [0.3, 0.05]], atol=1e-7)
    assert [g[0] for g in stream_frames(run, every=2)] == [0, 2]
    assert [g[0] for g in stream_frames(run, frames=[3, 1])] == [3, 1]
    with pytest.raises(InputError, match="every must be a positive integer; got 0"):
        list(stream_frames(run, every=0))


def test_stream_frames_adds_back_the_lower_bound(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    with (run / "traj.dump").open("w") as fh:
        write_frame(fh, 0, [-3.0, 10.0, -0.5], [3.0, 14.0, 0.5], (True, True, False), [1], [1],
                    np.array([[-2.0, 11.0, 0.0]]), np.zeros((1, 3)))
    (run / "summary.json").write_text(json.dumps({"dt": 1.0}))
    (_, _, x, _), = stream_frames(run)
    np.testing.assert_allclose(x, [[-2.0, 11.0]], atol=1e-5)


def test_stream_frames_needs_velocities(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "traj.dump").write_text("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp pp\n"
                                   "0 4\n0 4\n-0.5 0.5\nITEM: ATOMS id type x y z\n1 1 1.0 2.0 0.0\n")
    (run / "summary.json").write_text(json.dumps({"dt": 1.0}))
    with pytest.raises(ReadError) as err:
        list(stream_frames(run))
    assert str(err.value) == f"{run / 'traj.dump'}: frame 0 has no velocities (vx vy vz columns)"
