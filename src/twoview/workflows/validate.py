"""``twoview validate SCENE``: make a case's runs, evaluate its checks, write report.json and report.html.

The case is data (``validation/<builder>.toml``, layout in twoview.checks.schema):
the runs to make and, per check, a registered measurement, the expected value
or theory, the comparison kind, the tolerance and the source.  This one runner
serves every scene; a scene adds only its own measurements and its figures
(SceneBuilder.validation_report).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from ..checks.evaluate import evaluate_check
from ..checks.kinds import Check, report_record
from ..checks.measures import Context, Run
from ..checks.schema import Case, load_case, quick_case
from ..engines.lammps.loader import lammps_version
from ..errors import InputError
from ..monitor import Overall
from ..report import headline, render_html
from ..rundir import staged, versions, write_json
from ..scene.loader import inputs_dir
from ..scenes import get_builder, load_scene
from .run import run_scene


def validation_dir() -> Path:
    return inputs_dir().parent / "validation"


def case_for(builder: str) -> Case:
    path = validation_dir() / f"{builder}.toml"
    if not path.is_file():
        have = ", ".join(sorted(p.stem for p in validation_dir().glob("*.toml")))
        raise InputError(f"no validation cases for scene builder {builder!r}; scenes with validation: {have}")
    case = load_case(path)
    if case.scene != builder:
        raise InputError(f"{path.name} validates scene {case.scene!r}, not {builder!r}")
    return case


def _run_sets(spec_sets, base_sets, inherit) -> list[str]:
    sets = list(base_sets)
    if inherit is not None:
        sets = [s for s in sets if s.split("=", 1)[0].strip().rpartition(".")[2] in inherit]
    return [*sets, *spec_sets]


def make_runs(case: Case, spec: str, sets: list[str], stage: Path, progress: bool) -> dict[str, Run]:
    """Every run of the case, in file order, into ``stage/runs/<name>``; with ``progress`` a line before each run
    with the runs done and the time left (:class:`twoview.monitor.Overall`)."""
    planned = []
    for name, rs in case.runs.items():
        scene_spec = rs.scene or spec
        run_sets = _run_sets(rs.sets, sets, rs.inherit)
        over = dict(rs.overrides)
        if rs.dt_factor is not None:
            over["dt"] = load_scene(scene_spec, run_sets, {k: v for k, v in over.items() if k != "dt"}).run.dt \
                * rs.dt_factor
        planned.append((name, rs, over, load_scene(scene_spec, run_sets, over)))
    # expected cost: particles x steps x force evaluations a step (RK4: four)
    weights = [s.particles.n * s.run.steps * (4 if s.run.integrator == "rk4" else 1) for *_, s in planned]
    overall = Overall(f"validate {case.scene}", weights, progress)
    runs = {}
    for k, (name, rs, over, scene) in enumerate(planned):
        overall.start(k, f"{name} ({rs.engine})")
        folder = stage / "runs" / name.replace(", ", "-").replace("=", "")
        summary = run_scene(scene, folder, rs.engine, ranks=rs.ranks, progress=progress,
                            fixed=("integrator",) if "integrator" in over else ())
        runs[name] = Run(name=name, group=rs.group, scene=scene, dir=folder, summary=summary)
    return runs


def _skipped_record(not_applicable: list[str], left_out: list[str]) -> list[dict]:
    """The checks a validation did not evaluate, each {"name", "reason"}: those that do not apply (evaluate_check
    writes "NAME: not applicable (WHY)") and those left out of --quick."""
    out = []
    for line in not_applicable:
        name, sep, why = line.partition(": not applicable (")
        out.append({"name": name, "reason": f"not applicable ({why}" if sep else line})
    out += [{"name": n, "reason": "left out of --quick (full validation only)"} for n in left_out]
    return out


def _runs_record(runs: dict[str, Run], stage: Path) -> list[dict]:
    """What each run of the validation was, from its summary.json: engine, integrator, N, dt, steps, wall time."""
    out = []
    for run in runs.values():
        s = run.summary
        out.append({"name": run.name, "dir": run.dir.relative_to(stage).as_posix(), "engine": s.get("engine"),
                    "integrator": s.get("integrator"), "n_particles": s.get("n_particles"), "dt": s.get("dt"),
                    "steps": s.get("steps"), "steps_completed": s.get("steps_completed"),
                    "ranks": s.get("ranks", 1), "wall_seconds": s.get("wall_seconds"), "status": s.get("status"),
                    "notes": list(s.get("notes", [])) + list(s.get("warnings", []))})
    return out


def _evaluate_timed(specs, ctx: Context) -> tuple[list[Check], list[str], list[float], list[list[str]]]:
    """evaluate_checks, with the seconds each check's evaluation took (a measurement that yields several checks
    shares its time evenly among them) and the names of the runs each check measures."""
    checks, skipped, seconds, measured = [], [], [], []
    for spec in specs:
        t0 = time.perf_counter()
        c, s = evaluate_check(spec, ctx)
        dt = time.perf_counter() - t0
        checks += c
        skipped += s
        seconds += [dt / len(c)] * len(c) if c else []  # a check that does not apply yields none
        measured += [[r.name for r in ctx.select(spec.runs)]] * len(c)
    ctx.checks = checks
    return checks, skipped, seconds, measured


@dataclass(frozen=True)
class Plan:
    """A validation ready to run: the scene spec, its case (the --quick variant where asked and available), the
    sets every run gets, and the names of the checks --quick leaves out."""

    spec: str
    title: str
    builder: str
    case: Case
    sets: tuple
    quick: bool
    left_out: tuple


def plan_validation(spec: str, sets=(), quick: bool = False) -> Plan:
    """Load and check everything a validation needs before any run: bad input is refused here."""
    scene = load_scene(spec, sets)
    case = case_for(scene.builder)
    quick = quick and case.quick is not None  # scenes without a quick variant already validate in seconds
    left_out = []
    if quick:
        short = quick_case(case)
        left_out = [c.name for c in case.checks if c not in short.checks]
        case = short
    all_sets = (*case.sets, *(case.quick if quick else ()), *sets)
    load_scene(spec, list(all_sets))
    return Plan(spec, scene.title, scene.builder, case, all_sets, quick, tuple(left_out))


def validate_into(plan: Plan, folder: Path, progress: bool = True) -> dict:
    """Make the plan's runs under ``folder/runs``, evaluate its checks, write ``folder``'s report.json and
    report.html (figures under ``folder/figures``); return the record.  ``folder`` exists and is empty."""
    t0 = time.perf_counter()
    (folder / "runs").mkdir()
    (folder / "figures").mkdir()
    runs = make_runs(plan.case, plan.spec, list(plan.sets), folder, progress)
    ctx = Context(runs, plan.case.groups, folder, plan.case)
    checks, not_applicable, seconds, measured = _evaluate_timed(plan.case.checks, ctx)
    if plan.left_out:
        not_applicable = [*not_applicable,
                          f"Left out of --quick (full validation only): {', '.join(plan.left_out)}."]
    report = get_builder(plan.builder).validation_report(ctx)
    record = report_record(plan.builder, checks, versions=versions(lammps_version()), quick=plan.quick,
                           case=str(plan.case.path.name), not_applicable=not_applicable, **report.extra)
    for c, sec, names in zip(record["checks"], seconds, measured):
        c["seconds"] = sec
        c["runs"] = names
    record["title"] = plan.title
    effective: dict[str, str] = {}  # a later --set of a key replaces an earlier one (the quick sets the case's)
    for text in plan.sets:
        key = text.split("=", 1)[0].strip()
        effective.pop(key, None)
        effective[key] = text
    record["sets"] = list(effective.values())
    record["skipped"] = _skipped_record([n for n in not_applicable if not n.startswith("Left out of --quick")],
                                        list(plan.left_out))
    record["runs"] = _runs_record(runs, folder)
    if report.advice:
        record["advice"] = report.advice
    if report.tables:
        record["tables"] = report.tables
    record["figures"] = [{"caption": cap, "file": f"figures/{name}"} for cap, name in report.figures]
    if report.notes:
        record["notes"] = list(report.notes)
    record["headline"] = headline(record)
    record["wall_seconds"] = time.perf_counter() - t0
    write_json(folder / "report.json", record)
    html = render_html(record, [(cap, folder / "figures" / name) for cap, name in report.figures],
                       report.notes + not_applicable, title=f"twoview validation: {plan.title}",
                       advice=report.advice, tables=report.tables)
    (folder / "report.html").write_text(html)
    return record


def validate(spec: str, out_dir, sets=(), progress: bool = True, quick: bool = False) -> dict:
    """Run the validation case of ``spec``; ``quick`` applies the case's [quick] sets first."""
    plan = plan_validation(spec, sets, quick)
    with staged(out_dir) as stage:
        record = validate_into(plan, stage, progress)
    return record
