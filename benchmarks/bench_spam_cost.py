"""Cost per rate evaluation of the smooth-particle equations: reference engine against LAMMPS's SPH package.

The sph-gas scene (Lucy kernel h = 2.5, ideal gas, Monaghan viscosity, the
energy equation; LAMMPS: pair sph/rhosum + sph/idealgas + fix sph) at the same
N on both engines, Verlet on both (one evaluation a step), no output.  The
ratio is the median of interleaved pairs.

Run:  .venv/bin/python benchmarks/bench_spam_cost.py [--n 16384] [--steps 20] [--pairs 3]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from common import interleaved, machine_line, ratio_line

from twoview.engines import get_engine
from twoview.scenes import load_scene


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=16384)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--scene", default="sph-gas")
    args = ap.parse_args(argv)
    scene = load_scene(args.scene, [f"n={args.n}", "integrator=verlet"])
    print(machine_line())
    print(f"{args.scene}, N = {args.n}: seconds per rate evaluation (Verlet, {args.steps} steps, no output)")
    with tempfile.TemporaryDirectory() as tmp:
        def ref() -> float:
            return get_engine("reference").step_cost(scene, Path(tmp), args.steps)["seconds_per_force_evaluation"]

        def lmp() -> float:
            return get_engine("lammps").step_cost(scene, Path(tmp), args.steps)["seconds_per_force_evaluation"]

        ref()  # compile and warm caches before timing
        tr, tl, ratios = interleaved(ref, lmp, args.pairs)
    print(f"  reference: {' '.join(f'{t:.4f}' for t in tr)}")
    print(f"  lammps:    {' '.join(f'{t:.4f}' for t in tl)}")
    print(ratio_line(f"spam: reference / lammps sph per evaluation (N={args.n})", ratios, "<= 2"))


if __name__ == "__main__":
    main()
