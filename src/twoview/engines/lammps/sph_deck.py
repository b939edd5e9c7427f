"""LAMMPS decks for smooth-particle scenes: the SPH package (atom_style sph, fix sph).

LAMMPS expresses a SPAM scene exactly when it uses Lucy's kernel (h = the pair
cutoff) in the forces, the continuity equation for the density or summation
density with sph/rhosum's quartic kernel, the ideal-gas equation of state with
gamma = 1.4 (sph/idealgas) or Tait's (sph/taitwater), Monaghan's linear
artificial viscosity, optional sph/heatconduction, fix sph's integrator and
masses per type.  Anything else is refused by name (twoview.engines.lammps.capabilities):

* Monaghan's trick (XSPH): the SPH package has none (MACHDYN's xsph keyword errors out);
* summation density with Lucy's kernel: sph/rhosum sums with the quartic kernel;
* P = rho^2/2 and P = rho^3 - rho^2 with viscosity or heat flux: no SPH pair
  style has them.  Without those (and without XSPH) both are exactly MD and run
  that way (``capabilities.md_equivalent``): Lucy's pair potential, or eam/alloy for the cubic.

Summation density (``pair_style hybrid/overlay sph/rhosum 1 ...``): sph/rhosum
replaces rho by the sum at every force call, before the other styles use it;
fix sph still moves rho by half steps of the continuity rate after it, so the
rho LAMMPS holds at the end of a step is the sum plus dt/2 drho.  The dump's
rho column is the sum itself (rho - dt/2 drho after step 0), the density the
forces of that configuration see, as the reference engine writes it.
Frozen axes (a quasi-1D tube) are ``fix setforce NULL 0.0 0.0``, applied after
the pair forces as in the reference engine; open axes are shrink-wrapped
(``boundary s``), so particles that leave the initial box are followed, not lost.

fix sph copies v into its velocity estimate only on owned atoms at the start of
a run, so ghosts would start with 0: a ``run 0 post no`` before the outputs are
defined gives every atom vest = v, and the deck then runs as one ``run N``
(each further run would reset the estimate).  In the run directory thermo's
pe column is the internal energy sum of esph (= sum m e).
"""

from __future__ import annotations

import numpy as np

from ... import __version__
from ...monitor import ENERGY_JUMP_BOUND, energy_scale
from ...safe_text import check_title
from ...trajio import column_label
from .commands import Deck, atom_modify, embedded_state, energy_watch_commands, neighbor_skin, num, output_commands

def dump_columns(summation: bool) -> tuple[str, str]:
    """(dump columns, dump_modify colname text): rho and e (per unit mass) after the positions and velocities,
    labelled d_rho d_e (twoview.trajio.column_label)."""
    rho = "v_twv_rho" if summation else "c_twv_rho"
    return (f"id type x y z vx vy vz {rho} v_twv_e",
            f"colname {rho} {column_label('rho')} colname v_twv_e {column_label('e')} ")


def type_masses(p) -> dict[int, float]:
    """Type -> mass (the capability check has made sure that each type has one mass)."""
    return {int(t): float(p.masses[p.types == t][0]) for t in np.unique(p.types)}


def sph_data_file(scene) -> str:
    p = scene.particles
    lo, hi, per, x3, v3, img = embedded_state(scene)
    masses = type_masses(p)
    out = [f"LAMMPS data file for twoview scene {scene.name} (atom_style sph)", "", f"{p.n} atoms",
           f"{max(masses)} atom types", ""]
    out += [f"{num(lo[k])} {num(hi[k])} {a}lo {a}hi" for k, a in enumerate("xyz")]
    out += ["", "Masses", ""] + [f"{t} {num(masses.get(t, 1.0))}" for t in range(1, max(masses) + 1)]
    out += ["", "Atoms # sph", ""]
    esph = p.masses * p.energy  # LAMMPS's esph is per particle
    rho0 = p.density if p.density is not None else np.ones(p.n)  # summation density: replaced at setup
    for n in range(p.n):  # id type rho esph cv x y z ix iy iz
        out.append(f"{p.ids[n]} {p.types[n]} {num(rho0[n])} {num(esph[n])} 1.0 {num(x3[n, 0])} {num(x3[n, 1])} "
                   f"{num(x3[n, 2])} {img[n, 0]} {img[n, 1]} {img[n, 2]}")
    out += ["", "Velocities", ""]
    out += [f"{p.ids[n]} {num(v3[n, 0])} {num(v3[n, 1])} {num(v3[n, 2])}" for n in range(p.n)]
    return "\n".join(out) + "\n"


def write_sph_deck(scene) -> Deck:
    """The deck of a smooth-particle scene LAMMPS's SPH package expresses (see capabilities.unsupported)."""
    sph = next(o for o in scene.interactions if o.kind == "spam")
    summation = sph.density == "summation"
    title = check_title(scene.title)
    lo, hi, per = scene.box.embedded()
    steps, t_every, d_every = scene.run.steps, scene.outputs.thermo_every, scene.outputs.dump_every
    h = num(sph.h)
    if sph.eos == "ideal-gas":
        style, coeff = "sph/idealgas", f"{num(sph.viscosity)} {h}"
    else:
        e = sph.eos_dict
        style, coeff = "sph/taitwater", f"{num(e['rho0'])} {num(e['c0'])} {num(sph.viscosity)} {h}"
    p = scene.particles
    ke0 = 0.5 * float(np.sum(p.masses[:, None] * p.velocities ** 2))
    pe0 = float(np.sum(p.masses * p.energy))
    e0, scale = ke0 + pe0, energy_scale(ke0 + pe0, ke0, pe0)
    columns, names = dump_columns(summation)
    setup = [
        f"# twoview {__version__}: scene {scene.name} (smooth particles, LAMMPS SPH package)",
        f"# Title: {title}",
        "# Run in this folder with:  lmp -in in.lmp   or   mpiexec -np 2 lmp -in in.lmp",
        "# Writes thermo.csv (pe = internal energy, the sum of esph) and traj.dump (... d_rho d_e, e per unit mass).",
        "units lj",
        f"dimension {max(2, scene.dimension)}",
        "boundary " + " ".join("p" if p else "s" for p in per),
        "atom_style sph",
        atom_modify(scene),
        "read_data data.lmp",
    ]
    styles = (["sph/rhosum 1"] if summation else []) + [style] + (["sph/heatconduction"] if sph.conductivity else [])
    setup.append("pair_style " + (f"hybrid/overlay {' '.join(styles)}" if len(styles) > 1 else style))
    if len(styles) > 1:
        if summation:
            setup.append(f"pair_coeff * * sph/rhosum {h}   # summation density, quartic kernel of range h, "
                         "every step")
        setup.append(f"pair_coeff * * {style} {coeff}   # Monaghan viscosity alpha, kernel range h")
        if sph.conductivity:
            setup.append(f"pair_coeff * * sph/heatconduction {num(sph.conductivity)} {h}   # diffusivity of esph")
    else:
        setup.append(f"pair_coeff * * {coeff}   # Monaghan viscosity alpha, kernel range h")
    setup += [
        f"neighbor {num(neighbor_skin(scene, float(f'{0.3 * sph.h:.6g}')))} bin",
        "neigh_modify every 1 delay 0 check yes",
        f"timestep {num(scene.run.dt)}",
        "fix twv_sph all sph",
    ]
    if scene.dimension == 2:
        setup.append("fix twv_2d all enforce2d")
    frozen = sorted({a for f in scene.fields if f.kind == "frozen_axes" for a in f.axes if a < 3})
    if frozen:
        setup.append("fix twv_frozen all setforce " + " ".join("0.0" if a in frozen else "NULL" for a in range(3))
                     + "   # frozen axes: the particles keep their rows")
    setup += [
        "compute twv_ke all ke",
        "compute twv_esph all sph/e/atom",
        "compute twv_pe all reduce sum c_twv_esph",
        "compute twv_rho all sph/rho/atom",
        "variable twv_e atom c_twv_esph/mass",
    ]
    if summation:
        setup += ["# the summation density of the dumped positions: fix sph has added dt/2 drho to it since the sum",
                  "compute twv_drho all property/atom drho",
                  f"variable twv_rho atom c_twv_rho-(step>0)*{num(0.5 * scene.run.dt)}*c_twv_drho"]
    setup += [
        "# fix sph sets its velocity estimate only on owned atoms at a run's start: run 0 fills the ghosts too.",
        "run 0 post no",
        *energy_watch_commands(e0, scale, ENERGY_JUMP_BOUND),  # the run is one run command
    ]
    setup += output_commands(t_every, d_every, steps, columns, names.strip())
    return Deck(setup=setup, steps=steps, data=sph_data_file(scene), dt=scene.run.dt, thermo_every=t_every,
                dump_every=d_every, dump_columns=columns, dump_names=names, single_run=True)
