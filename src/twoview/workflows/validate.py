"""``twoview validate SCENE``: run a scene's validation cases, write report.json and report.html.

Cases live in ``validation/<builder>.toml`` at the project root: expected
values, tolerances and the source of each.  The measurements are made by the
scene's validator module (``VALIDATORS``).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from ..errors import InputError
from ..report import render_html
from ..rundir import staged, versions, write_json
from ..scene.loader import inputs_dir, load_scene
from ..verdicts import report_record
from types import SimpleNamespace

from . import validate_chain, validate_column, validate_free_expansion, validate_spam

VALIDATORS = {"chain": validate_chain, "free-expansion": validate_free_expansion,
              "spam-free-expansion": SimpleNamespace(run_checks=validate_spam.run_checks_spam),
              "sph-gas": SimpleNamespace(run_checks=validate_spam.run_checks_gas),
              "md-column": validate_column}


def validation_dir() -> Path:
    return inputs_dir().parent / "validation"


def load_case(builder: str) -> dict:
    path = validation_dir() / f"{builder}.toml"
    if builder not in VALIDATORS or not path.is_file():
        have = ", ".join(sorted(VALIDATORS))
        raise InputError(f"no validation cases for scene builder {builder!r}; scenes with validation: {have}")
    return tomllib.loads(path.read_text())


def validate(spec: str, out_dir, sets=(), progress: bool = True, quick: bool = False) -> dict:
    """Run the validation cases of ``spec``; ``quick`` applies the case's [quick] settings first."""
    scene = load_scene(spec, sets)
    case = load_case(scene.builder)
    quick = quick and "quick" in case  # scenes without a quick variant already validate in seconds
    if quick:
        sets = [*case["quick"]["set"], *sets]
        scene = load_scene(spec, sets)
    module = VALIDATORS[scene.builder]
    with staged(out_dir) as stage:
        (stage / "runs").mkdir()
        (stage / "figures").mkdir()
        checks, figures, notes, extra = module.run_checks(stage, spec, list(sets), case, progress)
        from ..engines.lammps.loader import lammps_version

        record = report_record(scene.name, checks, versions=versions(lammps_version()), quick=quick, **extra)
        write_json(stage / "report.json", record)
        html = render_html(record, [(cap, stage / "figures" / name) for cap, name in figures], notes,
                           title=f"twoview validation: {scene.title}", advice=extra.get("advice"))
        (stage / "report.html").write_text(html)
    return record
