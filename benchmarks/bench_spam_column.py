"""Cost per step of the SPAM column's surface energy on LAMMPS: meam/spline against fix external (NumPy).

For n = 640, 2560, 10240 (the scene's sizes, h = 3 sqrt(m)) on the initial hydrostatic lattice, side by side
in one process: seconds per fix nve step of (a) eam/alloy + meam/spline (the pure-LAMMPS deck), (b) eam/alloy
with the surface forces from a fix external NumPy callback, (c) eam/alloy alone (no surface energy), and
(d) one reference-engine force evaluation (the full smooth-particle rate with the surface energy).  Each
timing is the median of ``--repeats`` interleaved runs.

Run:  .venv/bin/python benchmarks/bench_spam_column.py [--sizes 640 2560] [--steps 50] [--repeats 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import tempfile
import time
from pathlib import Path


from twoview.engines.lammps.deck import write_deck
from twoview.engines.lammps.execute import lammps_session
from twoview.engines.lammps.surface_external import SurfaceCallback
from twoview.engines.reference.system import System
from twoview.engines.reference.terms import State
from twoview.scenes import load_scene


def lammps_step(deck, folder: Path, steps: int, callback=None) -> float:
    deck.write(folder)
    with lammps_session(folder) as lmp:
        lmp.commands_list(deck.bare_setup())
        if callback is not None:
            callback(lmp).install()
        lmp.command("run 0")
        t0 = time.perf_counter()
        lmp.command(f"run {steps} pre no post no")
        return (time.perf_counter() - t0) / steps


def reference_eval(scene, repeats: int = 5) -> float:
    system = System(scene)
    p = scene.particles
    s = State(p.positions.copy(), p.velocities.copy(), None, p.energy.copy())
    system.rates(s)  # the Verlet list
    t0 = time.perf_counter()
    for _ in range(repeats):
        system.rates(s)
    return (time.perf_counter() - t0) / repeats


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[640, 2560, 10240])
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    print(f"cores {os.cpu_count()}, load {os.getloadavg()[0]:.2f}; seconds per step (median of {args.repeats})")
    print(f"{'n':>6} {'meam/spline':>12} {'fix external':>13} {'eam alone':>10} {'reference':>10} "
          f"{'spline/ext':>11} {'ref/ext':>8}")
    for n in args.sizes:
        scene = load_scene("spam-column", [f"n={n}"], {"integrator": "verlet"})
        sph = scene.interactions[0]
        deck = write_deck(scene)
        ext = write_deck(scene, surface="external")
        plain = write_deck(dataclasses.replace(scene, interactions=(dataclasses.replace(sph, surface_tension=0.0),)))
        m = float(scene.particles.masses[0])
        times = {"spline": [], "ext": [], "plain": [], "ref": []}
        with tempfile.TemporaryDirectory() as tmp:
            for _ in range(args.repeats):
                for key, d, cb in (("spline", deck, None), ("plain", plain, None),
                                   ("ext", ext, lambda lmp: SurfaceCallback(lmp, sph.h, m, sph.surface_tension))):
                    f = Path(tmp) / key
                    f.mkdir(exist_ok=True)
                    times[key].append(lammps_step(d, f, args.steps, cb))
                times["ref"].append(reference_eval(scene))
        med = {k: statistics.median(v) for k, v in times.items()}
        print(f"{n:>6} {med['spline']:>12.4g} {med['ext']:>13.4g} {med['plain']:>10.4g} {med['ref']:>10.4g} "
              f"{med['spline'] / med['ext']:>11.2f} {med['ref'] / med['ext']:>8.2f}")


if __name__ == "__main__":
    main()
