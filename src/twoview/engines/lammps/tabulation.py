"""Measure LAMMPS's pair forces against the exact formula on the configuration it actually holds.

For a table this is the tabulation error; for the lepton expression it should
be rounding only.  The exact forces come from the physics layer through the
reference engine's rate function, evaluated on LAMMPS's own positions.
"""

from __future__ import annotations

import ctypes
import dataclasses

import numpy as np

from ...scene.model import Box


class ExactForceError:
    """``measure(lmp, step)`` of :func:`run_inprocess`: :func:`pair_force_error` with one exact-force system.

    ``warm()`` builds that system and evaluates it once on the scene's initial positions, so that the imports
    and the compiled kernels' loading (~0.4 s) can be done beside the LAMMPS run, on a core it leaves idle."""

    def __init__(self, scene):
        self.scene, self.system = scene, None

    def warm(self) -> None:
        from ..reference.system import System  # the reference engine's imports only where its forces are needed
        from ..reference.terms import State

        if self.system is None:
            system = System(self.scene)
            x = np.asarray(self.scene.particles.positions, dtype=float)
            system.rates(State(x, np.zeros_like(x)))
            self.system = system

    def __call__(self, lmp, step: int) -> dict:
        d = self.scene.dimension
        periodic = tuple(bool(p) for p in lmp.extract_box()[5][:d])
        if periodic != tuple(self.scene.box.periodic):  # a lateral release opened an axis of LAMMPS's box
            box = Box(lo=self.scene.box.lo, hi=self.scene.box.hi, periodic=periodic)
            return pair_force_error(lmp, dataclasses.replace(self.scene, box=box), step)
        self.warm()
        return pair_force_error(lmp, self.scene, step, self.system)


def pair_force_error(lmp, scene, step: int, system=None) -> dict:
    """max |F_lammps - F_exact| / rms |F_exact| and the relative energy error at the current step.

    Works for any interactions the reference engine evaluates (pairs, bonds); ``system``: the reference
    engine's System of the scene, if one is at hand."""
    from ..reference.system import System  # the reference engine's imports only where its forces are needed
    from ..reference.terms import State

    n, d = scene.particles.n, scene.dimension
    x = np.array(lmp.gather_atoms("x", 1, 3), dtype=float).reshape(n, 3)[:, :d]
    f_lmp = np.array(lmp.gather_atoms("f", 1, 3), dtype=float).reshape(n, 3)[:, :d]
    pe_lmp = float(lmp.extract_compute("twv_pe", 0, 0))
    r = (system or System(scene)).rates(State(x, np.zeros_like(x)))
    f_ex, pe_ex = r.force, r.pe
    rms = float(np.sqrt(np.mean(np.sum(f_ex * f_ex, axis=1))))
    df = np.sqrt(np.sum((f_lmp - f_ex) ** 2, axis=1))
    return {
        "step": int(step),
        "force_max_abs_error": float(df.max()),
        "force_rms": rms,
        "force_max_rel_error": float(df.max() / rms) if rms > 0 else None,
        "force_rms_rel_error": float(np.sqrt(np.mean(df * df)) / rms) if rms > 0 else None,
        "energy_rel_error": float((pe_lmp - pe_ex) / abs(pe_ex)) if pe_ex else None,
    }


def set_positions(lmp, x3: np.ndarray) -> None:
    """Scatter positions (N, 3) in id order into LAMMPS (needs atom_modify map array)."""
    flat = np.ascontiguousarray(x3, dtype=float).ravel()
    lmp.scatter_atoms("x", 1, 3, (ctypes.c_double * flat.size)(*flat))
