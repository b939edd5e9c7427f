"""Trajectory analysis streams frames: memory does not grow with the number of frames."""

import json
import tracemalloc

import numpy as np

from twoview.analysis.entropy import stream_frames
from twoview.trajio import write_frame


def _run_dir(path, frames, n=200):
    path.mkdir()
    rng = np.random.default_rng(0)
    with open(path / "traj.dump", "w") as fh:
        for k in range(frames):
            write_frame(fh, k, [0, 0, -1], [20, 20, 1], (True, True, True), np.arange(1, n + 1), np.ones(n, int),
                        rng.uniform(0, 20, (n, 2)), rng.normal(size=(n, 2)))
    (path / "summary.json").write_text(json.dumps({"dt": 0.1, "n_particles": n}))
    return path


def _peak(run_dir):
    tracemalloc.start()
    count = sum(1 for _ in stream_frames(run_dir))
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return count, peak


def test_peak_memory_is_independent_of_frame_count(tmp_path):
    c10, p10 = _peak(_run_dir(tmp_path / "a", 10))
    c200, p200 = _peak(_run_dir(tmp_path / "b", 120))
    assert (c10, c200) == (10, 120)
    # One frame of 200 particles is ~15 kB of arrays; 110 more frames held in memory would add > 1.5 MB.
    assert p200 < p10 + 500_000
