"""Load the LAMMPS Python module from the PyPI wheel.

The wheel's shared library needs ``libmpi.so.12`` from the ``mpich`` wheel,
which is not on the loader path; it is located through the package metadata
and loaded with RTLD_GLOBAL before ``lammps`` is imported (setting
LD_LIBRARY_PATH inside a running process does not help).
"""

from __future__ import annotations

import ctypes
import shutil
import sys
from functools import lru_cache
from importlib import metadata
from pathlib import Path

from ...errors import EngineUnavailable


def _preload_mpich() -> None:
    try:
        files = metadata.files("mpich") or []
    except metadata.PackageNotFoundError:
        return  # a LAMMPS built against a system MPI may not need it
    for f in files:
        if f.name.startswith("libmpi.so.12"):
            path = Path(f.locate())
            if path.exists():
                ctypes.CDLL(str(path), ctypes.RTLD_GLOBAL)
                return


@lru_cache(maxsize=1)
def lammps_class():
    """The ``lammps.lammps`` class, or EngineUnavailable with one sentence saying why."""
    try:
        _preload_mpich()
        from lammps import lammps
    except (ImportError, OSError) as err:
        raise EngineUnavailable(
            f"LAMMPS could not be loaded ({err}); install it with: pip install 'lammps[mpi]'") from None
    return lammps


def lammps_version() -> str:
    """LAMMPS's own version date as an integer string (e.g. 20250722) and the wheel version."""
    cls = lammps_class()
    lmp = cls(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    try:
        v = str(lmp.version())
    finally:
        lmp.close()
    try:
        return f"{v} (wheel {metadata.version('lammps')})"
    except metadata.PackageNotFoundError:
        return v


def executable(name: str) -> str:
    """Path of ``lmp`` or ``mpiexec``: beside this Python first (the wheels put them there), then PATH."""
    cand = Path(sys.executable).parent / name
    if cand.exists():
        return str(cand)
    found = shutil.which(name)
    if not found:
        raise EngineUnavailable(f"the {name} executable was not found beside {sys.executable} or on PATH; "
                                "install LAMMPS with: pip install 'lammps[mpi]'")
    return found
