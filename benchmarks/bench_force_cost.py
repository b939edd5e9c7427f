"""Cost per force evaluation: reference engine (compiled and NumPy kernels) against LAMMPS, on one configuration.

The free-expansion scene (Lucy fluid, h = 3) at N = 16384 by default, on its
initial lattice and on a disordered copy (random displacements of 0.3, close
pairs included).  Reference: one call of the force function with the Verlet
list already built (median of repeats), with the compiled kernels (numba) and
with the NumPy ones (TWOVIEW_KERNELS=numpy); the list rebuild (cutoff + skin =
3.9, the build alone) is timed apart and also given in force evaluations.
LAMMPS: seconds per ``fix nve`` step over a short run with neither dump nor
thermo output (one force evaluation a step, its neighbour rebuilds amortised),
for the exact (lepton) potential and a 20000-point spline table.

Options:
  --sizes 1024,4096,...  size sweep instead (reference kernels only; each size in a fresh process): seconds
                         per force evaluation and per list build (median and least of repeats), the exponents
                         of power-law fits in N, the bytes the list holds per particle, and the growth of the
                         peak resident memory over the system's construction, builds and evaluations (Linux:
                         VmHWM after the peak is reset to the current resident size; else ru_maxrss deltas).
  --kernels numba,numpy  which reference kernels the sweep times (default both).
  --first-call           seconds of the first force evaluation of a fresh process with the compiled kernels,
                         compiling (an empty numba cache) and loading them from the on-disk cache.

Run:  .venv/bin/python benchmarks/bench_force_cost.py [N] [--sizes ...] [--kernels ...] [--first-call]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from twoview.engines.reference.system import System
from twoview.engines.reference.terms import State
from twoview.scenes import load_scene


def configurations(n: int):
    base = load_scene("free-expansion", [f"n={n}", "integrator=verlet"])
    rng = np.random.default_rng(0)
    x = base.particles.positions
    return base, {"lattice": x, "disordered": x + rng.normal(scale=0.3, size=x.shape)}


def with_positions(base, x):
    return dataclasses.replace(base, particles=dataclasses.replace(base.particles, positions=x))


def reference_cost(scene, x, kernels: str, repeats: int = 10) -> dict:
    """Seconds: the first evaluation (list build included), the median and the least of ``repeats``
    evaluations, the median and the least of rebuilds of the list alone; the list's arrays in bytes."""
    old = os.environ.get("TWOVIEW_KERNELS")
    os.environ["TWOVIEW_KERNELS"] = kernels
    try:
        system = System(scene)
    finally:
        if old is None:
            del os.environ["TWOVIEW_KERNELS"]
        else:
            os.environ["TWOVIEW_KERNELS"] = old
    assert system.kernels == kernels, (system.kernels, kernels)
    state = State(x, np.zeros_like(x))
    t0 = time.perf_counter()
    system.rates(state)
    first = time.perf_counter() - t0
    evals = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        system.rates(state)
        evals.append(time.perf_counter() - t0)
    nl = system.terms[0].list
    builds = []
    for _ in range(max(3, repeats // 3)):
        nl.x_built = None
        t0 = time.perf_counter()
        nl.update(x)
        builds.append(time.perf_counter() - t0)
    return {"first": first, "eval": float(np.median(evals)), "build": float(np.median(builds)),
            "eval_min": min(evals), "build_min": min(builds),
            "list_bytes": list_bytes(nl), "pairs": len(nl.partners) if hasattr(nl, "partners") else len(nl.i)}


def list_bytes(nl) -> int:
    """Bytes of the arrays a Verlet list keeps between builds (compiled: rows of labels; NumPy: i, j, shifts)."""
    if hasattr(nl, "partners"):
        arrays = [nl.perm, nl.offsets, nl.partners, nl.images, nl.shifted, nl.x_built]
    else:
        arrays = [nl.i, nl.j, nl.shift, nl.x_built, *[c for c in nl.shift_columns if c is not None]]
    return int(sum(a.nbytes for a in arrays))


def lammps_cost(scene, steps=100):
    from twoview.engines.lammps.deck import write_deck
    from twoview.engines.lammps.loader import lammps_class

    deck = write_deck(scene)
    keep = [ln for ln in deck.setup if not ln.startswith(("fix twv_thermo", "dump", "thermo "))]
    with tempfile.TemporaryDirectory() as tmp:
        deck.write(Path(tmp))
        old = os.getcwd()
        os.chdir(tmp)
        try:
            lmp = lammps_class()(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
            lmp.commands_list(keep + ["thermo 0", "run 0"])
            t0 = time.perf_counter()
            lmp.command(f"run {steps} pre no post no")
            cost = (time.perf_counter() - t0) / steps
            lmp.close()
        finally:
            os.chdir(old)
    return cost


def load_like(scene, representation):
    return dataclasses.replace(scene, lammps=dataclasses.replace(scene.lammps, potential=representation,
                                                                 table_points=20000))


def side_by_side(n: int) -> None:
    base, configs = configurations(n)
    print(f"Lucy fluid, h = 3, N = {n}; seconds per force evaluation (median), list rebuild apart")
    print(f"{'configuration':12s} {'ref numba':>10s} {'ref numpy':>10s} {'lammps exact':>13s} {'lammps table':>13s} "
          f"{'numba/exact':>12s} {'numba/table':>12s} {'build numba':>12s} {'(evals)':>8s} {'build numpy':>12s} "
          f"{'(evals)':>8s}")
    for name, x in configs.items():
        scene = with_positions(base, x)
        fast = reference_cost(scene, x, "numba")
        slow = reference_cost(scene, x, "numpy", repeats=5)
        exact = lammps_cost(load_like(scene, "exact"))
        table = lammps_cost(load_like(scene, "table"))
        print(f"{name:12s} {fast['eval']:10.4f} {slow['eval']:10.4f} {exact:13.4f} {table:13.4f} "
              f"{fast['eval'] / exact:12.2f} {fast['eval'] / table:12.2f} {fast['build']:12.4f} "
              f"{fast['build'] / fast['eval']:8.2f} {slow['build']:12.4f} {slow['build'] / slow['eval']:8.2f}")
    print(f"LAMMPS atom-steps per second: exact {n / exact:.3g}, table {n / table:.3g}; "
          f"reference (numba) {n / fast['eval']:.3g} (last configuration); list pairs {fast['pairs']}")


def peak_rss_kib() -> tuple[int, str]:
    """(the peak resident memory in KiB, how it was read).  On Linux the peak is first reset to the current
    resident size (/proc/self/clear_refs), so that what follows measures the growth from here, not a peak
    left by the compiler or the imports; elsewhere ru_maxrss, whose earlier peak may hide the growth."""
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
        return 0, "VmHWM"
    except OSError:
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, "ru_maxrss"


def read_peak(how: str) -> int:
    if how == "VmHWM":
        with open("/proc/self/status") as fh:
            return next(int(ln.split()[1]) for ln in fh if ln.startswith("VmHWM:"))
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def current_rss_kib() -> int:
    with open("/proc/self/status") as fh:
        return next(int(ln.split()[1]) for ln in fh if ln.startswith("VmRSS:"))


def measure_one(n: int, kernels: str) -> dict:
    """One size in this (fresh) process: costs on the disordered configuration, and the peak resident memory
    that the system (its list and scratch) and the evaluations add, in KiB."""
    base, configs = configurations(n)
    x = configs["disordered"]
    scene = with_positions(base, x)
    if kernels == "numba":  # compile or load the kernels on a small system first: not part of the memory
        small, cs = configurations(1024)
        reference_cost(with_positions(small, cs["disordered"]), cs["disordered"], kernels, repeats=1)
    _, how = peak_rss_kib()
    before = current_rss_kib() if how == "VmHWM" else read_peak(how)
    repeats = max(3, min(10, int(2e6 / n)))
    rec = reference_cost(scene, x, kernels, repeats=repeats)
    rec["peak_rss_kib"] = read_peak(how) - before
    rec.update(n=n, kernels=kernels, memory=how)
    return rec


def exponent(ns, ys) -> float:
    return float(np.polyfit(np.log(ns), np.log(ys), 1)[0])


def sweep(sizes: list[int], kernels: list[str]) -> None:
    print("Lucy fluid (disordered free-expansion start), h = 3: seconds per force evaluation and per list build"
          " (median, and least, of repeats);\nlist = bytes the Verlet list holds per particle; peak = growth of the"
          " peak resident memory (KiB) over the system's construction, list builds and evaluations; each size in a"
          " fresh process")
    for k in kernels:
        rows = []
        for n in sizes:
            out = subprocess.run([sys.executable, __file__, "--measure", str(n), k], capture_output=True, text=True,
                                 check=True)
            rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
        print(f"\n{k} (peak memory read from {rows[0]['memory']}):")
        print(f"  {'N':>8s} {'eval s':>10s} {'(least)':>10s} {'build s':>10s} {'(least)':>10s} {'build/eval':>11s} "
              f"{'pairs/N':>8s} {'list B/N':>9s} {'peak KiB':>10s} {'peak B/N':>9s}")
        for r in rows:
            print(f"  {r['n']:8d} {r['eval']:10.5f} {r['eval_min']:10.5f} {r['build']:10.5f} {r['build_min']:10.5f} "
                  f"{r['build'] / r['eval']:11.2f} {r['pairs'] / r['n']:8.1f} {r['list_bytes'] / r['n']:9.1f} "
                  f"{r['peak_rss_kib']:10d} {1024 * r['peak_rss_kib'] / r['n']:9.1f}")
        ns = [r["n"] for r in rows]
        fit = {key: exponent(ns, [max(r[key], 1e-12) for r in rows])
               for key in ("eval", "eval_min", "build", "build_min", "pairs", "list_bytes", "peak_rss_kib")}
        print(f"  exponents in N: evaluation {fit['eval']:.3f} (least {fit['eval_min']:.3f}), build {fit['build']:.3f} "
              f"(least {fit['build_min']:.3f}); pairs {fit['pairs']:.3f}, list bytes {fit['list_bytes']:.3f}, "
              f"peak memory {fit['peak_rss_kib']:.3f}")


def first_call() -> None:
    """The first evaluation (N = 1024) of a fresh process with the compiled kernels: compiling them into an
    empty cache, then loading them from it."""
    code = ("import time; t0 = time.perf_counter(); import numpy as np; "
            "from twoview.engines.reference.system import System; from twoview.engines.reference.terms import "
            "State; from twoview.scenes import load_scene; s = load_scene('free-expansion', ['n=1024']); "
            "st = State(s.particles.positions, s.particles.velocities); sy = System(s); t1 = time.perf_counter(); "
            "sy.rates(st); t2 = time.perf_counter(); sy.rates(st); t3 = time.perf_counter(); "
            "print(t1 - t0, t2 - t1, t3 - t2)")
    with tempfile.TemporaryDirectory() as cache:
        for label in ("empty cache (compiles)", "cache filled (loads)"):
            env = dict(os.environ, NUMBA_CACHE_DIR=cache, TWOVIEW_KERNELS="numba")
            out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
            imp, first, second = (float(v) for v in out.stdout.split())
            print(f"{label:24s}: imports {imp:.2f} s, first evaluation {first:.2f} s, second {second:.4f} s")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("n", nargs="?", type=int, default=16384)
    ap.add_argument("--sizes")
    ap.add_argument("--kernels", default="numba,numpy")
    ap.add_argument("--first-call", action="store_true")
    ap.add_argument("--measure", nargs=2, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.measure:
        print(json.dumps(measure_one(int(a.measure[0]), a.measure[1])))
    elif a.first_call:
        first_call()
    elif a.sizes:
        sweep([int(v) for v in a.sizes.split(",")], a.kernels.split(","))
    else:
        side_by_side(a.n)


if __name__ == "__main__":
    main()
