"""What the process can hold: memory estimates checked before anything large is allocated.

The limit is the least of what the machine has free (MemAvailable of /proc/meminfo), what the process's soft
rlimits leave (RLIMIT_AS less the address space in use, RLIMIT_DATA less the data segment in use; see
getrlimit(2)), and what its memory cgroup leaves (cgroup v2: memory.max less memory.current; v1:
memory.limit_in_bytes less memory.usage_in_bytes; at its own level and every level above, see the kernel's
admin-guide/cgroup-v2 and cgroup-v1/memory).  The paths are parameters so that tests can give fake ones.
"""

from __future__ import annotations

import math
import os
import resource
from pathlib import Path

from .errors import InputError

# Bytes a particle costs at most on either engine with up to NEIGHBOURS_COVERED neighbours in range: state, rates,
# the Verlet list (i, j, displacement, r^2), the pair sums and the output buffers.  Measured (peak RSS of reference
# runs at n = 4096 and 16384, the slope): 1.2 kB a particle with 113 neighbours (free expansion, sph-gas).
BYTES_PER_PARTICLE = 4096
NEIGHBOURS_COVERED = 120
# Each further neighbour in range: its pair entries (indices, displacement, r^2, kernel values); measured 33 bytes
# (sph-gas with h = 12.6: 499 neighbours, 16.7 kB a particle), twice that for LAMMPS's full list beside it.
BYTES_PER_NEIGHBOUR = 64
# v1 writes "no limit" as the largest page-aligned signed 64-bit number; anything this large is no limit
NO_LIMIT = 2**60


def estimated_bytes(particles: float, neighbours: float = NEIGHBOURS_COVERED) -> float:
    """Bytes a run of ``particles`` particles with ``neighbours`` neighbours each in range needs at most (a float:
    inf when the count itself overflows)."""
    extra = max(0.0, float(neighbours) - NEIGHBOURS_COVERED) * BYTES_PER_NEIGHBOUR
    return float(particles) * (BYTES_PER_PARTICLE + extra)


def _meminfo_available(meminfo: Path) -> int | None:
    try:
        for line in Path(meminfo).read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _status_bytes(status: Path, field: str) -> int:
    """A ``Vm...`` field of /proc/self/status in bytes (0 where unreadable)."""
    try:
        for line in Path(status).read_text().splitlines():
            if line.startswith(field + ":"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return 0


def _read_int(path: Path) -> int | None:
    """An integer file of a cgroup; None where absent, unreadable or "max" (no limit)."""
    try:
        text = Path(path).read_text().strip()
    except OSError:
        return None
    if text == "max":
        return None
    try:
        return int(text)
    except ValueError:
        return None


def _cgroup_dirs(root: Path, rel: str) -> list[Path]:
    """The folders of cgroup ``rel`` under the mount ``root``, from its own up to the mount's root (a cgroup
    namespace may mount its own cgroup as the root, so the mount's root itself counts too)."""
    parts = [p for p in rel.strip().split("/") if p and p != ".."]
    return [root.joinpath(*parts[:k]) for k in range(len(parts), -1, -1)]


def cgroup_headroom(proc_cgroup: Path = Path("/proc/self/cgroup"), root: Path = Path("/sys/fs/cgroup")) -> \
        tuple[int, str] | None:
    """(bytes the process's memory cgroup can still give, which file says so), or None without a limit."""
    try:
        lines = Path(proc_cgroup).read_text().splitlines()
    except OSError:
        return None
    best = None
    for line in lines:
        hier, _, rest = line.partition(":")
        controllers, _, rel = rest.partition(":")
        if hier == "0" and controllers == "":  # v2: 0::/path
            where, limit_name, usage_name = root, "memory.max", "memory.current"
        elif "memory" in controllers.split(","):  # v1: N:memory:/path
            where, limit_name, usage_name = root / "memory", "memory.limit_in_bytes", "memory.usage_in_bytes"
        else:
            continue
        for folder in _cgroup_dirs(where, rel):
            limit = _read_int(folder / limit_name)
            if limit is None or limit >= NO_LIMIT:
                continue
            usage = _read_int(folder / usage_name) or 0
            left = max(0, limit - usage)
            if best is None or left < best[0]:
                best = (left, f"the memory cgroup's {folder / limit_name}")
    return best


def rlimit_headroom(status: Path = Path("/proc/self/status")) -> tuple[int, str] | None:
    """(bytes the soft RLIMIT_AS / RLIMIT_DATA leave above what is in use, which limit), or None without one."""
    best = None
    for name, field in (("RLIMIT_AS", "VmSize"), ("RLIMIT_DATA", "VmData")):
        soft, _ = resource.getrlimit(getattr(resource, name))
        if soft == resource.RLIM_INFINITY or soft < 0:
            continue
        left = max(0, soft - _status_bytes(status, field))
        if best is None or left < best[0]:
            best = (left, f"the soft {name} limit")
    return best


def memory_limit(meminfo: Path = Path("/proc/meminfo"), status: Path = Path("/proc/self/status"),
                 proc_cgroup: Path = Path("/proc/self/cgroup"), cgroup_root: Path = Path("/sys/fs/cgroup")) -> \
        tuple[int, str]:
    """(bytes this process can still allocate, what sets the limit): the least of MemAvailable, the rlimits'
    headroom and the cgroup's headroom."""
    have = _meminfo_available(meminfo)
    out = (have, "the machine's available memory") if have is not None else None
    if out is None:
        try:
            out = (os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"), "the machine's physical memory")
        except (OSError, ValueError, AttributeError):
            out = (2**40, "an assumed 1 TiB")
    for other in (rlimit_headroom(status), cgroup_headroom(proc_cgroup, cgroup_root)):
        if other is not None and other[0] < out[0]:
            out = other
    return out


def available_memory() -> int:
    """Bytes this process can still allocate (:func:`memory_limit`)."""
    return memory_limit()[0]


def check_memory(what: str, needed: float, limit: tuple[int, str] | None = None) -> None:
    """Refuse (InputError naming ``what``) when ``needed`` bytes (inf or nan: too many to count) exceed what the
    process can still allocate (``limit``, default :func:`memory_limit`)."""
    have, source = limit or memory_limit()
    if not math.isfinite(needed) or needed > have:
        size = f"about {needed / 2**30:.3g} GiB of memory" if math.isfinite(needed) else "more memory than a " \
            "number can count"
        raise InputError(f"{what} needs {size}; this process can have {have / 2**30:.3g} GiB ({source})")
