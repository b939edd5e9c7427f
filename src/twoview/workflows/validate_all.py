"""``twoview validate all``: every scene's validation case, one after another, into one folder.

Each scene that has ``validation/<scene>.toml`` is validated into ``OUT/<scene>/`` exactly as
``twoview validate SCENE`` would write it (report.html, report.json, runs/, figures/); then OUT gets
index.html (one line per scene), junit.xml (JUnit XML for CI systems) and suite.json (the same numbers as data).
A scene whose validation raises an error is recorded as such (its traceback in ``OUT/<scene>/error.txt``, the
runs it finished kept) and the next scene runs.  The whole folder is staged (twoview.rundir.staged): a suite
that is stopped or killed leaves nothing under OUT.
"""

from __future__ import annotations

import sys
import time
import traceback
from datetime import datetime, timezone
from pathlib import Path

from ..engines.lammps.loader import lammps_version
from ..errors import InputError
from ..report import format_seconds
from ..rundir import staged, versions, write_json
from ..suite_report import junit_xml, render_index, scene_counts
from .validate import plan_validation, validate_into, validation_dir


def suite_scenes() -> list[str]:
    """The scenes with a validation case, in name order."""
    return sorted(p.stem for p in validation_dir().glob("*.toml"))


def choose_scenes(text: str | None) -> list[str]:
    """The scenes of ``--scenes a,b`` (in the order given, each once), or all of them; unknown names are refused."""
    known = suite_scenes()
    if text is None:
        return known
    names = list(dict.fromkeys(t.strip() for t in text.split(",") if t.strip()))
    if not names:
        raise InputError(f"--scenes names no scene; scenes with validation: {', '.join(known)}")
    unknown = [n for n in names if n not in known]
    if unknown:
        raise InputError(f"--scenes: no validation case for {', '.join(map(repr, unknown))}; "
                         f"scenes with validation: {', '.join(known)}")
    return names


class SuiteProgress:
    """The suite's own line between the runs' progress lines:
    ``validate all [####------] scene 3 of 9: md-column, 1 min 12 s elapsed, about 2 min left``.
    The time left is the mean wall time of the scenes done times the scenes still to run."""

    def __init__(self, total: int, enabled: bool = True, stream=None):
        self.total, self.enabled, self.stream = total, enabled, stream or sys.stderr
        self.t0 = time.perf_counter()
        self.done_seconds: list[float] = []

    def estimate_left(self) -> float | None:
        if not self.done_seconds:
            return None
        return sum(self.done_seconds) / len(self.done_seconds) * (self.total - len(self.done_seconds))

    def _write(self, text: str) -> None:
        if self.enabled:
            self.stream.write(text + "\n")
            self.stream.flush()

    def start(self, k: int, scene: str) -> None:
        filled = round(10 * (k - 1) / self.total)
        left = self.estimate_left()
        when = ("the time left is known after the first scene" if left is None else
                f"{format_seconds(time.perf_counter() - self.t0)} elapsed, about {format_seconds(left)} left")
        self._write(f"validate all [{'#' * filled}{'-' * (10 - filled)}] scene {k} of {self.total}: {scene}; {when}")

    def finish(self, scene: str, verdict: str, detail: str, seconds: float) -> None:
        self.done_seconds.append(seconds)
        self._write(f"validate all: {scene} {verdict}: {detail} in {format_seconds(seconds)}")


def _validate_scene(scene: str, folder: Path, quick: bool, progress: bool) -> dict:
    """One scene into ``folder``: its suite entry, with the record, or the error it raised."""
    t0 = time.perf_counter()
    folder.mkdir()
    try:
        plan = plan_validation(scene, (), quick)
        record = validate_into(plan, folder, progress)
    except Exception as err:  # a scene's failure is recorded; the suite goes on (Ctrl-C and SIGTERM stop it)
        text = traceback.format_exc()
        (folder / "error.txt").write_text(text)
        return {"scene": scene, "verdict": "error", "wall_seconds": time.perf_counter() - t0, "report": None,
                "error": f"{type(err).__name__}: {err}", "error_type": type(err).__name__, "traceback": text,
                "error_file": f"{scene}/error.txt", "record": None}
    return {"scene": scene, "verdict": "passed" if record["passed"] else "FAILED",
            "wall_seconds": time.perf_counter() - t0, "report": f"{scene}/report.html", "record": record}


def suite_record(entries: list[dict], quick: bool, wall_seconds: float, timestamp: str) -> dict:
    counts = [scene_counts(e) for e in entries]
    recs = [e["record"] for e in entries if e.get("record") is not None]
    return {"passed": bool(entries) and all(e["verdict"] == "passed" for e in entries), "quick": quick,
            "timestamp": timestamp, "wall_seconds": wall_seconds, "n_scenes": len(entries),
            "n_checks": sum(r["n_checks"] for r in recs), "n_failed": sum(r["n_failed"] for r in recs),
            "n_skipped": sum(c["skipped"] for c in counts), "n_errors": sum(c["errors"] for c in counts),
            "versions": versions(lammps_version()), "scenes": entries}


def _saved(suite: dict) -> dict:
    """suite.json: the suite record without the scenes' whole records (each is its report.json)."""
    scenes = []
    for e in suite["scenes"]:
        rec = e.get("record")
        row = {k: v for k, v in e.items() if k not in ("record", "traceback")}
        if rec is not None:
            row |= {"n_checks": rec["n_checks"], "n_failed": rec["n_failed"], "n_skipped": len(rec.get("skipped", [])),
                    "failed_checks": [c["name"] for c in rec["checks"] if not c["passed"]]}
        scenes.append(row)
    return {**suite, "scenes": scenes}


def validate_all(out_dir, scenes: str | None = None, quick: bool = False, progress: bool = True,
                 stream=None) -> dict:
    """Validate ``scenes`` (``--scenes`` text; None: every scene with a case) into ``out_dir``; the suite record."""
    names = choose_scenes(scenes)
    bar = SuiteProgress(len(names), progress, stream)
    timestamp = datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%S")
    t0 = time.perf_counter()
    with staged(out_dir) as stage:
        entries = []
        for k, scene in enumerate(names, 1):
            bar.start(k, scene)
            entry = _validate_scene(scene, stage / scene, quick, progress)
            rec = entry["record"]
            bar.finish(scene, entry["verdict"], entry.get("error", "") if rec is None else
                       f"{rec['n_checks'] - rec['n_failed']} of {rec['n_checks']} checks passed", entry["wall_seconds"])
            entries.append(entry)
        suite = suite_record(entries, quick, time.perf_counter() - t0, timestamp)
        (stage / "junit.xml").write_text(junit_xml(suite))
        (stage / "index.html").write_text(render_index(suite))
        write_json(stage / "suite.json", _saved(suite))
    return suite
