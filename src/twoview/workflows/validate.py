"""``twoview validate SCENE``: make a case's runs, evaluate its checks, write report.json and report.html.

The case is data (``validation/<builder>.toml``, layout in twoview.checks.schema):
the runs to make and, per check, a registered measurement, the expected value
or theory, the comparison kind, the tolerance and the source.  This one runner
serves every scene; a scene adds only its own measurements and its figures
(SceneBuilder.validation_report).
"""

from __future__ import annotations

from pathlib import Path

from ..checks.evaluate import evaluate_checks
from ..checks.kinds import report_record
from ..checks.measures import Context, Run
from ..checks.schema import Case, load_case, quick_case
from ..engines.lammps.loader import lammps_version
from ..errors import InputError
from ..report import render_html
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
    """Every run of the case, in file order, into ``stage/runs/<name>``."""
    runs = {}
    for name, rs in case.runs.items():
        scene_spec = rs.scene or spec
        run_sets = _run_sets(rs.sets, sets, rs.inherit)
        over = dict(rs.overrides)
        if rs.dt_factor is not None:
            over["dt"] = load_scene(scene_spec, run_sets, {k: v for k, v in over.items() if k != "dt"}).run.dt \
                * rs.dt_factor
        scene = load_scene(scene_spec, run_sets, over)
        folder = stage / "runs" / name.replace(", ", "-").replace("=", "")
        summary = run_scene(scene, folder, rs.engine, ranks=rs.ranks, progress=progress,
                            fixed=("integrator",) if "integrator" in over else ())
        runs[name] = Run(name=name, group=rs.group, scene=scene, dir=folder, summary=summary)
    return runs


def validate(spec: str, out_dir, sets=(), progress: bool = True, quick: bool = False) -> dict:
    """Run the validation case of ``spec``; ``quick`` applies the case's [quick] sets first."""
    scene = load_scene(spec, sets)
    case = case_for(scene.builder)
    quick = quick and case.quick is not None  # scenes without a quick variant already validate in seconds
    skipped = []
    if quick:
        short = quick_case(case)
        skipped = [c.name for c in case.checks if c not in short.checks]
        case = short
    all_sets = [*case.sets, *(case.quick if quick else ()), *sets]
    load_scene(spec, all_sets)  # refuse bad input before any run
    with staged(out_dir) as stage:
        (stage / "runs").mkdir()
        (stage / "figures").mkdir()
        runs = make_runs(case, spec, all_sets, stage, progress)
        ctx = Context(runs, case.groups, stage, case)
        checks, not_applicable = evaluate_checks(case.checks, ctx)
        if skipped:
            not_applicable = [*not_applicable, f"Left out of --quick (full validation only): {', '.join(skipped)}."]
        report = get_builder(scene.builder).validation_report(ctx)
        record = report_record(scene.name, checks, versions=versions(lammps_version()), quick=quick,
                               case=str(case.path.name), not_applicable=not_applicable, **report.extra)
        if report.advice:
            record["advice"] = report.advice
        if report.tables:
            record["tables"] = report.tables
        write_json(stage / "report.json", record)
        html = render_html(record, [(cap, stage / "figures" / name) for cap, name in report.figures],
                           report.notes + not_applicable, title=f"twoview validation: {scene.title}",
                           advice=report.advice, tables=report.tables)
        (stage / "report.html").write_text(html)
    return record
