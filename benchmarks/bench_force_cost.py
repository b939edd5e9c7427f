"""Cost per force evaluation: reference engine against LAMMPS, side by side on one configuration.

The free-expansion scene (Lucy fluid, h = 3) at N = 16384 by default, on its
initial lattice and on a disordered copy (random displacements of 0.3, close
pairs included).  Reference: one call of the force function (Verlet list
already built; the rebuild cost is printed separately).  LAMMPS: seconds per
``fix nve`` step over a short run with neither dump nor thermo output (one
force evaluation a step, neighbour rebuilds amortised as in the reference),
for the exact (lepton) potential and a 20000-point spline table.

Run:  .venv/bin/python benchmarks/bench_force_cost.py [N]
"""

from __future__ import annotations

import dataclasses
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from twoview.engines.lammps.deck import write_deck
from twoview.engines.lammps.loader import lammps_class
from twoview.engines.reference.system import System
from twoview.engines.reference.terms import State
from twoview.scenes import load_scene


def reference_cost(scene, x, repeats=10):
    system = System(scene)
    state = State(x, np.zeros_like(x))
    t0 = time.perf_counter()
    system.rates(state)
    build = time.perf_counter() - t0
    t0 = time.perf_counter()
    for _ in range(repeats):
        system.rates(state)
    return (time.perf_counter() - t0) / repeats, build


def lammps_cost(scene, steps=100):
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


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 16384
    base = load_scene("free-expansion", [f"n={n}", "integrator=verlet"])
    rng = np.random.default_rng(0)
    configs = {"lattice": base.particles.positions,
               "disordered": base.particles.positions + rng.normal(scale=0.3, size=base.particles.positions.shape)}
    print(f"Lucy fluid, h = 3, N = {n}; cost of one force evaluation (seconds)")
    print(f"{'configuration':12s} {'reference':>10s} {'(list build)':>12s} {'lammps exact':>13s} "
          f"{'lammps table':>13s} {'ref/exact':>10s} {'ref/table':>10s}")
    for name, x in configs.items():
        scene = dataclasses.replace(base, particles=dataclasses.replace(base.particles, positions=x))
        ref, build = reference_cost(scene, x)
        exact = lammps_cost(load_like(scene, "exact"))
        table = lammps_cost(load_like(scene, "table"))
        print(f"{name:12s} {ref:10.4f} {build:12.4f} {exact:13.4f} {table:13.4f} {ref / exact:10.2f} {ref / table:10.2f}")
    print(f"LAMMPS atom-steps per second: exact {n / exact:.3g}, table {n / table:.3g} (last configuration)")


def load_like(scene, representation):
    return dataclasses.replace(scene, lammps=dataclasses.replace(scene.lammps, potential=representation,
                                                                 table_points=20000))


if __name__ == "__main__":
    main()
