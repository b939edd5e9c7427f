"""The paper-size free expansion (Hoover 2007, Figs. 5-7: N = 16384, t = 128, dt = 0.05) end to end.

`twoview run free-expansion` as a user types it: LAMMPS (Verlet, the exact
potential; 1 and 2 OpenMP threads) and the reference engine (the paper's RK4).
Each run is one process; the times are the summaries' wall_seconds and the
whole command's wall time.  Minutes of machine time: not part of the default suite.

Run:  .venv/bin/python benchmarks/bench_paper_size.py [--only lammps|reference] [extra twoview run options]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import machine_line

BIN = Path(sys.executable).parent
RUNS = {"lammps, 1 thread": ["--engine", "lammps"],
        "lammps, 2 threads": ["--engine", "lammps", "--threads", "2"],
        "reference, rk4": ["--engine", "reference"]}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", choices=("lammps", "reference"))
    args, extra = ap.parse_known_args(argv)
    print(machine_line())
    print("free-expansion as the scene file gives it (N = 16384, t = 128): seconds")
    with tempfile.TemporaryDirectory() as tmp:
        for k, (label, opts) in enumerate(RUNS.items()):
            if args.only and not label.startswith(args.only):
                continue
            out = Path(tmp) / f"r{k}"
            t0 = time.perf_counter()
            subprocess.run([BIN / "twoview", "run", "free-expansion", *opts, *extra, "-q", "-o", out], check=True,
                           capture_output=True)
            whole = time.perf_counter() - t0
            s = json.loads((out / "summary.json").read_text())
            print(f"PAPER {label:20s} run {s['wall_seconds']:7.1f}  command {whole:7.1f}  status {s['status']}  "
                  f"{s['steps_completed']} steps, energy error {s['energy']['max_abs_rel_error']:.2e}", flush=True)


if __name__ == "__main__":
    main()
