"""Deliberately unstable runs over every scene x engine path x phase, tabulated against whether they blew up.

Each run is a small `twoview run` with a timestep far beyond the scene's stable one.  Whether it really blew
up is judged here from the run's own files, independently of the status twoview gave it:

* thermo.csv: a non-finite value, or a total energy more than one energy scale away from the first row's
  (the scale is max(|E0|, |K0| + |Phi0|), the bound twoview's watch applies); in a scene with a kinetic-energy
  control, whose work changes E legitimately, more than JUDGE_FACTOR scales;
* log.lammps / lammps.out: LAMMPS's own signs of a blow-up (lost atoms, non-numeric coordinates, fix halt's
  energy condition met inside the run).

A controlled run with a change between 1 and JUDGE_FACTOR scales and no other sign is "unclear" and listed.
``--rejudge`` judges the run directories of an earlier sweep again (results.json) without running anything.  The table
counts, per engine path: runs, blow-ups, how many of them ended `unstable` with exit 3, wrong codes (a blow-up
with another status or code) and false `ok` (a blow-up reported ok).

    python tools/guard_sweep.py --out /tmp/sweep [--jobs 2] [--twoview "python -m twoview"] [--only SCENE]
"""

from __future__ import annotations

import argparse
import concurrent.futures
import csv
import json
import math
import re
import shlex
import subprocess
import sys
import time
from pathlib import Path

JUDGE_FACTOR = 10.0
LAMMPS_BLOW_UP = ("Lost atoms", "Out of range atoms", "Non-numeric atom coords", "Fix halt condition",
                  "Too many neighbor", "Bond atoms", "Particle on or inside fix wall", "cannot be 0.0")

PATHS = {
    "reference-rk4": ["--engine", "reference", "--integrator", "rk4"],
    "reference-verlet": ["--engine", "reference", "--integrator", "verlet"],
    "lammps": ["--engine", "lammps", "--integrator", "verlet"],
    "lammps-np2": ["--engine", "lammps", "--integrator", "verlet", "--np", "2"],
    "lammps-rk4": ["--engine", "lammps", "--integrator", "rk4"],
}

# scene: (size settings, steps, unstable timesteps)
FREE_SCENES = {
    "chain": (["n=8"], 60, [2.5]),
    "collision": ([], 60, [3.0]),
    "free-expansion": (["n=256"], 40, [5.0, 50.0]),
    "heat-conduction": (["nx=12", "ny=8"], 40, [5.0]),
    "penetration": (["half_width=8", "thickness=3", "ball_radius=2"], 40, [0.5]),
    "shock-tube": (["x_min=-20", "x_max=30"], 40, [5.0]),
    "solid-block": (["size=32", "width=4"], 40, [0.5]),
    "spam-free-expansion": (["n=256"], 40, [5.0]),
    "sph-gas": (["n=256"], 40, [0.5]),
}
# scenes with a kinetic-energy control: (size settings, unstable timesteps); the phases set where the control
# ends, in steps: (equilibration, collapse)
CONTROL_SCENES = {
    "spam-column": ([], [1.0, 2.0]),
    "md-column": (["n=200", "width=10"], [0.1, 0.3]),
}
PHASES = {"during-control": (12, 0), "right-after": (5, 15), "free": (1, 24)}
CADENCES = (1, 20)  # every step, and rows that fall between the phase boundaries


def cases(only=None, paths=tuple(PATHS), cadences=CADENCES, all_dts=True):
    out = []
    for scene, (sets, steps, dts) in FREE_SCENES.items():
        for dt in dts if all_dts else dts[-1:]:
            for path in paths:
                for every in cadences:
                    out.append({"scene": scene, "path": path, "phase": "free", "dt": dt, "thermo_every": every,
                                "args": [*sum((["--set", s] for s in sets), []), "--dt", str(dt),
                                         "--steps", str(steps)]})
    for scene, (sets, dts) in CONTROL_SCENES.items():
        for dt in dts if all_dts else dts[-1:]:
            for phase, (eq, col) in PHASES.items():
                for path in paths:
                    for every in cadences:
                        out.append({"scene": scene, "path": path, "phase": phase, "dt": dt, "thermo_every": every,
                                    "args": [*sum((["--set", s] for s in sets), []), "--dt", str(dt),
                                             "--set", f"equilibration={eq * dt!r}", "--set",
                                             f"collapse={col * dt!r}"]})
    return [c for c in out if only is None or c["scene"] in only]


def judge(run: Path, controlled: bool = False) -> tuple[str, str]:
    """("blew" | "stable" | "unclear" | "no-output", why), from the run's files only."""
    for name in ("log.lammps", "lammps.out"):
        p = run / name
        if p.is_file():
            text = p.read_text(errors="replace")
            sign = next((s for s in LAMMPS_BLOW_UP if s in text), None)
            if sign:
                return "blew", f"{name}: {sign}"
    summary = run / "summary.json"
    if summary.is_file():  # LAMMPS's own atom count, as the RK4 driver met it (not twoview's verdict)
        lost = re.search(r"LAMMPS holds (\d+) atoms, the scene (\d+)", summary.read_text(errors="replace"))
        if lost and int(lost[1]) < int(lost[2]):
            return "blew", f"LAMMPS held {lost[1]} of {lost[2]} atoms"
    p = run / "thermo.csv"
    if not p.is_file():
        return "no-output", "no thermo.csv"
    rows = []
    with open(p, newline="") as fh:
        for r in csv.reader(fh):
            try:
                rows.append([float(t) for t in r[:5]])
            except ValueError:
                continue
    rows = [r for r in rows if len(r) == 5]
    if not rows:
        return "no-output", "thermo.csv has no rows"
    if any(not math.isfinite(v) for r in rows for v in r[2:]):
        return "blew", "non-finite value in thermo.csv"
    e0, k0, p0 = rows[0][4], rows[0][2], rows[0][3]
    scale = max(abs(e0), abs(k0) + abs(p0)) or 1.0
    worst = max(abs(r[4] - e0) for r in rows) / scale
    if worst > (JUDGE_FACTOR if controlled else 1.0):
        return "blew", f"|E - E0| up to {worst:.3g} scales"
    if worst > 1.0:
        return "unclear", f"|E - E0| up to {worst:.3g} scales"
    return "stable", f"|E - E0| up to {worst:.3g} scales"


def one(case, out: Path, twoview: list[str], timeout: float) -> dict:
    name = f"{case['scene']}_{case['path']}_{case['phase']}_dt{case['dt']}_t{case['thermo_every']}"
    run = out / "runs" / name
    cmd = [*twoview, "run", case["scene"], *PATHS[case["path"]], *case["args"], "--thermo-every",
           str(case["thermo_every"]), "-q", "-o", str(run)]
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)
        code, err = proc.returncode, proc.stderr.strip().splitlines()
    except subprocess.TimeoutExpired:
        code, err = "timeout", ["timed out"]
    status = None
    if (run / "summary.json").is_file():
        try:
            status = json.loads((run / "summary.json").read_text()).get("status")
        except ValueError:
            status = "unreadable"
    verdict, why = judge(run, case["scene"] in CONTROL_SCENES) if run.is_dir() else ("no-output", "no run directory")
    return {**{k: v for k, v in case.items() if k != "args"}, "name": name, "exit": code, "status": status,
            "verdict": verdict, "why": why, "stderr": err[-1] if err else "", "seconds": time.perf_counter() - t0,
            "command": shlex.join(cmd)}


def table(results) -> str:
    lines = [f"{'path':18} {'runs':>5} {'refused':>7} {'blew':>5} {'unstable':>8} {'wrong':>6} {'false ok':>8} "
             f"{'unclear':>7} {'unst. w/o blow-up':>17}"]
    tot = None
    for path in [*PATHS, "all"]:
        rs = [r for r in results if path in ("all", r["path"])]
        ran = [r for r in rs if r["exit"] != 2]
        blew = [r for r in ran if r["verdict"] == "blew"]
        good = [r for r in blew if r["status"] == "unstable" and r["exit"] == 3]
        false_ok = [r for r in ran if r["status"] == "ok" and r["verdict"] == "blew"]
        unclear = [r for r in ran if r["verdict"] == "unclear"]
        extra = [r for r in ran if r["status"] == "unstable" and r["verdict"] == "stable"]
        row = (len(rs), len(rs) - len(ran), len(blew), len(good), len(blew) - len(good), len(false_ok),
               len(unclear), len(extra))
        lines.append(f"{path:18} {row[0]:5} {row[1]:7} {row[2]:5} {row[3]:8} {row[4]:6} {row[5]:8} {row[6]:7} "
                     f"{row[7]:17}")
        tot = row
    return "\n".join(lines), tot


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--twoview", default=f"{sys.executable} -m twoview")
    ap.add_argument("--only", nargs="*")
    ap.add_argument("--timeout", type=float, default=180.0)
    ap.add_argument("--rejudge", action="store_true", help="judge the runs of an earlier sweep in --out again")
    ap.add_argument("--paths", nargs="*", default=list(PATHS), choices=list(PATHS))
    ap.add_argument("--cadences", default=",".join(map(str, CADENCES)), help="thermo cadences, e.g. 1,20")
    ap.add_argument("--one-dt", action="store_true", help="only the largest timestep of each scene")
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    if a.rejudge:
        results = json.loads((a.out / "results.json").read_text())
        for r in results:
            run = a.out / "runs" / r["name"]
            r["verdict"], r["why"] = judge(run, r["scene"] in CONTROL_SCENES) if run.is_dir() else \
                ("no-output", "no run directory")
    else:
        results = []
        with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, min(a.jobs, 2))) as pool:
            for r in pool.map(lambda c: one(c, a.out, shlex.split(a.twoview), a.timeout),
                                   cases(a.only, a.paths, [int(c) for c in a.cadences.split(",")], not a.one_dt)):
                results.append(r)
                print(f"{r['name']:70} exit {r['exit']!s:7} {r['status']!s:11} {r['verdict']:9} {r['why']}",
                      flush=True)
    (a.out / "results.json").write_text(json.dumps(results, indent=1))
    text, tot = table(results)
    bad = [r for r in results if r["exit"] != 2 and r["verdict"] == "blew"
           and not (r["status"] == "unstable" and r["exit"] == 3)]
    text += "\n\nblow-ups not reported unstable (exit 3):\n" + "\n".join(
        f"  {r['name']}: exit {r['exit']}, {r['status']}; {r['why']}; {r['stderr'][:160]}" for r in bad)
    unclear = [r for r in results if r["exit"] != 2 and r["verdict"] in ("unclear", "no-output")]
    text += "\n\nunclear or without output:\n" + "\n".join(
        f"  {r['name']}: exit {r['exit']}, {r['status']}; {r['why']}; {r['stderr'][:160]}" for r in unclear)
    (a.out / "table.txt").write_text(text + "\n")
    print(text)
    return 1 if tot[5] or tot[4] else 0


if __name__ == "__main__":
    sys.exit(main())
