"""A whole Verlet run on both engines: the free expansion (Lucy, h = 3) through `twoview run`'s own code path.

Both runs write thermo.csv every step and the dump every 64 steps, as the
scene asks; the ratio is of the summaries' wall_seconds (the run itself, list
builds and output included), median of interleaved pairs.

Run:  .venv/bin/python benchmarks/bench_verlet_run.py [--n 16384] [--steps 200] [--pairs 3]
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
from pathlib import Path

from common import interleaved, machine_line, ratio_line

from twoview.scenes import load_scene
from twoview.workflows.run import run_scene


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=16384)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--scene", default="free-expansion")
    args = ap.parse_args(argv)
    scene = load_scene(args.scene, [f"n={args.n}", "integrator=verlet", f"steps={args.steps}"])
    print(machine_line())
    print(f"{args.scene}, N = {args.n}, {args.steps} Verlet steps: wall seconds of the run")
    with tempfile.TemporaryDirectory() as tmp:
        def run(engine):
            def go() -> float:
                d = Path(tmp) / engine
                shutil.rmtree(d, ignore_errors=True)
                s = run_scene(scene, d, engine, progress=False, analyses=False)
                assert s["status"] == "ok", s["message"]
                return float(s["wall_seconds"])
            return go

        run("reference")()  # compile and warm caches
        tr, tl, ratios = interleaved(run("reference"), run("lammps"), args.pairs)
    print(f"  reference: {' '.join(f'{t:.2f}' for t in tr)}")
    print(f"  lammps:    {' '.join(f'{t:.2f}' for t in tl)}")
    print(ratio_line(f"md: reference / lammps whole Verlet run (N={args.n})", ratios, "<= 1.5"))


if __name__ == "__main__":
    main()
