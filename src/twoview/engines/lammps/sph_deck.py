"""LAMMPS decks for smooth-particle scenes: the SPH package (atom_style sph, fix sph).

LAMMPS expresses a SPAM scene exactly when it uses Lucy's kernel (h = the pair
cutoff), the continuity equation for the density, the ideal-gas equation of
state with gamma = 1.4 (sph/idealgas) or Tait's (sph/taitwater), Monaghan's
linear artificial viscosity, optional sph/heatconduction, and fix sph's
integrator.  Anything else is refused by name (twoview.engines.lammps.capabilities):

* Monaghan's trick (XSPH): the SPH package has none (MACHDYN's xsph keyword errors out);
* summation density: sph/rhosum uses the quartic kernel, not Lucy's, and is
  then still moved by fix sph's continuity half-steps;
* P = rho^2/2 and P = rho^3 - rho^2 with viscosity or heat flux: no SPH pair
  style has them.  Without those (and without XSPH) both are exactly MD and run
  that way (``capabilities.md_equivalent``): Lucy's pair potential, or eam/alloy for the cubic.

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
from .commands import Deck, embedded_state, num, output_commands

DUMP_COLUMNS = "id type x y z vx vy vz c_twv_rho v_twv_e"
HALT_EVERY = 1  # steps between the in-run energy checks (fix halt; thermo.csv evaluates the same computes)
DUMP_NAMES = "colname c_twv_rho rho colname v_twv_e e "


def sph_data_file(scene) -> str:
    p = scene.particles
    lo, hi, per, x3, v3, img = embedded_state(scene)
    out = [f"LAMMPS data file for twoview scene {scene.name} (atom_style sph)", "", f"{p.n} atoms", "1 atom types", ""]
    out += [f"{num(lo[k])} {num(hi[k])} {a}lo {a}hi" for k, a in enumerate("xyz")]
    out += ["", "Masses", "", f"1 {num(p.masses[0])}", "", "Atoms # sph", ""]
    esph = p.masses * p.energy  # LAMMPS's esph is per particle
    for n in range(p.n):  # id type rho esph cv x y z ix iy iz
        out.append(f"{p.ids[n]} 1 {num(p.density[n])} {num(esph[n])} 1.0 {num(x3[n, 0])} {num(x3[n, 1])} "
                   f"{num(x3[n, 2])} {img[n, 0]} {img[n, 1]} {img[n, 2]}")
    out += ["", "Velocities", ""]
    out += [f"{p.ids[n]} {num(v3[n, 0])} {num(v3[n, 1])} {num(v3[n, 2])}" for n in range(p.n)]
    return "\n".join(out) + "\n"


def write_sph_deck(scene) -> Deck:
    """The deck of a smooth-particle scene LAMMPS's SPH package expresses (see capabilities.unsupported)."""
    sph = next(o for o in scene.interactions if o.kind == "spam")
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
    setup = [
        f"# twoview {__version__}: scene {scene.name} (smooth particles, LAMMPS SPH package)",
        f"# Title: {title}",
        "# Run in this folder with:  lmp -in in.lmp   or   mpiexec -np 2 lmp -in in.lmp",
        "# Writes thermo.csv (pe = internal energy, the sum of esph) and traj.dump (... rho e, e per unit mass).",
        "units lj",
        f"dimension {max(2, scene.dimension)}",
        "boundary " + " ".join("p" if p else "f" for p in per),
        "atom_style sph",
        "atom_modify map array sort 0 0.0",
        "read_data data.lmp",
    ]
    if sph.conductivity:
        setup += [f"pair_style hybrid/overlay {style} sph/heatconduction",
                  f"pair_coeff 1 1 {style} {coeff}   # Monaghan viscosity alpha, kernel range h",
                  f"pair_coeff 1 1 sph/heatconduction {num(sph.conductivity)} {h}   # diffusivity of esph"]
    else:
        setup += [f"pair_style {style}", f"pair_coeff 1 1 {coeff}   # Monaghan viscosity alpha, kernel range h"]
    setup += [
        f"neighbor {num(float(f'{0.3 * sph.h:.6g}'))} bin",
        "neigh_modify every 1 delay 0 check yes",
        f"timestep {num(scene.run.dt)}",
        "fix twv_sph all sph",
    ]
    if scene.dimension == 2:
        setup.append("fix twv_2d all enforce2d")
    setup += [
        "compute twv_ke all ke",
        "compute twv_esph all sph/e/atom",
        "compute twv_pe all reduce sum c_twv_esph",
        "compute twv_rho all sph/rho/atom",
        "variable twv_e atom c_twv_esph/mass",
        "# fix sph sets its velocity estimate only on owned atoms at a run's start: run 0 fills the ghosts too.",
        "run 0 post no",
        # The run is one run command: the energy is watched inside it (also under mpiexec and bare lmp).
        # (written as "within the bound" so that a non-finite energy, for which every comparison is false, stops)
        f"variable twv_within equal abs(c_twv_ke+c_twv_pe-{num(e0)})/{num(scale)}<={num(ENERGY_JUMP_BOUND)}",
        f"fix twv_halt all halt {HALT_EVERY} v_twv_within == 0 error soft message yes"
        "   # stop where |E - E0| exceeds the bound of the energy scale",
    ]
    setup += output_commands(t_every, d_every, steps, DUMP_COLUMNS, DUMP_NAMES.strip())
    return Deck(setup=setup, steps=steps, data=sph_data_file(scene), dt=scene.run.dt, thermo_every=t_every,
                dump_every=d_every, dump_columns=DUMP_COLUMNS, dump_names=DUMP_NAMES, single_run=True)
