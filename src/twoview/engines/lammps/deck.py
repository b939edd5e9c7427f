"""Write a LAMMPS run directory for a scene: ``in.lmp`` and ``data.lmp``.  Pure text, no LAMMPS needed.

The deck is self-contained: ``lmp -in in.lmp`` (or ``mpiexec -np N lmp -in
in.lmp``) in the run directory writes ``thermo.csv`` and ``traj.dump`` in the
common run-directory format.  Only what the scene contains is emitted, in the
representation its ``[lammps]`` options ask for.  Every number is written with
``repr`` (full precision); the only user text, the title, is re-checked here
and written into a comment line.  Smooth-particle scenes go to
:mod:`twoview.engines.lammps.sph_deck`, or run as the molecular dynamics they
are exactly (:func:`twoview.engines.lammps.capabilities.md_equivalent`).
"""

from __future__ import annotations

import numpy as np

from ... import __version__
from ...errors import EngineUnavailable
from ...physics.bonds import HarmonicSpring, lammps_bond_coeff
from ...physics.kernels import kernel_self
from ...physics.potentials import make_potential
from ...physics.spam_eam import meam_spline_text, setfl_text
from ...safe_text import check_title
from ...space import minimum_image
from ...trajio import column_label
from .capabilities import md_equivalent, unsupported
from .commands import (DUMP_COLUMNS, Deck, atom_modify, control_boundary_print, embedded_state, neighbor_skin,
                       num, output_commands, thread_commands)
from .smd_deck import write_smd_deck
from .sph_deck import write_sph_deck
from .surface_external import external_commands
from .tables import bond_table_text, table_text

__all__ = ["Deck", "write_deck", "write_md_deck"]


def write_deck(scene, surface: str = "meam-spline") -> Deck:
    """The deck for ``scene``, or EngineUnavailable naming everything LAMMPS cannot do.

    ``surface``: how Hoover's surface energy of smooth particles is written, "meam-spline" (pure LAMMPS, the
    deck for bare lmp) or "external" (a fix external whose callback twoview.engines.lammps.surface_external
    installs in-process).  With ``lammps.threads`` above 1 the deck asks for that many OpenMP threads per rank
    (OPENMP package) right after ``units``, so bare lmp, mpiexec and in-process runs all use them."""
    deck = _write_deck(scene, surface)
    at = next(k for k, ln in enumerate(deck.setup) if ln.startswith("units ")) + 1
    deck.setup[at:at] = thread_commands(scene.lammps.threads)
    return deck


def _write_deck(scene, surface: str) -> Deck:
    reasons = unsupported(scene)
    if reasons:
        raise EngineUnavailable(f"the lammps engine cannot run scene {scene.name}: " + "; ".join(reasons))
    if any(o.kind == "tlsph" for o in scene.interactions):
        return write_smd_deck(scene)
    sph = next((o for o in scene.interactions if o.kind == "spam"), None)
    if sph is None:
        return write_md_deck(scene)
    route = md_equivalent(scene, sph)
    if route is None:
        return write_sph_deck(scene)
    deck = write_md_deck(*route, per_atom=_smooth_columns(scene, sph), surface=surface)
    deck.setup.insert(1, "# Exact MD route for a SPAM scene: same trajectories as the smooth-particle equations.")
    return deck


def _smooth_columns(scene, sph) -> tuple:
    """The dump columns rho and e (labelled d_rho d_e) of an exact MD route, from the per-atom pair energy pe_i.

    P = rho^2/2 (Lucy pair potential phi = m^2 w): pe_i = m^2 sum_j w_ij / 2, so rho_i = m w(0) + 2 pe_i / m
    and e_i = rho_i / 2.  P = rho^3 - rho^2 (eam/alloy): pe_i = F(rho_i) = m e_i, so e_i = pe_i / m; rho_i is
    1 +- sqrt(2 e_i), whose sign LAMMPS does not give, so that dump has e only.  With the surface energy pe_i
    also holds kappa |grad_i rho_i|^2, which pe/atom does not separate: that dump has neither (twoview
    recomputes rho from the positions, twoview.analysis.spam_column)."""
    m = float(scene.particles.masses[0])
    if sph.surface_tension and sph.eos == "cubic":
        return (), "", ""
    cmds = ["compute twv_peatom all pe/atom pair"]
    if sph.eos == "hoover-ideal":
        w0 = kernel_self("lucy", sph.h, 2)
        cmds += [f"variable twv_rho atom {num(m * w0)}+2.0*c_twv_peatom/{num(m)}   # summation density",
                 "variable twv_e atom 0.5*v_twv_rho   # e = rho/2 along the adiabat of P = rho^2/2"]
        names = f"colname v_twv_rho {column_label('rho')} colname v_twv_e {column_label('e')} "
        return cmds, "v_twv_rho v_twv_e", names
    cmds.append(f"variable twv_e atom c_twv_peatom/{num(m)}   # e = F(rho)/m along the adiabat")
    return cmds, "v_twv_e", f"colname v_twv_e {column_label('e')} "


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
    best = 0.0
    for b in scene.interactions:
        if b.kind == "harmonic_bonds":
            d = minimum_image(scene.particles.positions[b.pairs[:, 0]] - scene.particles.positions[b.pairs[:, 1]],
                              scene.box.lengths, scene.box.periodic)
            best = max(best, float(np.max(np.linalg.norm(d, axis=1))), b.r0)
    return best


def write_md_deck(scene, pe_offset: float = 0.0, per_atom: tuple = ((), "", ""), surface: str = "meam-spline") -> Deck:
    """The deck of a molecular-dynamics scene (fix nve); LAMMPS's pe plus ``pe_offset`` goes to thermo.csv.

    ``per_atom``: (commands, dump columns, dump_modify colname pairs) of further per-atom dump columns;
    ``surface``: the route of an embedded atom's surface energy (see :func:`write_deck`)."""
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
        atom_modify(scene),
        "read_data data.lmp",
    ]
    if scene.dimension == 1:
        setup.append("# One-dimensional scene on the x axis of a 2D box: all y = 0, and bond forces act along x only.")
    files = {}
    opt = scene.lammps
    for bt, b in enumerate(bonds, start=1):
        if opt.potential == "table":
            if bt == 1:
                setup.append(f"bond_style table {opt.table_style} {opt.table_points}")
            fname = f"bond{bt}.table"
            files[fname] = bond_table_text(HarmonicSpring(b.k, b.r0), "HARMONIC", opt.table_points,
                                           f"harmonic bond k={b.k} r0={b.r0}, written by twoview {__version__}")
            setup.append(f"bond_coeff {bt} {fname} HARMONIC   # phi = (k/2)(r - r0)^2, k = {num(b.k)}, "
                         f"{opt.table_points}-point table")
            continue
        if bt == 1:
            setup.append("bond_style harmonic")
        setup.append(f"bond_coeff {bt} {num(lammps_bond_coeff(b.k))} {num(b.r0)}"
                     f"   # phi = (k/2)(r - r0)^2 with k = {num(b.k)}; LAMMPS's K = k/2")
    pairs = [o for o in scene.interactions if o.kind == "pair"]
    skin = 0.3
    for pair in pairs:
        pot = make_potential(pair)
        rc = num(pair.cutoff)
        skin = float(f"{0.3 * float(pair.cutoff):.6g}")  # as the reference engine's neighbour list
        if opt.potential == "exact":
            setup += [f"pair_style lepton {rc}",
                      f'pair_coeff * * "{pot.lepton()}" {rc}   # {pair.name} potential, exact expression']
        else:
            fname, key = f"{pair.name}.table", pair.name.upper()
            files[fname] = table_text(pot, key, opt.table_points, opt.table_inner, opt.table_spacing,
                                      f"{pair.name} potential, " + " ".join(f"{k}={v}" for k, v in pair.params)
                                      + f", written by twoview {__version__}")
            setup += [f"pair_style table {opt.table_style} {opt.table_points}",
                      f"pair_coeff * * {fname} {key} {rc}   # {pair.name} potential, "
                      f"{opt.table_points}-point {opt.table_spacing} table, inner cutoff {num(opt.table_inner)}"]
    for eam in (o for o in scene.interactions if o.kind == "eam"):
        kappa = eam.surface_tension
        # with the surface energy the bulk pair and three-body parts cancel to ~1%: finer r tables keep the force
        # error near 1e-10 of the rms force (lammps-facts, SPAM with P = rho^3 - rho^2)
        files["spam.eam.alloy"] = setfl_text(eam.h, eam.mass, eam.rho_max, nr=30001 if kappa else 6001,
                                             title=f"twoview {__version__}")
        skin = float(f"{0.3 * eam.h:.6g}")
        elements = " ".join(["X"] * int(scene.particles.types.max()))
        coeff = f"spam.eam.alloy {elements}   # SPAM, P = rho^3 - rho^2, as an embedded-atom potential"
        if kappa and surface != "external":
            files["spam.meam.spline"] = meam_spline_text(eam.h, eam.mass, kappa, title=f"twoview {__version__}")
            setup += ["# meam/spline needs newton on: LAMMPS's default, which this deck keeps",
                      "pair_style hybrid/overlay eam/alloy meam/spline",
                      f"pair_coeff * * eam/alloy {coeff}",
                      f"pair_coeff * * meam/spline spam.meam.spline {elements}   # surface energy "
                      f"{num(kappa)} sum |grad rho|^2 (Hoover 2007, VI)"]
        else:  # no surface energy, or its fix external (the callback is set in-process)
            setup += ["pair_style eam/alloy", f"pair_coeff * * {coeff}", *(external_commands(kappa) if kappa else [])]
        pairs = pairs or [eam]
    skin = neighbor_skin(scene, skin)
    if bonds and not pairs:
        # No pair style: ghost atoms must still reach every bond partner.  pair_style zero adds no force; it
        # is there because the OPENMP suffix (lmp -sf omp) switches bond styles only when a pair style exists.
        setup += [f"pair_style zero {num(_max_bond_length(scene))}   # no pair force (see above)",
                  "pair_coeff * *",
                  f"comm_modify cutoff {num(2.0 * _max_bond_length(scene) + 0.3)}"]
        # a chain of N lies on a line of a N x N box: bins no smaller than 1/2048 of the box keep their number
        # within LAMMPS's int (its default, half of cutoff + skin, gives N^2 bins)
        binsize = max(0.5 * (_max_bond_length(scene) + skin), float(np.max(hi - lo)) / 2048.0)
    setup += [
        f"neighbor {num(skin)} bin",
        "neigh_modify every 1 delay 0 check yes" + (f" binsize {num(binsize)}" if bonds and not pairs else ""),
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
        # the energy the control removed, beside thermo.csv: E + removed is conserved while it acts (the
        # stability watch of a run under mpiexec reads both as LAMMPS writes them)
        setup.append(f'fix twv_control all print {t_every} "$(step),$(f_twv_kin:%.17g)" file control.csv '
                     'screen no title "step,removed"')
        watch_from = kin.until_step
    cuts = sorted({c for c in (kin.until_step if kin else None, release.at_step if release else None)
                   if c is not None and 0 < c < steps})
    edges = [0, *cuts, steps]
    for a, b in zip(edges[:-1], edges[1:]):
        pre = []
        if kin is not None and a == kin.until_step:  # the energy at the control's last step, then the control goes
            pre += [control_boundary_print("twv_kin", pe_offset), "unfix twv_control", "unfix twv_kin"]
        if release is not None and a == release.at_step:
            # LAMMPS wraps atoms into the periodic cell only when it rebuilds its neighbour lists: fold them all
            # first (displace_atoms remaps every atom), so that the open column is the reference engine's
            pre.append("displace_atoms all move 0 0 0 units box   # fold every atom into the periodic cell")
            pre.append("change_box all boundary " + " ".join("s" if k == 0 else ("p" if per[k] else "s")
                                                             for k in range(3)) + "   # lateral release")
        phases.append((b - a, pre))
    setup += [
        "compute twv_ke all ke",
        "compute twv_pe all pe",
        *per_atom[0],
    ]
    columns = f"{DUMP_COLUMNS} {per_atom[1]}".strip()
    setup += output_commands(t_every, d_every, steps, columns, per_atom[2].strip(), pe_offset=pe_offset)
    return Deck(setup=setup, steps=steps, data=data_file(scene), dt=scene.run.dt,
                thermo_every=t_every, dump_every=d_every, files=files, dump_columns=columns, dump_names=per_atom[2],
                lepton=opt.potential == "exact" and any(p.kind == "pair" for p in pairs), pe_offset=pe_offset,
                phases=phases if len(phases) > 1 else [], watch_from=watch_from,
                control_fix="twv_kin" if kin is not None else "")
