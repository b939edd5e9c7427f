"""``twoview check RUN_DIR``: verify a run directory against its summary.json.

Checks that the summary is a run summary, that every file it lists exists with the recorded size and sha256,
that no file was added, that the outputs are complete for the recorded steps and intervals (every
thermo.csv row, every traj.dump frame, LAMMPS's closing log line), that the status agrees with them, and that
the summary's own values agree with the files (:mod:`twoview.workflows.summary_values`).

The folder is evidence, not instructions: a ``files`` entry that is not a plain relative path inside the
folder (absolute, with ``..``, through a link) and any symbolic link in the folder are problems, and nothing
outside the folder is opened, hashed or listed.
"""

from __future__ import annotations

import os
from pathlib import Path, PurePosixPath

from ..errors import ReadError
from ..rundir import output_problems, read_summary, require_keys, sha256_of
from .summary_values import typed, value_problems

STATUSES = ("ok", "unstable", "interrupted", "error")


def _plain_name(name) -> bool:
    """Whether a ``files`` key names a path inside the run folder: relative, no ``..``, no empty part."""
    if not isinstance(name, str) or not name or "\\" in name or "\0" in name:
        return False
    p = PurePosixPath(name)
    return not p.is_absolute() and all(part not in ("", ".", "..") for part in name.split("/"))


def _walk(run_dir: Path) -> tuple[set, list]:
    """(relative paths of the regular files under ``run_dir``, relative paths of its symbolic links), never
    following a link."""
    files, links = set(), []
    for root, dirs, names in os.walk(run_dir, followlinks=False):
        rel_root = Path(root).relative_to(run_dir)
        for d in list(dirs):
            if (Path(root) / d).is_symlink():
                links.append(str(rel_root / d))
                dirs.remove(d)
        for nm in names:
            rel = str(rel_root / nm)
            if (Path(root) / nm).is_symlink():
                links.append(rel)
            elif (Path(root) / nm).is_file():
                files.add(rel)
    return files, sorted(links)


def _file_problems(run_dir: Path, files: dict, present: set, links: list) -> list[str]:
    problems = [f"{name} is a symbolic link (not verified, not followed)" for name in links]
    for name, rec in files.items():
        if not _plain_name(name):
            problems.append(f"summary.json lists {name!r}: not a file of the run folder (refused, not read)")
            continue
        if name in links or any(name.startswith(link + "/") for link in links):
            continue  # named above
        if not isinstance(rec, dict):
            problems.append(f"summary.json's record of {name} is not {{sha256, bytes}}")
            continue
        size = typed(rec, "bytes", int, problems, low=0)
        if name not in present:
            problems.append(f"{name} is missing")
        elif size is None:
            continue
        elif (run_dir / name).stat().st_size != size:
            problems.append(f"{name} has {(run_dir / name).stat().st_size} bytes, not the {size} recorded")
        elif sha256_of(run_dir / name) != rec.get("sha256"):
            problems.append(f"{name} differs from the run's (sha256)")
    return problems


def check_run(run_dir) -> tuple[dict, list[str]]:
    """(summary, problems): an empty list when the run directory is what its summary says."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ReadError(f"{str(run_dir)!r} is not a directory")
    if (run_dir / "summary.json").is_symlink():
        raise ReadError(f"{run_dir / 'summary.json'} is a symbolic link: not the summary of this run folder")
    s = require_keys(read_summary(run_dir), ("status", "steps", "engine", "outputs"), run_dir)
    problems = []
    if s["status"] not in STATUSES:
        problems.append(f"status {s['status']!r} is not one of {', '.join(STATUSES)}")
    present, links = _walk(run_dir)
    files = s.get("files")
    if not isinstance(files, dict):
        problems.append("summary.json lists no output files (written by a twoview older than its checks)")
        files = {}
    problems += _file_problems(run_dir, files, present, links)
    if files:
        extra = sorted(p for p in present if p not in files and p != "summary.json")
        if extra:
            problems.append("files not written by the run: " + ", ".join(extra))
    if links:  # what a link points to is not the run's: no file content is read
        return s, problems
    problems += value_problems(run_dir, s)
    if s["status"] == "ok":
        out = s["outputs"] if isinstance(s["outputs"], dict) else {}
        every = [typed(out, k, int, [], low=1) if k in out else 1 for k in ("thermo_every", "dump_every")]
        if None in every:
            problems.append("outputs in summary.json is not a record of thermo_every and dump_every")
        else:
            problems += output_problems(run_dir, s["steps"], every[0], every[1], lammps_log=s["engine"] == "lammps")
        if s.get("steps_completed") != s["steps"]:
            problems.append(f"status ok but steps_completed = {s.get('steps_completed')} of {s['steps']}")
    return s, problems
