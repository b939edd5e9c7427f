"""Scaling study: cost per step against N for both engines, and against MPI ranks for LAMMPS.

Cost per step is measured without output: LAMMPS times ``run K pre no post
no`` in-process (or reads the loop time of ``mpiexec -np R lmp`` from its
log); the reference engine times K steps of its stepper.  The exponent p of
cost ~ N^p is fitted by least squares on log-log; an O(N) neighbour search
gives p ~ 1.  This machine has 2 cores, so 2 ranks is the most that can
speed LAMMPS up here, and only when nothing else runs.
"""

from __future__ import annotations

import os

import numpy as np

from ..engines import get_engine
from ..errors import InputError
from ..plotting import loglog_fit_figure
from ..rundir import staged, write_json
from ..scenes import load_scene
from .run import prepare


def fit_exponent(n, cost) -> float | None:
    n, cost = np.asarray(n, float), np.asarray(cost, float)
    return float(np.polyfit(np.log(n), np.log(cost), 1)[0]) if len(n) >= 2 else None


def _label(key) -> str:
    return f"1 rank, {key[3:]} threads" if str(key).startswith("omp") else f"{key} rank(s)"


def run_scaling_study(spec: str, sets, sizes, out_dir, steps: int = 50, ranks=(1, 2), integrator: str = "verlet",
                      progress: bool = True, threads=()) -> dict:
    """``ranks``: MPI ranks of one thread each; ``threads``: OpenMP threads (above 1) of one rank, measured beside
    them (keys "omp<T>" in the rows)."""
    sizes = sorted(set(int(n) for n in sizes))
    if not sizes:
        raise InputError("--n needs a list of particle numbers")
    scenes = [load_scene(spec, [*sets, f"n={n}"], {"integrator": integrator}) for n in sizes]
    rows = []
    with staged(out_dir) as stage:
        for n, scene in zip(sizes, scenes):
            ref = get_engine("reference").step_cost(scene, stage, steps)
            ref_step, ref_eval = ref["seconds_per_step"], ref["seconds_per_force_evaluation"]
            lscene, _ = prepare(load_scene(spec, [*sets, f"n={n}"], {"integrator": "verlet"}), "lammps")
            lmp = {}
            for r in ranks:
                folder = stage / f"lammps-n{n}-np{r}"
                folder.mkdir()
                lmp[r] = get_engine("lammps").step_cost(lscene, folder, steps, r)["seconds_per_step"]
            for t in threads:
                folder = stage / f"lammps-n{n}-omp{t}"
                folder.mkdir()
                tscene, _ = prepare(load_scene(spec, [*sets, f"n={n}", f"lammps.threads={t}"],
                                               {"integrator": "verlet"}), "lammps")
                lmp[f"omp{t}"] = get_engine("lammps").step_cost(tscene, folder, steps, 1)["seconds_per_step"]
            row = {"n": n, "steps": steps, "reference_integrator": integrator,
                   "reference_seconds_per_step": ref_step, "reference_seconds_per_force_evaluation": ref_eval,
                   "lammps_seconds_per_step": {str(r): t for r, t in lmp.items()},
                   "lammps_atom_steps_per_second": {str(r): n / t for r, t in lmp.items()},
                   "reference_over_lammps_per_force_evaluation": ref_eval / lmp[ranks[0]]}
            rows.append(row)
            if progress:
                print(f"scaling n = {n}: reference {ref_step:.4g} s/step, lammps "
                      + ", ".join(f"{_label(r)} {t:.4g} s/step" for r, t in lmp.items()), flush=True)
        ns = [r["n"] for r in rows]
        exponents = {"reference": fit_exponent(ns, [r["reference_seconds_per_step"] for r in rows])}
        keys = [*ranks, *(f"omp{t}" for t in threads)]
        for r in keys:
            exponents[f"lammps_np{r}" if r in ranks else f"lammps_{r}"] = fit_exponent(
                ns, [row["lammps_seconds_per_step"][str(r)] for row in rows])
        one = [row["lammps_seconds_per_step"][str(ranks[0])] for row in rows]
        speedup = {str(r): [a / row["lammps_seconds_per_step"][str(r)] for a, row in zip(one, rows)] for r in ranks}
        thread_speedup = {str(t): [a / row["lammps_seconds_per_step"][f"omp{t}"] for a, row in zip(one, rows)]
                          for t in threads}
        study = {"study": "scaling", "scene": scenes[0].name, "cores": os.cpu_count(), "rows": rows,
                 "exponents": exponents, "mpi_speedup": speedup, "thread_speedup": thread_speedup,
                 "speedup_against": f"{ranks[0]} rank(s), 1 thread",
                 "note": f"this machine has {os.cpu_count()} cores; timings are wall-clock and include whatever "
                         "else the machine was doing"}
        write_json(stage / "study.json", study)
        groups = {"reference": (ns, [r["reference_seconds_per_step"] for r in rows])}
        groups.update({f"lammps {_label(r)}": (ns, [row["lammps_seconds_per_step"][str(r)] for row in rows])
                       for r in keys})
        fits = {}
        for key, (x, y) in groups.items():
            s, c = np.polyfit(np.log10(x), np.log10(y), 1)
            fits[key] = (float(s), float(c))
        loglog_fit_figure(stage / "scaling.png", groups, "N", "seconds per step", fits,
                          title=f"{scenes[0].name}: cost per step against N")
    return study
