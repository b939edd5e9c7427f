"""Dump writing and the two readers (float64 text, MDAnalysis)."""


import numpy as np
import pytest

from twoview.errors import ReadError
from twoview.trajio import iter_frames, last_frame, open_universe, write_frame


def _write(path, frames, rng):
    with open(path, "w") as fh:
        for step in frames:
            x = rng.uniform(0, 8, (5, 2))
            v = rng.normal(size=(5, 2))
            ids = np.array([3, 1, 5, 2, 4])
            write_frame(fh, step, [0, 0, -4], [8, 8, 4], (True, True, True), ids, np.ones(5, int), x, v)
            yield step, ids, x, v


def test_float64_round_trip_is_exact(tmp_path):
    rng = np.random.default_rng(2)
    written = list(_write(tmp_path / "t.dump", [0, 10, 20], rng))
    frames = list(iter_frames(tmp_path / "t.dump"))
    assert [f.step for f in frames] == [0, 10, 20]
    for (step, ids, x, v), fr in zip(written, frames):
        order = np.argsort(ids)
        assert np.array_equal(fr.ids, ids[order])
        assert np.array_equal(fr.x[:, :2], x[order]) and np.all(fr.x[:, 2] == 0)  # %.17g round-trips doubles
        assert np.array_equal(fr.v[:, :2], v[order])
        assert fr.periodic == (True, True, True)
    assert last_frame(tmp_path / "t.dump").step == 20


def test_mdanalysis_reads_our_dump_to_float32(tmp_path):
    rng = np.random.default_rng(3)
    written = list(_write(tmp_path / "t.dump", [0, 5], rng))
    u = open_universe(tmp_path / "t.dump", dt=0.1)
    assert len(u.trajectory) == 2 and len(u.atoms) == 5
    for (step, ids, x, v), ts in zip(written, u.trajectory):
        order = np.argsort(ids)
        pos = u.atoms.positions[np.argsort(u.atoms.ids)]
        # MDAnalysis shifts the box to start at 0 (here z from -4) and stores float32.
        assert np.allclose(pos[:, :2], x[order], atol=1e-5)
        assert np.allclose(pos[:, 2], 4.0, atol=1e-5)


def test_truncated_dump_is_a_read_error(tmp_path):
    rng = np.random.default_rng(4)
    list(_write(tmp_path / "t.dump", [0], rng))
    text = (tmp_path / "t.dump").read_text().splitlines()
    (tmp_path / "cut.dump").write_text("\n".join(text[:-2]) + "\n")
    with pytest.raises(ReadError):
        list(iter_frames(tmp_path / "cut.dump"))
    with pytest.raises(ReadError, match="does not exist"):
        list(iter_frames(tmp_path / "none.dump"))


def test_last_frame_is_the_last_frame_iter_frames_yields(tmp_path):
    """A run restarted from step 10 repeats frame 10 (with other data here); the last yielded frame is the first
    step-10 frame, and last_frame, which parses one frame only, returns exactly it."""
    from twoview.trajio import iter_frames, last_frame, write_frame

    path = tmp_path / "t.dump"
    ids, types = np.arange(1, 4), np.ones(3, dtype=int)
    with path.open("w") as fh:
        for k, step in enumerate((0, 10, 10, 5)):
            x = np.full((3, 2), float(k))
            write_frame(fh, step, (0, 0, 0), (1, 1, 1), (True, True, True), ids, types, x, np.zeros((3, 2)))
    frames = list(iter_frames(path))
    last = last_frame(path)
    assert [f.step for f in frames] == [0, 10] and last.step == 10
    assert np.array_equal(last.x, frames[-1].x) and float(last.x[0, 0]) == 1.0
    text = path.read_text()
    path.write_text(text[:-12])  # the last frame loses part of its last row: a truncated file
    with pytest.raises(ReadError, match="truncated"):
        last_frame(path)
    path.write_text("".join(text.splitlines(keepends=True)[:-2]))  # ... or its last two rows
    with pytest.raises(ReadError, match="truncated"):
        last_frame(path)
