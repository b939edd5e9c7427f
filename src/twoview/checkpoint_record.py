"""The record that commits a checkpoint, and the checks a resume makes against it before it changes anything.

``checkpoint.json`` in a staging folder names the checkpoint's data file (the reference engine's
``checkpoint.npz``, LAMMPS's ``checkpoint-STEP.restart``) with its size and sha256, the step, the engine, the
sha256 of the stage's scene.toml and resume.json as they were when the run started, and the size and sha256 of
the part of each output (thermo.csv, traj.dump) written up to the checkpoint.  A resume believes a checkpoint
only when every one of them still holds (:func:`verify`): an edited scene or engine, a checkpoint of another
run, a truncated or deleted output, or a damaged restart file is refused before anything is touched.

The reference engine writes checkpoint.npz and the record as two files: the new record is written to
``.checkpoint.json.tmp`` (synced) before checkpoint.npz is replaced, and renamed after it, so a kill between
the two renames leaves the new checkpoint.npz with the old record and the new one beside it, and
:func:`verify` takes whichever record matches the data file.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from .errors import ReadError

RECORD = "checkpoint.json"
PENDING = f".{RECORD}.tmp"
OUTPUTS = ("thermo.csv", "traj.dump")  # what a resume truncates to the checkpoint and continues
RUN_INPUTS = ("scene.toml", "resume.json")  # what the run was started with


def sha256_prefix(path: Path, nbytes: int | None = None) -> str:
    """sha256 of the first ``nbytes`` bytes of ``path`` (all of it: None)."""
    h = hashlib.sha256()
    left = None if nbytes is None else int(nbytes)
    with open(path, "rb") as fh:
        while left is None or left > 0:
            block = fh.read(1 << 20 if left is None else min(1 << 20, left))
            if not block:
                break
            h.update(block)
            if left is not None:
                left -= len(block)
    if left:
        raise ReadError(f"{path} is shorter than the {nbytes} bytes recorded")
    return h.hexdigest()


class PrefixHashes:
    """Running sha256 of files that only grow between checkpoints: each call hashes only what was appended since
    the last one (a file that became shorter, as after a resume's truncation, is hashed again from its start)."""

    def __init__(self):
        self.state: dict[str, tuple] = {}

    def entry(self, path: Path, nbytes: int) -> dict:
        h, done = self.state.get(str(path), (None, 0))
        if h is None or nbytes < done:
            h, done = hashlib.sha256(), 0
        with open(path, "rb") as fh:
            fh.seek(done)
            left = nbytes - done
            while left > 0:
                block = fh.read(min(1 << 20, left))
                if not block:
                    raise ReadError(f"{path} became shorter than {nbytes} bytes while it was written")
                h.update(block)
                left -= len(block)
        self.state[str(path)] = (h, nbytes)
        return {"bytes": int(nbytes), "sha256": h.copy().hexdigest()}


def make_record(folder: Path, *, engine: str, step: int, data_file: str, output_bytes: dict, hashes: PrefixHashes,
                data_path: Path | None = None, **more) -> dict:
    """The record of the checkpoint of ``step`` whose data file will be ``folder/data_file`` (now at
    ``data_path``, if it is still to be renamed); ``output_bytes``: {output name: its size at the checkpoint}."""
    folder = Path(folder)
    data = Path(data_path) if data_path is not None else folder / data_file
    return {
        **more,
        "engine": engine,
        "step": int(step),
        "file": data_file,
        "file_bytes": data.stat().st_size,
        "file_sha256": sha256_prefix(data),
        "outputs": {name: hashes.entry(folder / name, n) for name, n in output_bytes.items()},
        "inputs": {name: sha256_prefix(folder / name) for name in RUN_INPUTS if (folder / name).is_file()},
    }


def write_pending(folder: Path, record: dict) -> Path:
    """Write the record to its temporary name, synced; :func:`commit` renames it into place."""
    tmp = Path(folder) / PENDING
    with open(tmp, "w") as fh:
        fh.write(json.dumps(record))
        fh.flush()
        os.fsync(fh.fileno())
    return tmp


def commit(folder: Path) -> None:
    """Rename the pending record into place: the checkpoint it names is the one to continue from."""
    os.replace(Path(folder) / PENDING, Path(folder) / RECORD)


def _candidates(folder: Path) -> list[dict]:
    out = []
    for name in (RECORD, PENDING):
        p = Path(folder) / name
        try:
            rec = json.loads(p.read_text())
        except FileNotFoundError:
            continue
        except (OSError, ValueError, UnicodeDecodeError) as err:
            if name == RECORD:
                raise ReadError(f"{p} cannot be read: {err}") from None
            continue  # a pending record cut by a kill: the committed one stands
        if not isinstance(rec, dict):
            raise ReadError(f"{p} is not a checkpoint record (a JSON object)")
        out.append((rec, name == PENDING))
    return out


def has_checkpoint(folder: Path) -> bool:
    """Whether the folder holds a checkpoint (its record, or data without one: which verify refuses)."""
    folder = Path(folder)
    return any((folder / n).exists() for n in (RECORD, PENDING, "checkpoint.npz")) or any(
        folder.glob("checkpoint-*.restart"))


def verify(folder: Path, *, engine: str, steps: int, every: int) -> dict | None:
    """The record of the checkpoint in ``folder`` once every check holds; None if the folder holds none.

    Checks: the record names ``engine``; its step is a whole number in (0, steps) on the schedule of ``every``;
    the data file has the recorded size and sha256; scene.toml and resume.json are the ones the run started
    with; thermo.csv and traj.dump hold at least the recorded bytes and those bytes have the recorded sha256.
    Reads only: nothing in the folder is changed.  ReadError names the first check that fails."""
    folder = Path(folder)
    if not has_checkpoint(folder):
        return None
    records = _candidates(folder)
    if not records:
        raise ReadError(f"{folder} holds checkpoint data without its record {RECORD}: the checkpoint cannot be "
                        "verified")
    problems = []
    for rec, pending in records:
        problem = _problem(folder, rec, engine, steps, every)
        if problem is None:
            return {**rec, "pending": pending}
        problems.append(problem)
    raise ReadError(f"the checkpoint in {folder} does not match its record: {problems[0]}")


def _problem(folder: Path, rec: dict, engine: str, steps: int, every: int) -> str | None:
    step, name = rec.get("step"), rec.get("file")
    if rec.get("engine") != engine:
        return f"it was written by the {rec.get('engine')!r} engine, and resume.json names {engine!r}"
    if not (isinstance(step, int) and not isinstance(step, bool)):
        return f"its step {step!r} is not a whole number"
    if not (0 < step < steps and step % every == 0):
        return f"its step {step} is not one of the checkpoint steps ({every}, {2 * every}, ... below {steps})"
    if not isinstance(name, str) or "/" in name or "\\" in name or name.startswith("."):
        return f"its data file {name!r} is not a file of the staging folder"
    data = folder / name
    if not data.is_file():
        return f"its data file {name} is missing"
    if data.stat().st_size != rec.get("file_bytes"):
        return f"{name} holds {data.stat().st_size} bytes, the record {rec.get('file_bytes')}"
    if sha256_prefix(data) != rec.get("file_sha256"):
        return f"{name} is not the file the checkpoint wrote (its sha256 differs)"
    inputs = rec.get("inputs")
    if not isinstance(inputs, dict) or set(inputs) != set(RUN_INPUTS):
        return "it does not record the run's scene.toml and resume.json"
    for fname in RUN_INPUTS:
        if not (folder / fname).is_file():
            return f"the staging folder's {fname} is missing"
        if sha256_prefix(folder / fname) != inputs[fname]:
            return f"the staging folder's {fname} was changed after the run started"
    outputs = rec.get("outputs")
    if not isinstance(outputs, dict) or set(outputs) != set(OUTPUTS):
        return "it does not record the outputs written up to it"
    for fname in OUTPUTS:
        want = outputs[fname]
        p = folder / fname
        if not isinstance(want, dict) or not isinstance(want.get("bytes"), int):
            return f"its entry for {fname} is malformed"
        if not p.is_file():
            return f"{fname} is missing"
        if p.stat().st_size < want["bytes"]:
            return f"{fname} holds {p.stat().st_size} bytes, fewer than the {want['bytes']} written by step {step}"
        if sha256_prefix(p, want["bytes"]) != want.get("sha256"):
            return f"the first {want['bytes']} bytes of {fname} are not those written up to step {step}"
    return None


def input_hashes(folder: Path) -> dict:
    """sha256 of the run's scene.toml and resume.json (for resume.json's own check of scene.toml)."""
    return {name: sha256_prefix(Path(folder) / name) for name in RUN_INPUTS if (Path(folder) / name).is_file()}
