"""LAMMPS ``pair_style table`` files written from the physics layer.

File layout: a keyword line, ``N n R rlo rhi`` (or ``RSQ``), a blank line,
then ``i r E F`` with F = -dphi/dr.  LAMMPS re-splines the file onto its own
``pair_style table ... N`` points (uniform in r^2) and stops with "Pair distance
< table inner cutoff" if two particles come closer than rlo, so rlo must be
tiny for potentials that let particles pass through one another (Lucy's).
rhi is written with repr so that the pair_coeff cutoff can equal it.
"""

from __future__ import annotations

import numpy as np


def table_radii(points: int, rlo: float, rhi: float, spacing: str) -> np.ndarray:
    if spacing == "rsq":
        return np.sqrt(np.linspace(rlo * rlo, rhi * rhi, points))
    return np.linspace(rlo, rhi, points)


def table_text(potential, keyword: str, points: int, rlo: float, spacing: str, title: str) -> str:
    """The table file for ``potential`` (physics.potentials), from rlo to its cutoff."""
    rhi = float(potential.cutoff)
    r = table_radii(points, rlo, rhi, spacing)
    r[-1] = rhi  # exactly the cutoff, whatever the rounding of sqrt
    e, f = potential.energy(r), potential.force(r)
    head = [f"# {title}", keyword, f"N {points} {'RSQ' if spacing == 'rsq' else 'R'} {float(rlo)!r} {rhi!r}", ""]
    body = [f"{k + 1} {float(r[k])!r} {float(e[k])!r} {float(f[k])!r}" for k in range(points)]
    return "\n".join(head + body) + "\n"


def bond_table_text(spring, keyword: str, points: int, title: str) -> str:
    """A ``bond_style table`` file: ``N n EQ r0``, then ``i r E F`` equally spaced over spring.table_range()."""
    lo, hi = spring.table_range()
    r = np.linspace(lo, hi, points)
    e, f = spring.energy(r), spring.force(r)
    head = [f"# {title}", keyword, f"N {points} EQ {float(spring.r0)!r}", ""]
    body = [f"{k + 1} {float(r[k])!r} {float(e[k])!r} {float(f[k])!r}" for k in range(points)]
    return "\n".join(head + body) + "\n"
