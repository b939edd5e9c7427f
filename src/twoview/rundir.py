"""The run directory: the one format every engine writes and every later layer reads.

Files: ``summary.json``, ``thermo.csv`` (``step,time,ke,pe,etotal``, totals over
all particles), ``traj.dump`` (see :mod:`twoview.trajio`), ``scene.toml``
(the resolved scene).  A run is assembled in a hidden staging folder beside
the target and moved into place only when complete, so an interrupted run
never leaves a half-written directory under the requested name.
"""

from __future__ import annotations

import contextlib
import datetime
import fcntl
import fnmatch
import hashlib
import json
import math
import os
import platform
import shutil
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import numpy as np

from . import __version__
from .errors import InputError, ReadError
from .monitor import energy_scale, relative_energy_error
from .trajio import frame_steps

THERMO_COLUMNS = ("step", "time", "ke", "pe", "etotal")
RUN_FILES = ("summary.json", "thermo.csv", "traj.dump", "scene.toml")


def check_output_dir(path: str | Path) -> Path:
    """Refuse an output directory that already holds files; return it as a Path."""
    if not str(path).strip():
        raise InputError("the output path is empty")
    path = Path(path)
    try:
        exists, is_dir = path.exists(), path.is_dir()
        full = is_dir and any(path.iterdir())
    except OSError as err:
        raise InputError(f"cannot use output path {str(path)[:80]!r}: {err.strerror or err}") from None
    if exists and not is_dir:
        raise InputError(f"output path {str(path)!r} exists and is not a directory")
    if full:
        what = "another run" if (path / "summary.json").exists() else "files"
        raise InputError(f"output directory {str(path)!r} already holds {what}; choose a new -o or remove it")
    if exists:  # an empty directory: the run is assembled beside it and takes its place
        problem = _empty_dir_problem(path)
        if problem:
            raise InputError(f"output directory {str(path)!r} {problem}")
    return path


def _empty_dir_problem(path: Path) -> str | None:
    """Why an existing empty output directory cannot be replaced by the run (None: it can).  A directory the
    user may not write is refused rather than replaced by a writable one (its mode is the user's decision); a
    mount point cannot be replaced (the run is assembled beside it, on the parent's file system)."""
    if not (path.stat().st_mode & 0o200) or not os.access(path, os.W_OK | os.X_OK):  # the mode, even for root
        return "is not writable: twoview does not replace it by a writable one; make it writable or choose another -o"
    try:
        if os.stat(path).st_dev != os.stat(path.resolve().parent).st_dev or os.path.ismount(path):
            return (f"is a mount point: a run is assembled beside its output and moved into place, which cannot "
                    f"replace a mount point; write into a new folder inside it (-o {str(path / 'run')!r})")
    except OSError as err:
        return f"cannot be inspected: {err.strerror or err}"
    return None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # a process of another user
        return True
    return True


def _pid_of(name: str) -> int | None:
    try:
        return int(name.rsplit("-", 1)[1])
    except (IndexError, ValueError):
        return None


def _take_lock(lock: Path, target: Path) -> int:
    """Hold ``lock`` for this process (an exclusive ``flock`` on it, which the kernel drops when the process
    dies, so a lock left by a SIGKILLed run never blocks), or refuse at once when another process holds it; the
    staging folders of dead runs to the same target are removed.  Returns the lock's open descriptor, held
    until the run is done (:func:`_release_lock`)."""
    for _ in range(10):
        fd = os.open(lock, os.O_CREAT | os.O_RDWR, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            try:
                holder = int(os.pread(fd, 32, 0).decode().strip() or 0)
            except (OSError, ValueError):
                holder = 0
            os.close(fd)
            who = f" (pid {holder})" if holder else ""
            raise InputError(f"another twoview run{who} is writing {str(target)!r}; wait for it or choose "
                             "another -o") from None
        try:  # the holder that just finished removed the file it locked: hold the one now at the path
            same = os.fstat(fd).st_ino == os.stat(lock).st_ino
        except FileNotFoundError:
            same = False
        if same:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            break
        os.close(fd)
    else:
        raise InputError(f"cannot take the lock {lock.name} beside {str(target)!r}: it keeps being replaced")
    for old in target.parent.glob(f".{target.name}.partial-*"):
        pid = _pid_of(old.name)
        if pid is not None and not _alive(pid) and not (old / "resume.json").is_file():
            shutil.rmtree(old, ignore_errors=True)
    return fd


def _release_lock(lock: Path, fd: int) -> None:
    """Remove the lock file, then let it go (a process that opened it meanwhile sees it gone and retries)."""
    lock.unlink(missing_ok=True)
    os.close(fd)


# what checkpointing leaves in the staging folder, removed when the run completes (glob patterns)
RESUME_FILES = ("checkpoint.npz", ".checkpoint.npz.tmp", "resume.json", "checkpoint-*.restart", "checkpoint.json",
                ".checkpoint.json.tmp")


def resumable_stages(path: str | Path) -> list[Path]:
    """Staging folders of runs to ``path`` that died or were stopped with a checkpoint to continue from."""
    path = Path(path).resolve()
    out = []
    for old in sorted(path.parent.glob(f".{path.name}.partial-*")):
        pid = _pid_of(old.name)
        if (old / "resume.json").is_file() and (pid is None or pid == os.getpid() or not _alive(pid)):
            out.append(old)
    return out


@contextlib.contextmanager
def staged(path: str | Path, resumable: bool = False, adopt: Path | None = None):
    """Yield a fresh staging folder; on success move it to ``path``, on failure remove it (unless adopted).

    A lock file ``.NAME.lock`` beside the target makes a second run to the same output refuse at once; staging
    folders ``.NAME.partial-PID`` of runs that died (SIGKILL) are removed when the next run takes the lock,
    unless they can be resumed (they hold resume.json): then a new run refuses and names ``twoview resume``.
    ``resumable``: on Ctrl-C or SIGTERM keep the staging folder (its checkpoint continues the run).
    ``adopt``: continue in that existing staging folder (``twoview resume``), renamed for this process; an
    adopted folder is never removed (a failed resume leaves the stopped run as it was continued so far).
    The output is checked again once the lock is held, so a run that waited for another to the same output
    refuses before it computes anything; a finished run that cannot be moved into place is removed, never
    left as a hidden copy."""
    path = check_output_dir(path).resolve()
    lock = path.parent / f".{path.name}.lock"
    stage = path.parent / f".{path.name}.partial-{os.getpid()}"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = _take_lock(lock, path)
    except OSError as err:
        raise InputError(f"cannot write {str(path)!r}: {err.strerror or err}") from None
    try:
        check_output_dir(path)  # again, holding the lock: a run that held it before may have just finished
        left = [d for d in resumable_stages(path) if d != adopt]
        if left:
            raise InputError(f"a stopped run to {str(path)!r} can be continued: `twoview resume {path}` "
                             f"(or remove {left[0].name} to start afresh)")
        try:
            if adopt is not None:
                if adopt != stage:
                    adopt.rename(stage)
            else:
                if stage.exists():
                    shutil.rmtree(stage)
                stage.mkdir()
        except OSError as err:
            raise InputError(f"cannot write {str(path)!r}: {err.strerror or err}") from None
        try:
            yield stage
        except KeyboardInterrupt:
            if adopt is None and not (resumable and (stage / "resume.json").is_file()):
                shutil.rmtree(stage, ignore_errors=True)
            raise
        except BaseException:
            if adopt is None:  # an adopted stage is a stopped run this process did not make: it stays
                shutil.rmtree(stage, ignore_errors=True)
            raise
        for pattern in RESUME_FILES:
            for p in stage.glob(pattern):
                p.unlink(missing_ok=True)
        try:
            _move_into_place(stage, path)
        except (OSError, InputError) as err:
            if adopt is None:  # this process made it: no hidden copy is left behind
                shutil.rmtree(stage, ignore_errors=True)
            why = err if isinstance(err, InputError) else f"cannot write {str(path)!r}: {err.strerror or err}"
            raise InputError(f"{why} (the finished run could not be moved into place"
                             + (f"; it stays in {stage.name})" if adopt is not None else ")")) from None
    finally:
        _release_lock(lock, fd)


def _move_into_place(stage: Path, path: Path) -> None:
    """Rename the finished stage to ``path``; an empty directory there gives way, its mode kept."""
    check_output_dir(path)
    mode = None
    if path.exists():
        mode = path.stat().st_mode & 0o7777
        path.rmdir()
    stage.rename(path)
    if mode is not None:
        os.chmod(path, mode)


def output_steps(steps: int, every: int) -> np.ndarray:
    """Steps at which an engine writes output: 0, every, 2 every, ..., and always the last step."""
    out = list(range(0, steps + 1, every))
    if out[-1] != steps:
        out.append(steps)
    return np.array(out)


def format_thermo_row(step: int, time: float, ke: float, pe: float) -> str:
    """One thermo.csv row exactly as the LAMMPS deck prints it (``%.17g``)."""
    return f"{int(step)},{time:.17g},{ke:.17g},{pe:.17g},{ke + pe:.17g}\n"


def read_thermo(run_dir: str | Path, whole_rows: bool = False) -> dict[str, np.ndarray]:
    """Columns of thermo.csv as float64 arrays (``step`` as int64).

    ``whole_rows``: leave out a last row without its newline (one being written when the run was killed);
    without it such a row is refused (every row ends with a newline, so the file was cut, maybe inside a number
    that would read as another).  A file that is not UTF-8 text, or a row of another length than the header,
    is a ReadError."""
    path = Path(run_dir) / "thermo.csv"
    if not path.is_file():
        raise ReadError(f"{str(run_dir)!r} is not a run directory: it has no thermo.csv")
    try:
        with path.open() as fh:
            header = fh.readline().strip().split(",")
            if header[: len(THERMO_COLUMNS)] != list(THERMO_COLUMNS):
                raise ReadError(f"{path}: unexpected header {','.join(header)[:80]!r}")
            lines = [line for line in fh if line.strip()]
    except UnicodeDecodeError:
        raise ReadError(f"{path} is not text (bytes that are not UTF-8): the file is damaged") from None
    if lines and not lines[-1].endswith("\n"):
        if not whole_rows:
            raise ReadError(f"{path}: the last row is cut off ({lines[-1].strip()[:40]!r} has no end of line): "
                            "the file is incomplete")
        lines.pop()
    rows = [line.split(",") for line in lines]
    short = next((k for k, r in enumerate(rows) if len(r) != len(header)), None)
    if short is not None:
        raise ReadError(f"{path}: row {short + 1} has {len(rows[short])} fields, not the header's {len(header)}")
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


def drop_repeated_thermo_rows(run_dir: str | Path) -> int:
    """Rewrite thermo.csv without the rows a new LAMMPS ``run`` repeats (fix print prints the step a run starts
    from, which the run before already printed); returns how many rows were dropped.  The file is replaced
    atomically, and only when it held repeats."""
    path = Path(run_dir) / "thermo.csv"
    lines = path.read_text().splitlines(keepends=True)
    keep, last, dropped = lines[:1], None, 0
    for line in lines[1:]:
        if line.startswith("# Fix print output"):  # the header fix print writes when it appends (a resumed run)
            dropped += 1
            continue
        try:
            step = int(line.split(",", 1)[0])
        except ValueError:
            keep.append(line)  # not ours to judge here: read_thermo reports a malformed row
            continue
        if last is not None and step <= last:
            dropped += 1
            continue
        last = step
        keep.append(line)
    if dropped:
        tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
        tmp.write_text("".join(keep))
        tmp.replace(path)
    return dropped


def output_problems(run_dir: str | Path, steps: int, thermo_every: int, dump_every: int,
                    lammps_log: bool = False) -> list[str]:
    """What is missing or inconsistent in a finished run's outputs; empty when thermo.csv holds exactly the
    rows of :func:`output_steps`, traj.dump exactly its frames (each complete) and, with ``lammps_log``,
    log.lammps ends with LAMMPS's closing "Total wall time" line."""
    run_dir = Path(run_dir)
    problems = []
    try:
        got = read_thermo(run_dir, whole_rows=True)["step"]
    except ReadError as err:
        problems.append(str(err))
    else:
        if not _tail(run_dir / "thermo.csv", 1).endswith("\n"):
            problems.append("the last row of thermo.csv is cut off")
        want = output_steps(steps, thermo_every)
        problems += _step_problems("thermo.csv", "rows", got, want, thermo_every,
                                   f"thermo.csv holds no rows; expected {want.size}, up to step {steps}")
    try:
        frames = frame_steps(run_dir / "traj.dump")
    except ReadError as err:
        problems.append(str(err))
    else:
        if frames.size and not _tail(run_dir / "traj.dump", 1).endswith("\n"):
            problems.append("the last line of traj.dump is cut off")
        frames = frames[np.concatenate([[True], frames[1:] > np.maximum.accumulate(frames[:-1])])] \
            if frames.size else frames
        want = output_steps(steps, dump_every)
        problems += _step_problems("traj.dump", "frames", frames, want, dump_every,
                                   f"traj.dump holds no frame; expected {want.size}")
    if lammps_log:
        log = run_dir / "log.lammps"
        if not log.is_file():
            problems.append("log.lammps is missing")
        elif "Total wall time" not in _tail(log):
            problems.append("log.lammps does not end with LAMMPS's 'Total wall time' line: LAMMPS did not finish")
    return problems


def _step_problems(name: str, what: str, got: np.ndarray, want: np.ndarray, every: int, empty: str) -> list[str]:
    """The one problem, if any, of the steps ``got`` of an output against the steps ``want`` it should hold."""
    if got.size == 0:
        return [empty]
    if got[-1] < want[-1]:
        return [f"{name} ends at step {int(got[-1])} of {int(want[-1])}"]
    if not np.array_equal(got, want):
        return [f"{name} holds {got.size} {what} at steps other than the {want.size} expected (every {every} and "
                f"the last): {_first_wrong_step(got, want)}"]
    return []


def _first_wrong_step(got: np.ndarray, want: np.ndarray) -> str:
    """Where the steps ``got`` first depart from ``want`` (the two differ), in words."""
    k = next((i for i in range(min(got.size, want.size)) if got[i] != want[i]), min(got.size, want.size))
    if k >= want.size:
        return f"step {int(got[k])} follows the last expected step {int(want[-1])}"
    if k >= got.size:
        return f"step {int(want[k])} is missing"
    return f"step {int(got[k])} where step {int(want[k])} was expected"


def _tail(path: Path, size: int = 4096) -> str:
    with open(path, "rb") as fh:
        fh.seek(0, 2)
        fh.seek(max(0, fh.tell() - size))
        return fh.read().decode(errors="replace")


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


def read_summary(run_dir: str | Path) -> dict:
    """summary.json as a dict, with ``dt`` (a positive finite number); ``n_particles`` and ``steps`` are
    checked where present (whole numbers), so that readers may use them as they are."""
    path = Path(run_dir) / "summary.json"
    if not path.is_file():
        raise ReadError(f"{str(run_dir)!r} is not a run directory: it has no summary.json")
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ReadError(f"{path} is not valid JSON: {err}") from None
    except OSError as err:
        raise ReadError(f"{path} cannot be read: {err.strerror or err}") from None
    if not isinstance(data, dict):
        raise ReadError(f"{path} is not a run summary (a JSON object)")
    if "dt" not in data:
        raise ReadError(f"{path} lacks dt: not the summary of a twoview run")
    if not (isinstance(data["dt"], (int, float)) and not isinstance(data["dt"], bool)
                             and math.isfinite(data["dt"]) and data["dt"] > 0):
        raise ReadError(f"{path}: dt = {data['dt']!r} is not a positive number")
    for key in ("n_particles", "steps"):
        if key in data and not (isinstance(data[key], int) and not isinstance(data[key], bool) and data[key] >= 0):
            raise ReadError(f"{path}: {key} = {data[key]!r} is not a whole number")
    return data


_VERIFIED: dict = {}  # (path, size, mtime_ns, recorded sha256) of files found equal to their record


def verify_recorded(run_dir: str | Path, names=("thermo.csv", "traj.dump")) -> None:
    """Refuse (ReadError) a run directory whose files ``names`` differ from what its summary.json records
    (``files``: bytes and sha256, written when the run finished): a file cut at a frame boundary, replaced or
    appended to reads as a valid but different run, so every reader of a run directory checks this first.
    A folder without summary.json or without a record of a file (a deck folder before ``twoview collect``, a
    run written by hand) is not refused here; the readers still refuse a malformed file."""
    run_dir = Path(run_dir)
    if not (run_dir / "summary.json").is_file():
        return
    files = read_summary(run_dir).get("files")
    if not isinstance(files, dict):
        return
    for name in names:
        if name not in files:
            continue
        rec, path = files[name], run_dir / name
        size, digest = (rec.get("bytes"), rec.get("sha256")) if isinstance(rec, dict) else (None, None)
        if isinstance(size, bool) or not isinstance(size, int) or not isinstance(digest, str):
            raise ReadError(f"{run_dir / 'summary.json'}: the record of {name} is not {{bytes, sha256}}")
        hint = f"the run directory was changed after the run (`twoview check {run_dir}` lists what differs)"
        if not path.is_file():
            raise ReadError(f"{path} is missing though summary.json records it: {hint}")
        st = path.stat()
        if st.st_size != size:
            raise ReadError(f"{path} has {st.st_size} bytes, not the {size} summary.json records: {hint}")
        key = (str(path.resolve()), st.st_size, st.st_mtime_ns, digest)
        if key in _VERIFIED:
            continue
        if sha256_of(path) != digest:
            raise ReadError(f"{path} differs from the file summary.json records (sha256): {hint}")
        _VERIFIED[key] = True


def require_keys(summary: dict, keys, run_dir) -> dict:
    """``summary`` itself, or ReadError naming the keys of a run summary it lacks."""
    missing = [k for k in keys if k not in summary]
    if missing:
        raise ReadError(f"{Path(run_dir) / 'summary.json'} lacks {', '.join(missing)}: not the summary of a "
                        "complete twoview run")
    return summary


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


def _git_commit() -> str | None:
    """The commit of the source tree twoview runs from, when it is a git checkout (else None)."""
    src = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "-C", str(src), "rev-parse", "HEAD"], capture_output=True, text=True,
                             timeout=5, stdin=subprocess.DEVNULL)
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    dirty = subprocess.run(["git", "-C", str(src), "status", "--porcelain", "--untracked-files=no"],
                           capture_output=True, text=True, timeout=5, stdin=subprocess.DEVNULL)
    return out.stdout.strip() + ("-modified" if dirty.returncode == 0 and dirty.stdout.strip() else "")


def sha256_of(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def provenance(inputs: dict | None = None) -> dict:
    """Where and how a run was made: UTC time, command line, host, twoview's version and git commit, and the
    sha256 of each input (name -> path)."""
    return {"utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "command": [str(a) for a in sys.argv], "host": platform.node(), "twoview": __version__,
            "git_commit": _git_commit(),
            "inputs": {name: sha256_of(Path(p)) for name, p in (inputs or {}).items() if Path(p).is_file()}}


def file_hashes(folder: Path, skip=("summary.json",)) -> dict:
    """{relative path: {sha256, bytes}} of every file under ``folder`` but those matching a ``skip`` pattern."""
    out = {}
    for p in sorted(Path(folder).rglob("*")):
        rel = str(p.relative_to(folder))
        if p.is_file() and not any(fnmatch.fnmatch(rel, pat) for pat in skip):
            out[rel] = {"sha256": sha256_of(p), "bytes": p.stat().st_size}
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
