"""``deck.json``: what ``twoview deck`` wrote, so that ``twoview collect`` believes only the files it wrote.

::

    {"format": "twoview deck", "twoview": "0.1.0",
     "files": {"scene.toml": {"sha256": "...", "bytes": 1234}, "in.lmp": {...}, "data.lmp": {...}, ...}}

``files`` lists the scene and every file LAMMPS reads (in.lmp, data.lmp, potential and bond tables); the batch
script is left out (a user may change a partition or a time limit; it does not change what LAMMPS computes).
"""

from __future__ import annotations

import json
from pathlib import Path

from ... import __version__
from ...errors import InputError
from ...rundir import sha256_of, write_json
from ...scene.params import typed_value

MANIFEST = "deck.json"
FORMAT = "twoview deck"


def write_manifest(folder: Path, names) -> None:
    """Write ``folder/deck.json`` with the sha256 and size of each of ``names`` (files in ``folder``)."""
    folder = Path(folder)
    files = {n: {"sha256": sha256_of(folder / n), "bytes": (folder / n).stat().st_size} for n in sorted(names)}
    write_json(folder / MANIFEST, {"format": FORMAT, "twoview": __version__, "files": files})


def _record(folder: Path) -> dict:
    path = folder / MANIFEST
    if not path.is_file():
        raise InputError(f"{str(folder)!r} has no {MANIFEST}: its scene and deck files cannot be verified (a deck "
                         "written by a twoview older than its manifest); write the deck again with `twoview deck`")
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise InputError(f"{path} cannot be read as a deck manifest: {err}") from None
    files = data.get("files") if isinstance(data, dict) else None
    if not isinstance(data, dict) or data.get("format") != FORMAT or not isinstance(files, dict) or not files:
        raise InputError(f"{path} is not a twoview deck manifest (format {FORMAT!r} with its files)")
    for name, rec in files.items():
        if not (isinstance(rec, dict) and isinstance(rec.get("sha256"), str)):
            raise InputError(f"{path}: the record of {name!r} is not {{sha256: text, bytes: integer}}")
        typed_value(f"{path}: bytes of {name!r}", rec.get("bytes"), int)  # the one typing rule of file numbers
        if not _inside(folder, name):
            raise InputError(f"{path} lists {name!r}, which is not a file of the deck folder")
    return data


def _inside(folder: Path, name: str) -> bool:
    """Whether ``name`` is a plain relative path that stays in ``folder`` (no .., no absolute path, no link out)."""
    p = Path(name)
    if p.is_absolute() or ".." in p.parts or not p.parts:
        return False
    try:
        (folder / p).resolve().relative_to(folder.resolve())
    except ValueError:
        return False
    return True


def verify_manifest(folder: Path, needed=("scene.toml", "in.lmp", "data.lmp")) -> dict:
    """The manifest of the deck in ``folder``, or InputError naming the first file that differs from it, is
    missing, or (of ``needed``) is not listed."""
    folder = Path(folder)
    data = _record(folder)
    files = data["files"]
    for name in needed:
        if name not in files:
            raise InputError(f"{folder / MANIFEST} does not list {name}: not the manifest of this deck")
    for name, rec in files.items():
        p = folder / name
        if not p.is_file() or p.is_symlink():
            raise InputError(f"{p} is missing from the deck that {MANIFEST} records")
        if p.stat().st_size != rec["bytes"] or sha256_of(p) != rec["sha256"]:
            raise InputError(f"{p} differs from the file `twoview deck` wrote (sha256 in {MANIFEST}): the run would "
                             "be described by another scene or deck than LAMMPS ran; write a new deck and run it")
    return data
