"""Every speed comparison of twoview, one after another, each in its own process; then the ratios in one table.

  bench_lammps_overhead.py  twoview run against bare lmp on one deck
  bench_force_cost.py       reference (compiled and NumPy) against LAMMPS per force evaluation; list builds
  bench_verlet_run.py       a whole Verlet run on both engines
  bench_spam_cost.py        smooth particles: reference against LAMMPS's SPH package
  bench_threads.py          LAMMPS with 2 OpenMP threads against 1, per scene kind
  bench_lammps_rk4.py       RK4 on LAMMPS forces (twoview's driver) against fix nve, per force evaluation
  bench_paper_size.py       (--paper) the paper-size free expansion end to end

Run:  .venv/bin/python benchmarks/run_all.py [--paper] [--only NAME ...]
Timings are wall-clock on whatever the machine is doing: the first line of each
benchmark gives its cores and load average.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
SUITE = ["bench_lammps_overhead.py", "bench_force_cost.py", "bench_verlet_run.py", "bench_spam_cost.py",
         "bench_threads.py", "bench_lammps_rk4.py"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paper", action="store_true", help="also the paper-size free expansion (minutes)")
    ap.add_argument("--only", nargs="*", default=(), help="benchmark file names (or parts of them) to run")
    args = ap.parse_args()
    names = SUITE + (["bench_paper_size.py"] if args.paper else [])
    if args.only:
        names = [n for n in names if any(o in n for o in args.only)]
    lines, failed = [], []
    for name in names:
        print(f"== {name}", flush=True)
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, str(HERE / name)], cwd=HERE, capture_output=True, text=True)
        print(proc.stdout, end="")
        if proc.returncode:
            failed.append(name)
            print(proc.stderr[-2000:], file=sys.stderr)
        print(f"   ({time.perf_counter() - t0:.0f} s)", flush=True)
        lines += [ln for ln in proc.stdout.splitlines() if ln.startswith(("RATIO", "PAPER", "EXPONENT", "BUILD"))]
    print("\n== summary")
    print("\n".join(lines))
    if failed:
        print("failed: " + ", ".join(failed))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
