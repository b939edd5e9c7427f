"""Cost per step of the penetration scene's smooth-particle solid: the reference engine against LAMMPS smd/tlsph.

For plate spacings 1, 0.5, 0.25 (1200, 4800, 19200 particles; h = 2.01 s) at the start of the impact, side by
side in one process: seconds per step of (a) LAMMPS (pair smd/tlsph + lepton contact, fix smd/integrate_tlsph,
fix nve for the ball, the in-run energy watch of the deck; no dump or thermo file) and (b) the reference
engine's TlsphSystem.step (the same equations in NumPy).  Each timing is the median of ``--repeats``
interleaved runs of ``--steps`` steps.

Run:  .venv/bin/python benchmarks/bench_penetration.py [--spacings 1 0.5] [--steps 100] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from twoview.engines.lammps.deck import write_deck
from twoview.engines.lammps.execute import lammps_session
from twoview.engines.reference.solid import build_system
from twoview.scenes import load_scene


def lammps_step(deck, folder: Path, steps: int) -> float:
    deck.write(folder)
    with lammps_session(folder) as lmp:
        lmp.commands_list(deck.bare_setup())
        lmp.command("run 0")
        t0 = time.perf_counter()
        lmp.command(f"run {steps} pre no post no")
        return (time.perf_counter() - t0) / steps


def reference_step(scene, steps: int) -> float:
    system = build_system(scene)
    system.setup()
    system.step()  # the first step's arrays
    t0 = time.perf_counter()
    for _ in range(steps):
        system.step()
    return (time.perf_counter() - t0) / steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spacings", type=float, nargs="+", default=[1.0, 0.5, 0.25])
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    print(f"cores {os.cpu_count()}, load {os.getloadavg()[0]:.2f}; seconds per step (median of {args.repeats})")
    print(f"{'spacing':>8} {'n':>6} {'lammps':>10} {'reference':>10} {'ref/lammps':>11}")
    for s in args.spacings:
        scene = load_scene("penetration", [f"spacing={s}", "gap=0"])  # in contact from the first step
        deck = write_deck(scene)
        times = {"lammps": [], "ref": []}
        with tempfile.TemporaryDirectory() as tmp:
            for _ in range(args.repeats):
                times["lammps"].append(lammps_step(deck, Path(tmp), args.steps))
                times["ref"].append(reference_step(scene, args.steps))
        med = {k: statistics.median(v) for k, v in times.items()}
        print(f"{s:>8g} {scene.particles.n:>6} {med['lammps']:>10.4g} {med['ref']:>10.4g} "
              f"{med['ref'] / med['lammps']:>11.2f}")


if __name__ == "__main__":
    main()
