"""Trajectories in LAMMPS ``dump custom`` text format, ``id type x y z vx vy vz``.

Both engines write this format with full double precision (``%.17g``, as
LAMMPS writes it under ``dump_modify format float %.17g``) and frames sorted
by id.  Further per-particle columns (``rho e`` of smooth particles, ``ep sxx
syy szz sxy seq`` of solids) are labelled with LAMMPS's prefix of a per-atom
floating-point property, ``d_rho d_e`` ...: ASE's dump reader keeps only
prefixed columns (``c_ v_ f_ d_ i_``), OVITO keeps any name as a user
property.  The float64 reader strips the prefix, so that ``Frame.columns`` says
``rho``, and reads dumps written with the bare names as well.  Two readers:

* :func:`iter_frames` - a float64 streaming text reader, one frame in memory at
  a time; used wherever precision matters (comparisons).
* :func:`open_universe` - MDAnalysis (``format="LAMMPSDUMP"``) for analysis.
  MDAnalysis returns float32 positions (error ~4e-6 at |x| ~ 64) shifted so
  the box starts at 0; extra columns stay float64.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Iterator

import numpy as np

from .errors import InputError, ReadError

COLUMNS = ("id", "type", "x", "y", "z", "vx", "vy", "vz")
VECTOR_COLUMNS = ("x", "y", "z", "vx", "vy", "vz")
EXTRA_PREFIX = "d_"  # LAMMPS's label of a per-atom floating-point property (fix property/atom d_name)


def column_label(name: str) -> str:
    """The dump label of a further per-particle column: ``rho`` -> ``d_rho``."""
    return EXTRA_PREFIX + name


def column_name(label: str) -> str:
    """The name a dump label stands for in ``Frame.columns``: ``d_rho`` -> ``rho``; a bare name stays."""
    return label[len(EXTRA_PREFIX):] if label.startswith(EXTRA_PREFIX) else label


@dataclass
class Frame:
    """One snapshot: ``step``; ``lo``/``hi`` (3,); ``ids``, ``types`` (N,); ``columns`` name -> (N,) float64, sorted by id."""

    step: int
    periodic: tuple
    lo: np.ndarray
    hi: np.ndarray
    ids: np.ndarray
    types: np.ndarray
    columns: dict

    @property
    def x(self) -> np.ndarray:
        return np.stack([self.columns["x"], self.columns["y"], self.columns["z"]], axis=1)

    @property
    def v(self) -> np.ndarray:
        return np.stack([self.columns["vx"], self.columns["vy"], self.columns["vz"]], axis=1)

    def __repr__(self) -> str:
        """Short (a notebook cell shows it): step, particles, box and column names; the arrays are attributes."""
        box = " x ".join(f"[{float(a):.6g}, {float(b):.6g}]{'' if p else ' open'}"
                         for a, b, p in zip(self.lo, self.hi, self.periodic))
        return f"Frame(step {self.step}: {len(self.ids)} particles, box {box}; columns {' '.join(self.columns)})"


def _pad3(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a, float)
    if a.ndim == 1:
        a = a[:, None]
    return np.hstack([a, np.zeros((a.shape[0], 3 - a.shape[1]))]) if a.shape[1] < 3 else a


# LAMMPS widens a shrink-wrapped box by this fraction of the box's length at creation on each side (SMALL in
# src/domain.cpp, applied in Domain::set_initial_box and Domain::reset_box)
SHRINK_MARGIN = 1.0e-4


def shrink_wrapped(lo, hi, periodic, x3: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The box a dump states: ``lo``/``hi`` (3,) on periodic axes; on open axes the extent of the (N, 3)
    positions ``x3`` widened by :data:`SHRINK_MARGIN` times ``hi - lo``, as LAMMPS's ``boundary s`` sets it
    (``ss`` in the dump header).  The finite positions count (a blown-up run's last frame may hold others);
    an axis with none keeps ``lo``/``hi``."""
    lo, hi = np.array(lo, float), np.array(hi, float)
    out_lo, out_hi = lo.copy(), hi.copy()
    for k in range(3):
        if periodic[k]:
            continue
        col = x3[:, k][np.isfinite(x3[:, k])]
        if col.size:
            margin = SHRINK_MARGIN * (hi[k] - lo[k])
            out_lo[k], out_hi[k] = col.min() - margin, col.max() + margin
    return out_lo, out_hi


def write_frame(fh: IO[str], step: int, lo, hi, periodic, ids, types, x, v, extra: dict | None = None,
                shrink_open: bool = False) -> None:
    """Append one frame.  ``x`` and ``v`` are (N, d) with d <= 3 (missing axes written as 0);
    ``extra``: further per-particle columns by name (e.g. rho, e of smooth particles), written as d_rho, d_e.

    ``shrink_open`` (what the engines write): ``lo``/``hi`` is the scene's box, and an open (non-periodic) axis
    is written shrink-wrapped around the atoms (:func:`shrink_wrapped`, flags ``ss``) as the LAMMPS decks'
    ``boundary s`` writes it, so that the stated box holds every atom and readers that shift positions by the
    box's lo (MDAnalysis) agree between engines.  Without it the box is written as given, ``ff`` on open axes."""
    x3, v3 = _pad3(x), _pad3(v)
    if shrink_open:
        lo, hi = shrink_wrapped(lo, hi, periodic, x3)
    flags = " ".join("pp" if p else ("ss" if shrink_open else "ff") for p in periodic)
    extra = extra or {}
    head = [f"ITEM: TIMESTEP\n{int(step)}\nITEM: NUMBER OF ATOMS\n{len(ids)}\nITEM: BOX BOUNDS {flags}\n"]
    head += [f"{float(lo[k]):.16e} {float(hi[k]):.16e}\n" for k in range(3)]
    head.append("ITEM: ATOMS " + " ".join([*COLUMNS, *map(column_label, extra)]) + "\n")
    fh.write("".join(head))
    rows = np.column_stack([x3, v3, *[np.asarray(a, float) for a in extra.values()]])
    fmt = "%d %d " + " ".join(["%.17g"] * (6 + len(extra)))
    body = "\n".join(fmt % (int(i), int(t), *r) for i, t, r in zip(ids, types, rows.tolist()))
    fh.write(body + "\n")


def _header(fh, path: Path):
    """The next frame's (step, n, box flags, bounds (3, 2), column names), or None at the end of the file."""
    try:
        line = fh.readline()
    except UnicodeDecodeError:
        raise _not_text(path) from None
    if not line:
        return None
    if not line.startswith("ITEM: TIMESTEP"):
        raise ReadError(f"{path}: expected 'ITEM: TIMESTEP', got {line.strip()[:40]!r}")
    try:
        step = int(fh.readline())
        if not fh.readline().startswith("ITEM: NUMBER OF ATOMS"):
            raise ValueError("no NUMBER OF ATOMS line")
        n = int(fh.readline())
        flags = fh.readline().split()[3:6]
        bounds = np.array([[float(t) for t in fh.readline().split()[:2]] for _ in range(3)])
        names = fh.readline().split()[2:]
    except UnicodeDecodeError:
        raise _not_text(path) from None
    except (ValueError, IndexError) as err:
        raise ReadError(f"{path}: malformed frame header ({err})") from None
    return step, n, flags, bounds, names


def _open(path: str | Path) -> Path:
    path = Path(path)
    if not path.is_file():
        raise ReadError(f"trajectory {str(path)!r} does not exist")
    return path


def _not_text(path: Path) -> ReadError:
    return ReadError(f"{path} is not a text dump (bytes that are not UTF-8 text): the file is damaged or not a "
                     "LAMMPS dump")


def check_whole_lines(path: str | Path) -> None:
    """ReadError unless the dump is empty or ends with a complete line: every line a dump writer writes ends
    with a newline, so a last line without one is a file cut inside a number (which would read as another
    number)."""
    path = _open(path)
    with path.open("rb") as fh:
        fh.seek(0, 2)
        if fh.tell() == 0:
            return
        fh.seek(-1, 2)
        if fh.read(1) != b"\n":
            raise ReadError(f"{path} ends inside a line: its last frame is cut off")


def iter_frames(path: str | Path, start: int = 0) -> Iterator[Frame]:
    """Stream frames of a dump file in float64, sorted by id (memory: one frame), from byte offset ``start``.

    A frame repeated at the start of a new LAMMPS ``run`` (same or earlier step) is skipped.  Column labels
    ``d_rho`` ... are named ``rho`` ... (:func:`column_name`)."""
    path = _open(path)
    check_whole_lines(path)
    last_step = None
    with path.open() as fh:
        fh.seek(start)
        while (head := _header(fh, path)) is not None:
            step, n, flags, bounds, names = head
            try:
                data = np.loadtxt(fh, max_rows=n, ndmin=2) if n else np.zeros((0, len(names)))
            except UnicodeDecodeError:  # before ValueError, its base class
                raise _not_text(path) from None
            except ValueError as err:
                raise ReadError(f"{path}: malformed frame ({err})") from None
            if data.shape != (n, len(names)) or "id" not in names:
                raise ReadError(f"{path}: frame at step {step} is truncated or lacks an id column")
            order = np.argsort(data[:, names.index("id")], kind="stable")
            data = data[order]
            cols = {column_name(nm): data[:, k] for k, nm in enumerate(names)}
            periodic = tuple(f == "pp" for f in flags) if len(flags) == 3 else (False, False, False)
            if last_step is not None and step <= last_step:
                continue
            last_step = step
            yield Frame(step, periodic, bounds[:, 0], bounds[:, 1], cols.pop("id").astype(np.int64),
                        cols.pop("type", np.ones(n)).astype(np.int64), cols)


def frame_steps(path: str | Path) -> np.ndarray:
    """The TIMESTEP of every frame in the file (int64 array, repeats included, as MDAnalysis counts frames),
    read from the frame headers without parsing the atom rows."""
    path = _open(path)
    steps = []
    with path.open() as fh:
        while (head := _header(fh, path)) is not None:
            steps.append(head[0])
            for _ in range(head[1]):
                try:
                    if not fh.readline():
                        raise ReadError(f"{path}: frame at step {head[0]} is truncated")
                except UnicodeDecodeError:
                    raise _not_text(path) from None
    return np.asarray(steps, dtype=np.int64)


def last_frame(path: str | Path) -> Frame:
    """The last frame :func:`iter_frames` yields (the first to reach the largest step), parsing only that one:
    the other frames' headers are read and their rows skipped."""
    path = _open(path)
    starts, steps = [], []
    with path.open("rb") as fh:
        while True:
            at = fh.tell()
            line = fh.readline()
            if not line:
                break
            if not line.startswith(b"ITEM: TIMESTEP"):
                raise ReadError(f"{path}: expected 'ITEM: TIMESTEP', got {line.decode(errors='replace').strip()[:40]!r}")
            try:
                step = int(fh.readline())
                fh.readline()
                n = int(fh.readline())
            except ValueError as err:
                raise ReadError(f"{path}: malformed frame header ({err})") from None
            for _ in range(5 + n):  # box flags, three bounds, the ATOMS line, the rows (each ends its line)
                if not fh.readline().endswith(b"\n"):
                    raise ReadError(f"{path}: frame at step {step} is truncated")
            starts.append(at)
            steps.append(step)
    if not steps:
        raise ReadError(f"trajectory {str(path)!r} holds no frame")
    frame = next(iter_frames(path, starts[steps.index(max(steps))]), None)
    if frame is None:
        raise ReadError(f"trajectory {str(path)!r} holds no frame")
    return frame


def open_universe(path: str | Path, dt: float, additional_columns=None, masses_by_type: dict | None = None):
    """An MDAnalysis Universe over the dump (positions float32, shifted to a box starting at 0).

    ``additional_columns``: True for every column past ``id type x y z vx vy vz`` (as MDAnalysis takes it), or a
    name such as ``rho`` or a list of names; each name is asked for by the label the file's first frame gives it
    (``d_rho``, or ``rho`` in older dumps), and ``ts.data`` holds it under that label.  ``masses_by_type``
    (summary.json's ``{"1": 1.0, "2": 0.25}``): the atoms' masses, in place of MDAnalysis's guess from the type
    name (1.0 for a numeric type)."""
    import MDAnalysis as mda

    kw = {}
    if additional_columns is True:
        kw["additional_columns"] = True
    elif additional_columns:
        names = [additional_columns] if isinstance(additional_columns, str) else additional_columns
        if not isinstance(names, (list, tuple)) or not all(isinstance(n, str) for n in names):
            raise InputError(f"additional_columns must be True, a column name or a list of names, got "
                             f"{additional_columns!r}")
        with _open(path).open() as fh:
            head = _header(fh, Path(path))
        labels = head[4] if head else []
        kw["additional_columns"] = [column_label(n) if column_label(n) in labels else n for n in names]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            u = mda.Universe(str(path), format="LAMMPSDUMP", dt=dt, **kw)
        except Exception as err:  # MDAnalysis raises several kinds
            raise ReadError(f"MDAnalysis could not read {str(path)!r}: {err}") from None
    if masses_by_type is not None:
        masses = _masses_of_types(masses_by_type, u.atoms.types, path)
        if hasattr(u.atoms, "masses"):
            u.atoms.masses = masses
        else:
            u.add_TopologyAttr("masses", masses)
    return u


def _masses_of_types(masses_by_type, types, path) -> np.ndarray:
    """The mass of each atom from ``{type: mass}``; ReadError unless every type has a finite positive mass."""
    where = f"the masses_by_type recorded for {str(path)!r}"
    if not isinstance(masses_by_type, dict):
        raise ReadError(f"{where} is not a table of type -> mass: {masses_by_type!r}")
    out = np.empty(len(types))
    for t in np.unique(types):
        m = masses_by_type.get(str(t))
        if isinstance(m, bool) or not isinstance(m, (int, float)) or not math.isfinite(m) or m <= 0:
            raise ReadError(f"{where} gives type {t} no positive mass ({m!r}); it covers types "
                            f"{', '.join(map(str, masses_by_type)) or 'none'}")
        out[np.asarray(types) == t] = float(m)
    return out
