"""Hoover's surface energy on LAMMPS through ``fix external``: LAMMPS integrates, NumPy adds the surface forces.

The pure-LAMMPS route writes kappa sum_i |grad_i rho_i|^2 as pair_style meam/spline beside eam/alloy
(twoview.physics.spam_eam), a three-body sum over every pair of neighbours.  In-process the same forces can
come from the pairwise form of twoview.physics.surface_tension (F_i = -2 kappa sum_j H(x_ij)(m G_i - m G_j)),
evaluated with NumPy in a ``fix external pf/callback`` at every force evaluation, with its energy handed to
LAMMPS (``fix_modify energy yes``) so that pe and etotal include it.  The callback sees the local atoms only,
so this route runs on one rank; it finds the pairs itself in LAMMPS's current box (periodic or not, so that
the release of change_box is seen), and adds no virial (twoview reads no pressure).

The two routes are the same energy: the spline route interpolates w'^2 on knots (5001), the callback
evaluates it exactly, so they agree to ~1e-10 of the force (measured in tests/test_spam_column_scene.py).
"""

from __future__ import annotations

import numpy as np

from ...neighbors import VerletList
from ...physics.surface_tension import surface_energy_and_forces
from .commands import num

FIX_ID = "twv_surface"


def external_commands(kappa: float) -> list[str]:
    """The deck lines of the fix external route (the callback itself is set in-process)."""
    return [f"fix {FIX_ID} all external pf/callback 1 1   # surface energy {num(kappa)} sum |grad rho|^2 "
            "(NumPy callback: twoview.engines.lammps.surface_external)",
            f"fix_modify {FIX_ID} energy yes"]


class SurfaceCallback:
    """The callback of fix external: surface forces and energy of the local atoms (one rank).

    The pairs come from a Verlet list (twoview.neighbors, skin 0.3 h) over the atoms in the order of their
    ids, rebuilt when LAMMPS's box changes its periodicity or its periodic lengths (the release)."""

    def __init__(self, lmp, h: float, mass: float, kappa: float):
        self.lmp, self.h, self.mass, self.kappa = lmp, float(h), float(mass), float(kappa)
        self.calls, self.list, self.box, self.failure = 0, None, None, None

    def __call__(self, caller, ntimestep, nlocal, tag, x, f):
        # an exception here would be printed by ctypes and ignored by LAMMPS, which would go on without the
        # surface forces: it is kept instead, the forces are made NaN (LAMMPS's watch stops the run), and the
        # engine reports the run as an error with this message
        try:
            self._forces(ntimestep, nlocal, tag, x, f)
        except Exception as err:  # noqa: BLE001 - every failure must reach the run's status
            if self.failure is None:
                self.failure = f"step {ntimestep}: {type(err).__name__}: {err}"
            f[:nlocal, :] = np.nan

    def _forces(self, ntimestep, nlocal, tag, x, f):
        self.calls += 1
        lo, hi, _, _, _, periodicity, _ = self.lmp.extract_box()
        per = tuple(bool(p) for p in periodicity[:2])
        box = (per, tuple(float(hi[a] - lo[a]) if per[a] else 0.0 for a in (0, 1)))
        if self.list is None or box != self.box:
            self.list, self.box = VerletList(lo[:2], hi[:2], per, self.h), box
        order = np.argsort(np.asarray(tag[:nlocal]).ravel(), kind="stable")
        xy = np.ascontiguousarray(np.asarray(x)[:nlocal, :2][order])
        i, j, d, r2 = self.list.within_cutoff(xy)
        energy, forces = surface_energy_and_forces(i, j, d, r2, np.full(nlocal, self.mass), self.h, self.kappa, 2)
        out = np.zeros((nlocal, 2))
        out[order] = forces
        f[:nlocal, :2] = out
        f[:nlocal, 2] = 0.0
        self.lmp.fix_external_set_energy_global(FIX_ID, energy)

    def install(self) -> None:
        self.lmp.set_fix_external_callback(FIX_ID, self, None)



class SurfaceInstaller:
    """``install(lmp)`` for run_inprocess: makes the callback of one run and keeps it, so that a failure inside
    it (``failure``) reaches the run's status."""

    def __init__(self, h: float, mass: float, kappa: float):
        self.h, self.mass, self.kappa = h, mass, kappa
        self.callback = None

    def __call__(self, lmp) -> None:
        self.callback = SurfaceCallback(lmp, self.h, self.mass, self.kappa)
        self.callback.install()

    @property
    def failure(self) -> str | None:
        return None if self.callback is None else self.callback.failure
