"""What every benchmark prints: the machine it ran on, and medians of interleaved pairs.

Timings on a shared machine drift with whatever else runs; measuring the two
sides of a ratio alternately (a, b, a, b, ...) and taking the median of the
per-pair ratios keeps that drift out of the ratio.
"""

from __future__ import annotations

import os
import platform
import statistics
import sys
import time
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
if str(SRC) not in sys.path:
    sys.path.insert(0, str(SRC))


def machine_line() -> str:
    """Cores, load average and Python: the context every timing needs."""
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    return (f"machine: {os.cpu_count()} cores, load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}, "
            f"Python {platform.python_version()}, {time.strftime('%Y-%m-%d %H:%M')}")


def interleaved(a, b, pairs: int = 3):
    """Call a() and b() alternately ``pairs`` times; each returns seconds.  (times a, times b, ratios a/b)."""
    ta, tb = [], []
    for _ in range(pairs):
        ta.append(a())
        tb.append(b())
    return ta, tb, [x / y for x, y in zip(ta, tb)]


def median(xs) -> float:
    return float(statistics.median(xs))


def ratio_line(name: str, ratios, target: str = "") -> str:
    """One line a reader (or the suite) can grep: RATIO name median (min-max) target."""
    return (f"RATIO {name:44s} {median(ratios):7.3f}  (pairs {min(ratios):.3f}-{max(ratios):.3f})"
            + (f"  target {target}" if target else ""))
