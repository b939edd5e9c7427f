"""Write a LAMMPS run directory for a scene: ``in.lmp`` and ``data.lmp``.  Pure text, no LAMMPS needed.

The deck is self-contained: ``lmp -in in.lmp`` (or ``mpiexec -np N lmp -in
in.lmp``) in the run directory writes ``thermo.csv`` and ``traj.dump`` in the
common run-directory format.  Only what the scene contains is emitted.  Every
number is written with ``repr`` (full precision); the only user text, the
title, is re-checked here and written into a comment line.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ... import __version__
from ...errors import EngineUnavailable
from ...physics.bonds import HarmonicSpring, lammps_bond_coeff
from ...physics.potentials import make_potential
from .tables import bond_table_text, table_text
from ...safe_text import check_title

SUPPORTED = {"harmonic_bonds", "pair", "eam", "gravity", "mirror_wall", "kinetic_control", "lateral_release"}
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
    watch_from: int = 0  # the energy bound applies from this step (a thermostat acts before it)

    def final_output(self, step: int) -> list[str]:
        """Commands that add the row and frame of ``step`` when the regular output skipped it."""
        out = []
        if step % self.thermo_every:
            out.append(f"print {thermo_print_text(self.pe_offset)} append thermo.csv screen no")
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


def check_supported(scene) -> None:
    missing = [k for k in scene.kinds() if k not in SUPPORTED]
    if missing:
        raise EngineUnavailable(f"the LAMMPS engine cannot express: {', '.join(missing)}")
    if scene.run.integrator != "verlet":
        raise EngineUnavailable(
            f"the LAMMPS engine integrates with velocity Verlet (fix nve) only, not {scene.run.integrator}; "
            "use --integrator verlet, or --engine reference for rk4")
    for t in np.unique(scene.particles.types):
        if np.ptp(scene.particles.masses[scene.particles.types == t]) != 0:
            raise EngineUnavailable(f"particles of type {t} have different masses; LAMMPS masses are per type")


def _wrap(x: np.ndarray, lo, hi, periodic):
    """Fold positions into the box on periodic axes; return positions and image flags."""
    x = x.copy()
    img = np.zeros(x.shape, dtype=np.int64)
    for k in range(3):
        if periodic[k]:
            length = hi[k] - lo[k]
            img[:, k] = np.floor((x[:, k] - lo[k]) / length).astype(np.int64)
            x[:, k] -= img[:, k] * length
    return x, img


def embedded_state(scene):
    """(lo, hi, periodic, positions (N, 3) folded into the box, velocities (N, 3), image flags (N, 3))."""
    p = scene.particles
    lo, hi, per = scene.box.embedded()
    x3 = np.zeros((p.n, 3))
    v3 = np.zeros((p.n, 3))
    x3[:, : scene.dimension] = p.positions
    v3[:, : scene.dimension] = p.velocities
    x3, img = _wrap(x3, lo, hi, per)
    return lo, hi, per, x3, v3, img


def data_file(scene) -> str:
    p = scene.particles
    lo, hi, per, x3, v3, img = embedded_state(scene)
    bonds = [o for o in scene.interactions if o.kind == "harmonic_bonds"]
    types = np.unique(p.types)
    out = [f"LAMMPS data file for twoview scene {scene.name}", "",
           f"{p.n} atoms", f"{int(types.max())} atom types"]
    if bonds:
        out += [f"{sum(len(b.pairs) for b in bonds)} bonds", f"{len(bonds)} bond types"]
    out.append("")
    out += [f"{num(lo[k])} {num(hi[k])} {a}lo {a}hi" for k, a in enumerate("xyz")]
    out += ["", "Masses", ""]
    out += [f"{int(t)} {num(p.masses[p.types == t][0])}" for t in types]
    style = "bond" if bonds else "atomic"
    out += ["", f"Atoms # {style}", ""]
    for n in range(p.n):
        mol = "1 " if bonds else ""
        out.append(f"{p.ids[n]} {mol}{p.types[n]} {num(x3[n, 0])} {num(x3[n, 1])} {num(x3[n, 2])} "
                   f"{img[n, 0]} {img[n, 1]} {img[n, 2]}")
    out += ["", "Velocities", ""]
    out += [f"{p.ids[n]} {num(v3[n, 0])} {num(v3[n, 1])} {num(v3[n, 2])}" for n in range(p.n)]
    if bonds:
        out += ["", "Bonds", ""]
        nb = 0
        for bt, b in enumerate(bonds, start=1):
            for i, j in b.pairs:
                nb += 1
                out.append(f"{nb} {bt} {p.ids[i]} {p.ids[j]}")
    return "\n".join(out) + "\n"


def _max_bond_length(scene) -> float:
    lengths = scene.box.lengths
    best = 0.0
    for b in scene.interactions:
        if b.kind == "harmonic_bonds":
            d = scene.particles.positions[b.pairs[:, 0]] - scene.particles.positions[b.pairs[:, 1]]
            for k, per in enumerate(scene.box.periodic):
                if per:
                    d[:, k] -= lengths[k] * np.round(d[:, k] / lengths[k])
            best = max(best, float(np.max(np.linalg.norm(d, axis=1))), b.r0)
    return best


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
    # etotal is summed inside $(): a v_ variable would pass through a 15-digit string.
    pe = f"c_twv_pe+{float(pe_offset)!r}" if pe_offset else "c_twv_pe"
    return f'"$(step),$(time:%.17g),$(c_twv_ke:%.17g),$({pe}:%.17g),$(c_twv_ke+{pe}:%.17g)"'


def write_deck(scene, pe_offset: float = 0.0) -> Deck:
    """Build the deck for ``scene``, or raise EngineUnavailable naming what LAMMPS cannot do."""
    if "spam" in scene.kinds():
        from .sph_deck import write_sph_deck

        return write_sph_deck(scene)
    check_supported(scene)
    title = check_title(scene.title)
    lo, hi, per = scene.box.embedded()
    dim = max(2, scene.dimension)
    steps, t_every, d_every = scene.run.steps, scene.outputs.thermo_every, scene.outputs.dump_every
    bonds = [o for o in scene.interactions if o.kind == "harmonic_bonds"]
    setup = [
        f"# twoview {__version__}: scene {scene.name}",
        f"# Title: {title}",
        "# Run in this folder with:  lmp -in in.lmp   or   mpiexec -np 2 lmp -in in.lmp",
        "# Writes thermo.csv (step,time,ke,pe,etotal as totals) and traj.dump (id type x y z vx vy vz).",
        "units lj",
        f"dimension {dim}",
        "boundary " + " ".join("p" if p else "s" for p in per),
        f"atom_style {'bond' if bonds else 'atomic'}",
        "atom_modify map array sort 0 0.0",
        "read_data data.lmp",
    ]
    if scene.dimension == 1:
        setup.append("# One-dimensional scene on the x axis of a 2D box: all y = 0, and bond forces act along x only.")
    files = {}
    if len({b.representation for b in bonds}) > 1 or len({(b.table_style, b.table_points) for b in bonds}) > 1:
        raise EngineUnavailable("the LAMMPS engine writes all bonds of a scene in one representation")
    for bt, b in enumerate(bonds, start=1):
        if b.representation == "table":
            if bt == 1:
                setup.append(f"bond_style table {b.table_style} {b.table_points}")
            fname = f"bond{bt}.table"
            files[fname] = bond_table_text(HarmonicSpring(b.k, b.r0), "HARMONIC", b.table_points,
                                           f"harmonic bond k={b.k} r0={b.r0}, written by twoview {__version__}")
            setup.append(f"bond_coeff {bt} {fname} HARMONIC   # phi = (k/2)(r - r0)^2, k = {num(b.k)}, "
                         f"{b.table_points}-point table")
            continue
        if bt == 1:
            setup.append("bond_style harmonic")
        setup.append(f"bond_coeff {bt} {num(lammps_bond_coeff(b.k))} {num(b.r0)}"
                     f"   # phi = (k/2)(r - r0)^2 with k = {num(b.k)}; LAMMPS's K = k/2")
    pairs = [o for o in scene.interactions if o.kind == "pair"]
    skin = 0.3
    if len(pairs) > 1:
        raise EngineUnavailable("the LAMMPS engine writes one pair potential, acting between all particle types")
    for pair in pairs:
        pot = make_potential(pair)
        rc = num(pair.cutoff)
        skin = float(f"{0.3 * float(pair.cutoff):.6g}")  # as the reference engine's neighbour list
        if pair.representation == "exact":
            setup += [f"pair_style lepton {rc}",
                      f'pair_coeff * * "{pot.lepton()}" {rc}   # {pair.name} potential, exact expression']
        else:
            fname, key = f"{pair.name}.table", pair.name.upper()
            files[fname] = table_text(pot, key, pair.table_points, pair.table_rlo, pair.table_spacing,
                                      f"{pair.name} potential, " + " ".join(f"{k}={v}" for k, v in pair.params)
                                      + f", written by twoview {__version__}")
            setup += [f"pair_style table {pair.table_style} {pair.table_points}",
                      f"pair_coeff * * {fname} {key} {rc}   # {pair.name} potential, "
                      f"{pair.table_points}-point {pair.table_spacing} table, inner cutoff {num(pair.table_rlo)}"]
    for eam in (o for o in scene.interactions if o.kind == "eam"):
        from ...physics.spam_eam import setfl_text

        files["spam.eam.alloy"] = setfl_text(eam.h, eam.mass, eam.rho_max, title=f"twoview {__version__}")
        skin = float(f"{0.3 * eam.h:.6g}")
        setup += ["pair_style eam/alloy",
                  "pair_coeff * * spam.eam.alloy " + " ".join(["X"] * int(scene.particles.types.max()))
                  + "   # SPAM, P = rho^3 - rho^2, as an embedded-atom potential"]
        pairs = pairs or [eam]
    if bonds and not pairs:
        # No pair style: ghost atoms must still reach every bond partner.
        setup.append(f"comm_modify cutoff {num(2.0 * _max_bond_length(scene) + 0.3)}")
    setup += [
        f"neighbor {num(skin)} bin",
        "neigh_modify every 1 delay 0 check yes",
        f"timestep {num(scene.run.dt)}",
        "fix twv_nve all nve",
    ]
    if dim == 2:
        setup.append("fix twv_2d all enforce2d")
    for fld in scene.fields:  # gravity
        setup += [f"fix twv_gravity all gravity {num(fld.g)} vector 0 -1 0", "fix_modify twv_gravity energy yes"]
    for w in scene.walls:  # mirror: wall/lepton at y0 - rc, so that r = y - y0 + rc and rc - r = y0 - y
        rc = 5.0
        setup += [f'fix twv_wall all wall/lepton ylo {num(w.position - rc)} "{num(w.coefficient)}*({num(rc)}-r)^{w.exponent}" '
                  f"{num(rc)} units box   # Phi = {num(w.coefficient)} dy^{w.exponent} below y = {num(w.position)}",
                  "fix_modify twv_wall energy yes"]
    kin, release = scene.control("kinetic_control"), scene.control("lateral_release")
    phases, watch_from = [], 0
    if kin is not None:
        t = num(kin.kT)  # 2D, extra/dof 0: T = K / N, so K = N kT
        setup += ["compute twv_temp all temp", "compute_modify twv_temp extra/dof 0"]
        setup.append(f"fix twv_kin all temp/rescale 1 {t} {t} 0.0 1.0" if kin.mode == "rescale"
                     else f"fix twv_kin all temp/berendsen {t} {t} {num(kin.tau)}")
        setup.append("fix_modify twv_kin temp twv_temp")
        watch_from = kin.until_step
    cuts = sorted({c for c in (kin.until_step if kin else None, release.at_step if release else None)
                   if c is not None and 0 < c < steps})
    edges = [0, *cuts, steps]
    for a, b in zip(edges[:-1], edges[1:]):
        pre = []
        if kin is not None and a == kin.until_step:
            pre.append("unfix twv_kin")
        if release is not None and a == release.at_step:
            pre.append("change_box all boundary " + " ".join("s" if k == 0 else ("p" if per[k] else "s")
                                                             for k in range(3)) + "   # lateral release")
        phases.append((b - a, pre))
    setup += [
        "compute twv_ke all ke",
        "compute twv_pe all pe",
    ]
    setup += output_commands(t_every, d_every, steps, pe_offset=pe_offset)
    return Deck(setup=setup, steps=steps, data=data_file(scene), dt=scene.run.dt,
                thermo_every=t_every, dump_every=d_every, files=files,
                lepton=any(getattr(p, "representation", "") == "exact" for p in pairs), pe_offset=pe_offset,
                phases=phases if len(phases) > 1 else [], watch_from=watch_from)
