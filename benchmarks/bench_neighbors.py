"""Time pairs_within on a 2D fluid: density 4, cutoff 3, periodic square box.

Run:  PYTHONPATH=src python benchmarks/bench_neighbors.py
Prints N, median seconds per call, number of pairs, and the exponent p of a
least-squares fit time ~ N^p (a cell list should give p close to 1).
"""

import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "src"))
from twoview.neighbors import pairs_within  # noqa: E402

DENSITY, CUTOFF = 4.0, 3.0
SIZES = (1024, 4096, 16384, 65536)


def time_call(n, rng, min_total=1.0, min_reps=3):
    """Median wall time of pairs_within on n uniform random particles."""
    side = np.sqrt(n / DENSITY)
    x = rng.random((n, 2)) * side
    lo, hi, periodic = np.zeros(2), np.full(2, side), [True, True]
    times, start = [], time.perf_counter()
    while len(times) < min_reps or time.perf_counter() - start < min_total:
        t0 = time.perf_counter()
        i, _, _, _ = pairs_within(x, lo, hi, periodic, CUTOFF)
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), i.size


def main():
    rng = np.random.default_rng(2024)
    pairs_within(rng.random((64, 2)) * 4.0, [0, 0], [8, 8], [True, True], CUTOFF)
    print(f"2D fluid, density {DENSITY}, cutoff {CUTOFF}, periodic")
    print(f"{'N':>8} {'s/call':>10} {'pairs':>10} {'pairs/N':>8}")
    rows = []
    for n in SIZES:
        sec, m = time_call(n, rng)
        rows.append((n, sec))
        print(f"{n:>8d} {sec:>10.4f} {m:>10d} {m / n:>8.2f}")
    ns, ts = np.array(rows).T
    p = np.polyfit(np.log(ns), np.log(ts), 1)[0]
    print(f"fitted exponent: time ~ N^{p:.3f}  (expected pairs/N ~ "
          f"{np.pi * CUTOFF**2 * DENSITY / 2:.2f})")


if __name__ == "__main__":
    main()
