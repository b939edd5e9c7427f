"""RK4 on LAMMPS forces (twoview's driver) against LAMMPS's own fix nve, per step and per force evaluation.

Both sides run the same deck in-process, without outputs, after the setup (twoview's step_cost):
  * fix nve: ``run N pre no post no``, one force evaluation a step;
  * the RK4 driver: ``run 4N pre no post no`` without an integrating fix, its fix external callback moving the
    atoms between evaluations, four force evaluations a step.
The ratio per force evaluation is (RK4 seconds per step / 4) / (fix nve seconds per step): what the driver's
Python stage adds to one LAMMPS evaluation.  A third timing shows the alternative the driver avoids, a ``run 1
pre no post no`` command per evaluation.  Medians of interleaved pairs.

Run:  .venv/bin/python benchmarks/bench_lammps_rk4.py [--n 4096] [--steps 200] [--pairs 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import tempfile
import time
from pathlib import Path

from common import interleaved, machine_line, median, ratio_line

from twoview.engines import get_engine
from twoview.engines.lammps.deck import write_deck
from twoview.engines.lammps.execute import lammps_session
from twoview.scenes import load_scene


def per_command_evaluation(scene, folder: Path, evaluations: int) -> float:
    """Seconds per force evaluation with one ``run 1 pre no post no`` per evaluation (no integrating fix), the
    positions nudged from NumPy between commands, as a driver without the callback would do."""
    deck = write_deck(dataclasses.replace(scene, run=dataclasses.replace(scene.run, integrator="verlet")))
    deck.write(folder)
    with lammps_session(folder) as lmp:
        lmp.commands_list([ln for ln in deck.bare_setup() if not ln.startswith("fix twv_nve ")])
        lmp.command("run 0")
        n = int(lmp.extract_global("nlocal"))
        t0 = time.perf_counter()
        for _ in range(evaluations):
            x = lmp.numpy.extract_atom("x")
            x[:n, 0] += 1e-9
            lmp.command("run 1 pre no post no")
        return (time.perf_counter() - t0) / evaluations


def measure(name: str, sets: list[str], steps: int, pairs: int, tmp: Path, targets=("", "")) -> None:
    eng = get_engine("lammps")
    nve = load_scene(name, sets, {"integrator": "verlet"})
    rk4 = load_scene(name, sets, {"integrator": "rk4"})
    count = {"k": 0}

    def folder() -> Path:
        count["k"] += 1
        d = tmp / f"{name}-{count['k']}"
        d.mkdir()
        return d

    t_rk4, t_nve, ratios = interleaved(lambda: eng.step_cost(rk4, folder(), steps)["seconds_per_step"],
                                       lambda: eng.step_cost(nve, folder(), steps)["seconds_per_step"], pairs)
    per_eval = [r / 4.0 for r in ratios]
    alt = per_command_evaluation(rk4, folder(), min(4 * steps, 800))
    print(f"{name} ({rk4.particles.n} particles): fix nve {median(t_nve) * 1e3:.4g} ms/step, RK4 driver "
          f"{median(t_rk4) * 1e3:.4g} ms/step ({median(t_rk4) / 4 * 1e3:.4g} ms per force evaluation); "
          f"a run command per evaluation: {alt * 1e3:.4g} ms")
    print(ratio_line(f"lammps rk4 / fix nve per step, {name}", ratios, targets[0]))
    print(ratio_line(f"lammps rk4 / fix nve per force evaluation, {name}", per_eval, targets[1]))
    print(ratio_line(f"run 1 per evaluation / rk4 driver, {name}", [alt / (t / 4.0) for t in t_rk4]))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=4096, help="free-expansion particles (a perfect square)")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--pairs", type=int, default=3)
    args = ap.parse_args(argv)
    print(machine_line())
    with tempfile.TemporaryDirectory() as tmp:
        old = os.getcwd()
        try:
            measure("free-expansion", [f"n={args.n}", "lammps.potential=exact"], args.steps, args.pairs, Path(tmp),
                    ("~4 (four evaluations a step)", "~1 (forces dominate)"))
            # eight particles: a LAMMPS evaluation costs ~0.5 us, the driver's NumPy stage ~20 us
            measure("chain", [], 10 * args.steps, args.pairs, Path(tmp))
        finally:
            os.chdir(old)


if __name__ == "__main__":
    main()
