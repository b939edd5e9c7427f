"""What every LAMMPS deck of twoview shares: the Deck object, number formatting, the embedded state, the outputs.

Pure text, no LAMMPS needed.  ``thermo.csv`` is written by ``fix print`` at
full precision (``step,time,ke,pe,etotal`` as totals) and ``traj.dump`` by
``dump custom`` sorted by id with ``%.17g``: the run-directory format both
engines share.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...space import fold

DUMP_COLUMNS = "id type x y z vx vy vz"


def num(x) -> str:
    """A float as LAMMPS should read it: full precision, never ``np.float64(...)``."""
    return repr(float(x))


@dataclass
class Deck:
    """``setup`` commands, then ``run steps``, then ``after`` commands; ``data`` is data.lmp."""

    setup: list[str]
    steps: int
    data: str
    dt: float
    thermo_every: int
    dump_every: int
    files: dict = field(default_factory=dict)
    lepton: bool = False  # a pair potential is evaluated by pair_style lepton
    dump_columns: str = DUMP_COLUMNS
    dump_names: str = ""  # dump_modify colname pairs for computed columns
    single_run: bool = False  # must run as one `run N` (fix sph resets its velocity estimate at each run)
    pe_offset: float = 0.0  # added to LAMMPS's pe in thermo.csv (an exact route whose energy zero differs)
    phases: list = field(default_factory=list)  # [(steps, commands before)]; empty: one phase of `steps`
    watch_from: int = 0  # the energy bound applies to E from this step (a thermostat acts before it)
    control_fix: str = ""  # the thermostat's fix; before watch_from the bound applies to E + its energy removed

    def final_output(self, step: int) -> list[str]:
        """Commands that add the row and frame of ``step`` when the regular output skipped it."""
        out = []
        if step % self.thermo_every:
            out.append(f"print {thermo_print_text(self.pe_offset)} append thermo.csv screen no")
        if self.control_fix and step <= self.watch_from:  # the run ends under the kinetic-energy control
            out.append(control_boundary_print(self.control_fix, self.pe_offset))
        if step % self.dump_every:
            out.append(f"write_dump all custom traj.dump {self.dump_columns} modify sort id format float %.17g "
                       f"{self.dump_names}append yes")
        return out

    @property
    def after(self) -> list[str]:
        return self.final_output(self.steps)

    def bare_setup(self) -> list[str]:
        """The setup without per-step output (no thermo.csv, no dump): for timing and force measurements."""
        return [ln for ln in self.setup if not ln.startswith(("fix twv_thermo", "dump", "thermo "))] + ["thermo 0"]

    def run_phases(self) -> list:
        return self.phases or [(self.steps, [])]

    @property
    def text(self) -> str:
        body = []
        for n, pre in self.run_phases():
            body += [*pre, f"run {n}"]
        return "\n".join([*self.setup, *body, *self.after]) + "\n"

    def write(self, folder) -> None:
        (folder / "in.lmp").write_text(self.text)
        (folder / "data.lmp").write_text(self.data)
        for name, body in self.files.items():
            (folder / name).write_text(body)


def atom_modify(scene) -> str:
    """Atoms keep the data file's order unless the scene asks for LAMMPS's default spatial sort."""
    return "atom_modify map array" + ("" if scene.lammps.atom_sort else " sort 0 0.0")


def thread_commands(threads: int) -> list[str]:
    """OpenMP threads per MPI rank (LAMMPS's OPENMP package): every style with an /omp variant uses it, the
    others run as without.  A bond-only deck needs a pair style for its bonds to switch (its pair_style zero)."""
    if threads <= 1:
        return []
    return [f"package omp {int(threads)}   # OpenMP threads per MPI rank", "suffix omp"]


def neighbor_skin(scene, default: float) -> float:
    """The scene's LAMMPS neighbour skin, or ``default`` when it sets none (0)."""
    return scene.lammps.neighbor_skin or default


def embedded_state(scene):
    """(lo, hi, periodic, positions (N, 3) folded into the box, velocities (N, 3), image flags (N, 3))."""
    p = scene.particles
    lo, hi, per = scene.box.embedded()
    x3 = np.zeros((p.n, 3))
    v3 = np.zeros((p.n, 3))
    x3[:, : scene.dimension] = p.positions
    v3[:, : scene.dimension] = p.velocities
    x3, img = fold(x3, lo, hi - lo, per)
    return lo, hi, per, x3, v3, img


def output_commands(t_every: int, d_every: int, steps: int, columns: str = DUMP_COLUMNS, names: str = "",
                    pe_offset: float = 0.0) -> list[str]:
    """thermo.csv (fix print, full precision), traj.dump and the log's thermo, common to every deck."""
    return [
        f"fix twv_thermo all print {t_every} {thermo_print_text(pe_offset)} file thermo.csv screen no "
        '"title" "step,time,ke,pe,etotal"',
        f"dump twv_traj all custom {d_every} traj.dump {columns}",
        f"dump_modify twv_traj sort id format float %.17g {names}".rstrip(),
        "thermo_style custom step time ke pe etotal",
        "thermo_modify norm no",
        f"thermo {max(1, steps // 10)}",
    ]


def thermo_print_text(pe_offset: float = 0.0) -> str:
    # etotal is summed inside $(): a v_ variable would pass through a 15-digit string.  The time is step * dt,
    # as the reference engine writes it (LAMMPS's own time is a sum re-based at each run's setup, so its last
    # bit would depend on where runs and restarts split the run).
    pe = f"c_twv_pe+{float(pe_offset)!r}" if pe_offset else "c_twv_pe"
    return f'"$(step),$(step*dt:%.17g),$(c_twv_ke:%.17g),$({pe}:%.17g),$(c_twv_ke+{pe}:%.17g)"'


def control_boundary_print(control_fix: str, pe_offset: float = 0.0) -> str:
    """The row ``step,removed,ke,pe,etotal`` that control.csv gets where a run under the kinetic-energy control
    ends (the control's last step, or the last step): the energy watch takes E there, whatever the cadence."""
    pe = f"c_twv_pe+{float(pe_offset)!r}" if pe_offset else "c_twv_pe"
    return (f'print "$(step),$(f_{control_fix}:%.17g),$(c_twv_ke:%.17g),$({pe}:%.17g),$(c_twv_ke+{pe}:%.17g)" '
            "append control.csv screen no")


HALT_EVERY = 1  # steps between the in-run energy checks (fix halt; thermo.csv evaluates the same computes)


def energy_watch_commands(e0: float, scale: float, bound: float) -> list[str]:
    """The energy watch of a deck that runs as one run command: fix halt stops the run where |E - E0| exceeds
    ``bound`` times the energy scale (also under mpiexec and bare lmp).  Written as "within the bound" so that a
    non-finite energy, for which every comparison is false, stops it too.  Needs computes twv_ke and twv_pe."""
    return [f"variable twv_within equal abs(c_twv_ke+c_twv_pe-{num(e0)})/{num(scale)}<={num(bound)}",
            f"fix twv_halt all halt {HALT_EVERY} v_twv_within == 0 error soft message yes"
            "   # stop where |E - E0| exceeds the bound of the energy scale"]
