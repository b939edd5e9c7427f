"""What the machine can hold: memory estimates checked before anything large is allocated."""

from __future__ import annotations

import os

from .errors import InputError

# Bytes a particle costs at most on either engine: state, rates, the Verlet list (~30 neighbours of
# i, j, displacement, r^2), the pair sums and the output buffers; measured peaks are below 2 kB.
BYTES_PER_PARTICLE = 4096


def available_memory() -> int:
    """Bytes the system can give now (MemAvailable of /proc/meminfo; else the physical memory)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (OSError, ValueError, AttributeError):
        return 2**40


def check_memory(what: str, needed: float) -> None:
    """Refuse (InputError naming ``what``) when ``needed`` bytes exceed what the machine has available."""
    have = available_memory()
    if needed > have:
        raise InputError(f"{what} needs about {needed / 2**30:.3g} GiB of memory; this machine has "
                         f"{have / 2**30:.3g} GiB available")
