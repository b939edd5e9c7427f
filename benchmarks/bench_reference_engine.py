"""Whole reference-engine runs, side by side with another checkout of twoview (e.g. an earlier commit).

Each case is a ``twoview run ... --engine reference`` of a built-in scene; the
time is the run's own ``wall_seconds`` (the engine's loop with its output,
without Python start-up).  With ``--against DIR`` (the ``src`` folder of
another checkout, e.g. ``git worktree add /tmp/old <commit>`` then
``/tmp/old/src``) every case runs alternately on both trees, ``--repeats``
times, and the median ratio new/old is printed: the two codes share the
machine's state, so the ratio is fair even when the absolute times drift.

Run:  .venv/bin/python benchmarks/bench_reference_engine.py [--against /tmp/old/src] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parents[1] / "src"
CASES = {
    "chain rk4 (8 particles, 10240 steps)": ["chain"],
    "free-expansion verlet (n = 4096, 200 steps)": ["free-expansion", "--set", "n=4096", "--integrator", "verlet",
                                                    "--steps", "200"],
    "free-expansion rk4 (n = 4096, 50 steps)": ["free-expansion", "--set", "n=4096", "--steps", "50"],
    "md-column verlet (n = 800, 1000 steps)": ["md-column", "--set", "n=800", "--set", "width=20", "--integrator",
                                               "verlet", "--steps", "1000"],
    "spam-free-expansion rk4 (n = 1024, 100 steps)": ["spam-free-expansion", "--set", "n=1024", "--steps", "100"],
    "sph-gas verlet (n = 1024, 500 steps)": ["sph-gas"],
}


def run_once(src: Path, args: list[str]) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "PYTHONPATH": str(src)}
        cmd = [sys.executable, "-m", "twoview", "run", *args, "--engine", "reference", "-q", "-o", f"{tmp}/run"]
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
        if proc.returncode != 0:
            raise SystemExit(f"{' '.join(args)} failed on {src}: {proc.stderr.strip()}")
        return float(json.loads(Path(f"{tmp}/run/summary.json").read_text())["wall_seconds"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", type=Path, help="src folder of another checkout to compare with")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    trees = {"this": HERE} | ({"other": args.against.resolve()} if args.against else {})
    print(f"{'case':48s} " + " ".join(f"{k + ' s':>10s}" for k in trees) + ("  this/other" if args.against else ""))
    for name, case in CASES.items():
        times = {k: [] for k in trees}
        for _ in range(args.repeats):
            for k, src in trees.items():
                times[k].append(run_once(src, case))
        med = {k: statistics.median(v) for k, v in times.items()}
        ratio = f"  {statistics.median(a / b for a, b in zip(times['this'], times['other'])):10.3f}" \
            if args.against else ""
        print(f"{name:48s} " + " ".join(f"{med[k]:10.3f}" for k in trees) + ratio, flush=True)


if __name__ == "__main__":
    main()
