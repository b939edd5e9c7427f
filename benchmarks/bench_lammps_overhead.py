"""twoview's own cost on the LAMMPS path: `twoview run --engine lammps` against bare `lmp -in in.lmp` on one deck.

The deck is what `twoview deck` writes (free expansion, Verlet, with thermo.csv
every step and the dump), so both sides do the same LAMMPS work.  Three ratios,
each the median of interleaved pairs:
  * whole command: `twoview run` (Python start, deck, run, summary, analyses)
    against `lmp -in in.lmp` (process start included on both sides);
  * run only: twoview's wall_seconds (summary.json) against lmp's wall time;
  * LAMMPS loop: the "Loop time" lines of the two log.lammps files (what the
    run sections themselves took).

Run:  .venv/bin/python benchmarks/bench_lammps_overhead.py [--n 4096] [--steps 2000] [--pairs 3]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import interleaved, machine_line, median, ratio_line

BIN = Path(sys.executable).parent


def loop_time(log: Path) -> float:
    return sum(float(m) for m in re.findall(r"Loop time of ([0-9.eE+-]+) on", log.read_text()))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=4096)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args(argv)
    sets = ["--set", f"n={args.n}", "--integrator", "verlet", "--steps", str(args.steps),
            "--set", f"lammps.threads={args.threads}"]
    print(machine_line())
    print(f"free expansion, n = {args.n}, {args.steps} Verlet steps, {args.threads} thread(s); seconds")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        subprocess.run([BIN / "twoview", "deck", "free-expansion", *sets, "-q", "-o", tmp / "deck"], check=True,
                       capture_output=True)
        count = {"k": 0}
        rec: dict[str, list] = {"tw_run": [], "tw_loop": [], "lmp_loop": []}

        def bare() -> float:
            d = tmp / "bare"
            shutil.rmtree(d, ignore_errors=True)
            shutil.copytree(tmp / "deck", d)
            t0 = time.perf_counter()
            subprocess.run([BIN / "lmp", "-in", "in.lmp", "-screen", "none", "-nocite"], cwd=d, check=True,
                           stdout=subprocess.DEVNULL)
            wall = time.perf_counter() - t0
            rec["lmp_loop"].append(loop_time(d / "log.lammps"))
            return wall

        def twoview() -> float:
            count["k"] += 1
            d = tmp / f"tw{count['k']}"
            t0 = time.perf_counter()
            subprocess.run([BIN / "twoview", "run", "free-expansion", *sets, "--engine", "lammps", "-q", "-o", d],
                           check=True, capture_output=True)
            wall = time.perf_counter() - t0
            s = json.loads((d / "summary.json").read_text())
            assert s["status"] == "ok", s["message"]
            rec["tw_run"].append(s["wall_seconds"])
            rec["tw_loop"].append(loop_time(d / "log.lammps"))
            sections = (d / "log.lammps").read_text().count("Loop time of")
            assert sections == 1, f"{sections} run sections in twoview's log.lammps"
            shutil.rmtree(d)
            return wall

        tw, lmp, whole = interleaved(twoview, bare, args.pairs)
        print(f"  twoview run (whole command): {' '.join(f'{t:.2f}' for t in tw)}")
        print(f"  bare lmp (whole command):    {' '.join(f'{t:.2f}' for t in lmp)}")
        print(f"  twoview wall_seconds (run):  {' '.join(f'{t:.2f}' for t in rec['tw_run'])}")
        print(f"  loop time twoview / lmp:     {' '.join(f'{a:.2f}/{b:.2f}' for a, b in zip(rec['tw_loop'], rec['lmp_loop']))}")
        print(ratio_line("lammps: twoview run / bare lmp (whole command)", whole, "<= 1.05"))
        print(ratio_line("lammps: twoview run / bare lmp (run only)", [a / b for a, b in zip(rec["tw_run"], lmp)]))
        print(ratio_line("lammps: loop time twoview / bare lmp", [a / b for a, b in zip(rec["tw_loop"],
                                                                                         rec["lmp_loop"])]))
        print(f"  (median whole-command difference {median([a - b for a, b in zip(tw, lmp)]):.2f} s)")


if __name__ == "__main__":
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    main()
