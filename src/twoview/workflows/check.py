"""``twoview check RUN_DIR``: verify a run directory against its summary.json.

Checks that the summary is a run summary, that every file it lists exists with the recorded size and sha256,
that no file was added, that the outputs are complete for the recorded steps and intervals (every
thermo.csv row, every traj.dump frame, LAMMPS's closing log line) and that the status agrees with them.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import ReadError
from ..rundir import output_problems, read_summary, require_keys, sha256_of

STATUSES = ("ok", "unstable", "interrupted", "error")


def check_run(run_dir) -> tuple[dict, list[str]]:
    """(summary, problems): an empty list when the run directory is what its summary says."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ReadError(f"{str(run_dir)!r} is not a directory")
    s = require_keys(read_summary(run_dir), ("status", "steps", "engine", "outputs"), run_dir)
    problems = []
    if s["status"] not in STATUSES:
        problems.append(f"status {s['status']!r} is not one of {', '.join(STATUSES)}")
    files = s.get("files")
    if not isinstance(files, dict):
        problems.append("summary.json lists no output files (written by a twoview older than its checks)")
        files = {}
    for name, rec in files.items():
        p = run_dir / name
        if not p.is_file():
            problems.append(f"{name} is missing")
        elif p.stat().st_size != rec.get("bytes"):
            problems.append(f"{name} has {p.stat().st_size} bytes, not the {rec.get('bytes')} recorded")
        elif sha256_of(p) != rec.get("sha256"):
            problems.append(f"{name} differs from the run's (sha256)")
    if files:
        extra = sorted(str(p.relative_to(run_dir)) for p in run_dir.rglob("*")
                       if p.is_file() and str(p.relative_to(run_dir)) not in files and p.name != "summary.json")
        if extra:
            problems.append("files not written by the run: " + ", ".join(extra))
    if s["status"] == "ok":
        out = s["outputs"] if isinstance(s["outputs"], dict) else {}
        try:
            problems += output_problems(run_dir, int(s["steps"]), int(out.get("thermo_every", 1)),
                                        int(out.get("dump_every", 1)), lammps_log=s["engine"] == "lammps")
        except (TypeError, ValueError):
            problems.append("outputs in summary.json is not a record of thermo_every and dump_every")
        if s.get("steps_completed") != s["steps"]:
            problems.append(f"status ok but steps_completed = {s.get('steps_completed')} of {s['steps']}")
    return s, problems
