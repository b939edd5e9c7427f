"""OpenMP threads on the LAMMPS engine: seconds per step with 1 and with 2 threads of one rank, per scene kind.

Each scene at a size where threads can pay (thousands of particles), no
output, the two thread counts interleaved; speed-up = t(1 thread) / t(2).
Threads need idle cores: on a shared 2-core machine a second thread that
waits for the CPU makes every step wait at the barrier.

Run:  .venv/bin/python benchmarks/bench_threads.py [--pairs 3]
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

from common import interleaved, machine_line, ratio_line

from twoview.engines import get_engine
from twoview.scenes import load_scene
from twoview.workflows.run import prepare

CASES = {
    "free-expansion": ["n=16384"],
    "md-column": ["n=5000"],
    "sph-gas": ["n=16384"],
    "spam-column": ["n=2560"],
    "chain": ["n=4096"],
}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--steps", type=int, default=50)
    args = ap.parse_args(argv)
    print(machine_line())
    print(f"LAMMPS seconds per step, 1 rank, 1 against 2 OpenMP threads, {args.steps} steps, no output")
    eng = get_engine("lammps")
    with tempfile.TemporaryDirectory() as tmp:
        for name, sets in CASES.items():
            scenes = {t: prepare(load_scene(name, [*sets, f"lammps.threads={t}"], {"integrator": "verlet"}),
                                 "lammps")[0] for t in (1, 2)}

            def cost(t):
                return lambda: eng.step_cost(scenes[t], Path(tmp), args.steps)["seconds_per_step"]

            t1, t2, ratios = interleaved(cost(1), cost(2), args.pairs)
            print(f"  {name}: 1 thread {' '.join(f'{t:.4g}' for t in t1)}; 2 threads {' '.join(f'{t:.4g}' for t in t2)}")
            print(ratio_line(f"threads: {name} speed-up with 2", ratios))


if __name__ == "__main__":
    os.environ.pop("OMP_NUM_THREADS", None)
    main()
