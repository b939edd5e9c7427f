"""The values of a summary.json against the files they were computed from, for ``twoview check``.

A summary is believed only where it agrees with what can be recomputed cheaply from the run's own files:

- the types: every number it records a whole number or a finite float as written (no ``"100"``, no ``true``);
- the run settings (scene name, integrator, dt, steps, thermo_every, dump_every) against scene.toml, the
  resolved scene the run was made from;
- ``steps_completed`` against the last row of thermo.csv, and ``time`` of every row against step x dt;
- ``n_particles`` against the atom count of traj.dump's first frame; an ``ok`` status against a non-finite
  energy in thermo.csv;
- the energy record (initial, final, final_step, scale, final_rel_error, max_abs_rel_error) recomputed from
  thermo.csv by the function that wrote it, equal to a few units in the last place (JSON writes floats as
  their shortest repr, which reads back exactly; the margin only spares a platform's last-bit rounding).
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np

from ..errors import ReadError
from ..rundir import energy_record, read_thermo
from ..scene.params import typed_value

EXACT = 4 * np.finfo(float).eps  # relative: a few units in the last place
ENERGY_KEYS = ("initial", "final", "final_step", "scale", "final_rel_error", "max_abs_rel_error")


def typed(summary: dict, key: str, kind, problems: list, *, optional: bool = False, low=None):
    """summary[key] by the one typing rule for numbers from files, or None with a problem appended."""
    if key not in summary or (optional and summary[key] is None):
        if not optional:
            problems.append(f"summary.json lacks {key}")
        return None
    try:
        v = typed_value(f"summary.json {key}", summary[key], kind, error=ReadError)
    except ReadError as err:
        problems.append(str(err))
        return None
    if low is not None and v < low:
        problems.append(f"summary.json {key} = {v!r} is below {low}")
        return None
    return v


def _same(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return a == b or abs(a - b) <= EXACT * max(abs(a), abs(b))


def _scene_record(run_dir: Path) -> dict | None:
    if not (run_dir / "scene.toml").is_file():  # missing, or a pipe that would block: named by the file checks
        return None
    try:
        data = tomllib.loads((run_dir / "scene.toml").read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return None  # a missing or unreadable scene.toml is a file problem, named by its hash check
    run, out = data.get("run", {}), data.get("output", {})
    return {"scene": data.get("name"), "integrator": run.get("integrator"), "dt": run.get("dt"),
            "steps": run.get("steps"), "thermo_every": out.get("thermo_every"), "dump_every": out.get("dump_every")}


def _dump_atoms(path: Path) -> int | None:
    """The atom count of the first frame of a LAMMPS text dump (its fourth line), None when unreadable."""
    try:
        with open(path, encoding="ascii") as fh:
            head = [fh.readline() for _ in range(4)]
        return int(head[3]) if head[2].startswith("ITEM: NUMBER OF ATOMS") else None
    except (OSError, UnicodeDecodeError, ValueError):
        return None


def value_problems(run_dir, s: dict) -> list[str]:
    """What summary.json ``s`` records that its run directory's files contradict; empty when they agree."""
    run_dir = Path(run_dir)
    problems: list[str] = []
    steps = typed(s, "steps", int, problems, low=0)
    done = typed(s, "steps_completed", int, problems, low=0)
    dt = typed(s, "dt", float, problems)
    n = typed(s, "n_particles", int, problems, low=0)
    for key, kind, low in (("wall_seconds", float, 0.0), ("force_evaluations", int, 0), ("ranks", int, 1),
                           ("threads", int, 1)):
        typed(s, key, kind, problems, optional=True, low=low)
    out = s.get("outputs") if isinstance(s.get("outputs"), dict) else {}
    every = {k: typed(out, k, int, problems, low=1) for k in ("thermo_every", "dump_every")}
    scene = _scene_record(run_dir)
    if scene is not None:
        mine = {"scene": s.get("scene"), "integrator": s.get("integrator"), "dt": dt, "steps": steps, **every}
        for key, want in scene.items():
            if want is not None and mine[key] is not None and mine[key] != want:
                problems.append(f"summary.json records {key} = {mine[key]!r}; scene.toml, the run's scene, has "
                                f"{want!r}")
    try:
        thermo = read_thermo(run_dir, whole_rows=True)
    except (ReadError, OSError, UnicodeDecodeError):
        return problems  # named by the file checks
    if done is not None:
        last = int(thermo["step"][-1]) if thermo["step"].size else 0
        if done != last:
            problems.append(f"summary.json records steps_completed = {done}; thermo.csv ends at step {last}")
    if dt is not None and thermo["step"].size:
        bad = ~np.isclose(thermo["time"], thermo["step"] * dt, rtol=EXACT, atol=0.0)
        if bad.any():
            k = int(np.argmax(bad))
            problems.append(f"thermo.csv time {float(thermo['time'][k])!r} at step {int(thermo['step'][k])} is not step x dt "
                            f"with the dt = {dt!r} summary.json records")
    if s.get("status") == "ok":
        finite = np.isfinite(np.column_stack([thermo[c] for c in ("ke", "pe", "etotal")])).all(axis=1)
        if not finite.all():
            problems.append(f"status ok, but thermo.csv holds a non-finite energy at step "
                            f"{int(thermo['step'][int(np.argmin(finite))])}: the run blew up")
    if n is not None and (run_dir / "traj.dump").is_file():
        atoms = _dump_atoms(run_dir / "traj.dump")
        if atoms is not None and atoms != n:
            problems.append(f"summary.json records n_particles = {n}; traj.dump's first frame holds {atoms} atoms")
    energy = s.get("energy")
    if not isinstance(energy, dict):
        problems.append("summary.json has no energy record")
        return problems
    again = energy_record(thermo)
    for key in ENERGY_KEYS:
        if key not in again:
            continue
        got = energy.get(key)
        if got is not None and not (isinstance(got, (int, float)) and not isinstance(got, bool)):
            problems.append(f"summary.json energy {key} = {got!r} is not a number")
        elif not _same(got, again[key]):
            problems.append(f"summary.json records energy {key} = {got!r}; thermo.csv gives {again[key]!r}")
    return problems
