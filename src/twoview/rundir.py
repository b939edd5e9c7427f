"""The run directory: the one format every engine writes and every later layer reads.

Files: ``summary.json``, ``thermo.csv`` (``step,time,ke,pe,etotal``, totals over
all particles), ``traj.dump`` (see :mod:`twoview.trajio`), ``scene.toml``
(the resolved scene).  A run is assembled in a hidden staging folder beside
the target and moved into place only when complete, so an interrupted run
never leaves a half-written directory under the requested name.
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
import shutil
from importlib import metadata
from pathlib import Path

import numpy as np

from . import __version__
from .errors import InputError, ReadError
from .monitor import energy_scale, relative_energy_error

THERMO_COLUMNS = ("step", "time", "ke", "pe", "etotal")
RUN_FILES = ("summary.json", "thermo.csv", "traj.dump", "scene.toml")


def check_output_dir(path: str | Path) -> Path:
    """Refuse an output directory that already holds files; return it as a Path."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"output path {str(path)!r} exists and is not a directory")
    if path.is_dir() and any(path.iterdir()):
        what = "another run" if (path / "summary.json").exists() else "files"
        raise InputError(f"output directory {str(path)!r} already holds {what}; choose a new -o or remove it")
    return path


@contextlib.contextmanager
def staged(path: str | Path):
    """Yield a fresh staging folder; on success move it to ``path``, on failure remove it."""
    path = check_output_dir(path).resolve()
    path.parent.mkdir(parents=True, exist_ok=True)
    stage = path.parent / f".{path.name}.partial-{os.getpid()}"
    if stage.exists():
        shutil.rmtree(stage)
    stage.mkdir()
    try:
        yield stage
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    check_output_dir(path)
    if path.exists():
        path.rmdir()
    stage.rename(path)


def output_steps(steps: int, every: int) -> np.ndarray:
    """Steps at which an engine writes output: 0, every, 2 every, ..., and always the last step."""
    out = list(range(0, steps + 1, every))
    if out[-1] != steps:
        out.append(steps)
    return np.array(out)


def format_thermo_row(step: int, time: float, ke: float, pe: float) -> str:
    """One thermo.csv row exactly as the LAMMPS deck prints it (``%.17g``)."""
    return f"{int(step)},{time:.17g},{ke:.17g},{pe:.17g},{ke + pe:.17g}\n"


def read_thermo(run_dir: str | Path) -> dict[str, np.ndarray]:
    """Columns of thermo.csv as float64 arrays (``step`` as int64)."""
    path = Path(run_dir) / "thermo.csv"
    if not path.is_file():
        raise ReadError(f"{str(run_dir)!r} is not a run directory: it has no thermo.csv")
    with path.open() as fh:
        header = fh.readline().strip().split(",")
        if header[: len(THERMO_COLUMNS)] != list(THERMO_COLUMNS):
            raise ReadError(f"{path}: unexpected header {','.join(header)!r}")
        rows = [line.split(",") for line in fh if line.strip()]
    try:
        data = np.array(rows, dtype=float).reshape(-1, len(header))
    except ValueError as err:
        raise ReadError(f"{path}: malformed row ({err})") from None
    if len(data) > 1:  # a new LAMMPS run repeats the row of the step it starts from: keep the first
        keep = np.concatenate([[True], data[1:, 0] > np.maximum.accumulate(data[:-1, 0])])
        data = data[keep]
    cols = {name: data[:, k] for k, name in enumerate(header)}
    cols["step"] = cols["step"].astype(np.int64)
    return cols


def thermo_first_row(run_dir: str | Path) -> tuple[float, float, float]:
    """(E0, K0, Phi0) from the first data row of a thermo.csv being written."""
    with open(Path(run_dir) / "thermo.csv") as fh:
        fh.readline()
        row = fh.readline().split(",")
    try:
        _, _, ke, pe, et = (float(t) for t in row[:5])
    except ValueError:
        raise ReadError(f"{Path(run_dir) / 'thermo.csv'}: malformed first row {','.join(row)!r}") from None
    return et, ke, pe


def thermo_last_step(run_dir: str | Path) -> int:
    """The step of the last complete row of a thermo.csv being written (0 if none yet); for progress display."""
    try:
        with open(Path(run_dir) / "thermo.csv", "rb") as fh:
            fh.seek(0, 2)
            size = fh.tell()
            fh.seek(max(0, size - 400))
            lines = fh.read().decode(errors="replace").strip().splitlines()
        return int(lines[-1].split(",")[0]) if len(lines) > 1 else 0
    except (OSError, ValueError, IndexError):
        return 0


def read_summary(run_dir: str | Path) -> dict:
    path = Path(run_dir) / "summary.json"
    if not path.is_file():
        raise ReadError(f"{str(run_dir)!r} is not a run directory: it has no summary.json")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise ReadError(f"{path} is not valid JSON: {err}") from None


def energy_record(thermo: dict) -> dict:
    """initial, final, final_rel_error, max_abs_rel_error of the total energy.

    Errors are relative to max(|E0|, |K0| + |Phi0|) (twoview.monitor.energy_scale;
    equal to |E0| whenever K and Phi are both non-negative, as for the chain),
    the one denominator of every energy error twoview reports or watches.
    """
    e = thermo["etotal"]
    if len(e) == 0:
        return {"initial": None, "final": None, "final_rel_error": None, "max_abs_rel_error": None}
    scale = energy_scale(e[0], thermo["ke"][0], thermo["pe"][0])
    finite = np.isfinite(e)
    rel = relative_energy_error(e[finite], e[0], scale)
    return {
        "initial": float(e[0]),
        "final": float(e[-1]),
        "final_step": int(thermo["step"][-1]),
        "scale": float(scale),
        "final_rel_error": float(relative_energy_error(e[-1], e[0], scale)),
        "max_abs_rel_error": float(np.max(np.abs(rel))) if rel.size else None,
    }


def versions(lammps_version: str | None = None) -> dict:
    out = {"twoview": __version__, "numpy": np.__version__, "python": platform.python_version()}
    if lammps_version is None:
        try:
            lammps_version = "wheel " + metadata.version("lammps")
        except metadata.PackageNotFoundError:
            lammps_version = None
    out["lammps"] = lammps_version
    return out


def _plain(o):
    """JSON fallback for NumPy scalars and arrays."""
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"cannot write {type(o).__name__} to JSON")


def write_json(path: Path, data: dict) -> None:
    path.write_text(json.dumps(data, indent=2, allow_nan=True, default=_plain) + "\n")
