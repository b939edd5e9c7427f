"""LAMMPS decks for smooth-particle solids: the MACHDYN package (atom_style smd, pair smd/tlsph).

The solid is ``pair_style smd/tlsph`` (total Lagrangian: neighbours, kernel and
shape matrix of the reference configuration) with ``*STRENGTH_LINEAR_PLASTIC``
and ``*EOS_LINEAR``, integrated by ``fix smd/integrate_tlsph``; a ball is one
heavy particle of its own type under ``fix nve``, pressing on the solid through
a ``pair_style lepton`` law of its distance to each solid particle
(``hybrid/overlay``).  pair smd/tlsph needs ``newton off``, a group named
``tlsph``, ``atom_modify map array``, ``comm_modify vel yes`` and molecule ids
> 0; the box's z extent is [-0.5, 0.5] (lammps-facts, MACHDYN).

The deck runs as ONE ``run N``: smd/tlsph integrates the stress inside every
force call, so the force call of each further run's setup would advance the
stress (and the plastic strain) by one more timestep at the same positions.
The first force call of the run (its setup) returns no solid forces (the
reference configuration's neighbour lists are built after it); the reference
engine does the same.  The energy is watched inside the run (``fix halt``), and
a particle LAMMPS deletes (det F outside [0.2, 2]) is found in log.lammps
afterwards (:func:`deleted_particles`): the run is then not ok.

thermo.csv's pe is the contact energy plus the internal energy sum esph;
traj.dump carries ``ep`` (effective plastic strain) and the Cauchy stress
``sxx syy szz sxy`` with its von Mises equivalent ``seq``, labelled ``d_ep`` ... (twoview.trajio).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ... import __version__
from ...monitor import ENERGY_JUMP_BOUND, energy_scale
from ...physics.solid_contact import contact_energy, contact_lepton
from ...safe_text import check_title
from ...trajio import column_label
from ..base import solid_problems
from .commands import Deck, embedded_state, energy_watch_commands, num, output_commands

# the dump's further columns: LAMMPS's per-atom values and the names twoview.trajio gives them (labels d_ep ...)
_SOLID = {"c_twv_ep": "ep", "c_twv_stress[1]": "sxx", "c_twv_stress[2]": "syy", "c_twv_stress[3]": "szz",
          "c_twv_stress[4]": "sxy", "c_twv_stress[7]": "seq"}
SOLID_COLUMNS = " ".join(column_label(n) for n in _SOLID.values())
DUMP = "id type x y z vx vy vz " + " ".join(_SOLID)
NAMES = "".join(f"colname {c} {column_label(n)} " for c, n in _SOLID.items())


def solid_reasons(scene) -> list[str]:
    """What of a solid scene this deck cannot write (the capability check of twoview.engines.lammps)."""
    out = solid_problems(scene)
    if scene.run.integrator != "verlet":
        out.append(f"integrator {scene.run.integrator}: LAMMPS integrates the solid with fix smd/integrate_tlsph "
                   "(use verlet)")
    return out


def smd_data_file(scene) -> str:
    """atom_style smd: id type molecule volume mass kernel-radius contact-radius x0 y0 z0 x y z."""
    solid = next(o for o in scene.interactions if o.kind == "tlsph")
    ball = next((o for o in scene.interactions if o.kind == "ball_contact"), None)
    p = scene.particles
    lo, hi, per, x3, v3, _ = embedded_state(scene)
    ntypes = int(p.types.max())
    out = [f"LAMMPS data file for twoview scene {scene.name} (atom_style smd)", "", f"{p.n} atoms",
           f"{ntypes} atom types", ""]
    out += [f"{num(lo[0])} {num(hi[0])} xlo xhi", f"{num(lo[1])} {num(hi[1])} ylo yhi", "-0.5 0.5 zlo zhi"]
    out += ["", "Atoms # smd", ""]
    for n in range(p.n):
        if p.types[n] == solid.type:
            mol, vol, rad, crad = 1, solid.volume, solid.radius, 0.5 * np.sqrt(solid.volume)
        else:  # a ball: its own molecule; the kernel radius must reach the contact range (lammps-facts)
            mol, vol, rad, crad = 1 + int(p.ids[n]), np.pi * ball.radius ** 2, ball.radius, ball.radius
        xs = f"{num(x3[n, 0])} {num(x3[n, 1])} 0.0"
        out.append(f"{p.ids[n]} {p.types[n]} {mol} {num(vol)} {num(p.masses[n])} {num(rad)} {num(crad)} {xs} {xs}")
    out += ["", "Velocities", ""]
    out += [f"{p.ids[n]} {num(v3[n, 0])} {num(v3[n, 1])} 0.0" for n in range(p.n)]
    return "\n".join(out) + "\n"


def write_smd_deck(scene) -> Deck:
    solid = next(o for o in scene.interactions if o.kind == "tlsph")
    ball = next((o for o in scene.interactions if o.kind == "ball_contact"), None)
    title = check_title(scene.title)
    lo, hi, per = scene.box.embedded()
    steps, t_every, d_every = scene.run.steps, scene.outputs.thermo_every, scene.outputs.dump_every
    p = scene.particles
    ke0 = 0.5 * float(np.sum(p.masses[:, None] * p.velocities ** 2))
    pe0 = contact_energy(scene)
    e0, scale = ke0 + pe0, energy_scale(ke0 + pe0, ke0, pe0)
    card = (f"*COMMON {num(solid.density)} {num(solid.youngs)} {num(solid.poisson)} {num(solid.q1)} "
            f"{num(solid.q2)} {num(solid.hourglass)} {num(solid.heat_capacity)} "
            f"*STRENGTH_LINEAR_PLASTIC {num(solid.yield_stress)} {num(solid.hardening)} *EOS_LINEAR *END")
    t = solid.type
    setup = [
        f"# twoview {__version__}: scene {scene.name} (smooth-particle solid, LAMMPS MACHDYN package)",
        f"# Title: {title}",
        "# Run in this folder with:  lmp -in in.lmp",
        "# Writes thermo.csv (pe = contact energy + internal energy sum esph) and traj.dump "
        f"(... {SOLID_COLUMNS}).",
        "units lj",
        "dimension 2",
        "boundary s s p",
        "atom_style smd",
        "atom_modify map array sort 0 0.0",
        "newton off   # pair smd/tlsph requires it",
        "comm_modify vel yes",
        "read_data data.lmp",
        f"group tlsph type {t}   # pair smd/tlsph acts on the group named tlsph",
    ]
    styles = "smd/tlsph"
    if ball is not None:
        setup.append(f"group twv_ball type {ball.type}")
        styles = f"hybrid/overlay smd/tlsph lepton {num(ball.cutoff)}"
    setup.append(f"pair_style {styles}")
    prefix = "smd/tlsph " if ball is not None else ""
    setup.append(f"pair_coeff {t} {t} {prefix}{card}")
    if ball is not None:
        lo_t, hi_t = sorted((t, ball.type))
        setup += [f'pair_coeff {lo_t} {hi_t} lepton "{contact_lepton(ball)}" {num(ball.cutoff)}'
                  f"   # ball contact (k/2.5)(rc - r)^2.5, k = {num(ball.stiffness)}",
                  f"pair_coeff {ball.type} {ball.type} none"]
    setup += [
        f"neighbor {num(solid.radius)} bin",
        "neigh_modify every 1 delay 0 check yes",
        f"timestep {num(scene.run.dt)}",
        "fix twv_solid tlsph smd/integrate_tlsph",
    ]
    if ball is not None:
        setup.append("fix twv_nve twv_ball nve   # the ball: velocity Verlet")
    setup += [
        "compute twv_ke all ke",
        # pe/atom would crash here: smd/tlsph's first call returns before it allocates its per-atom energy, which
        # hybrid/overlay then reads.  The contact energy (global) is spread evenly over the atoms instead.
        "compute twv_pair all pe pair",
        "compute twv_eint all smd/internal/energy",
        "variable twv_share equal c_twv_pair/count(all)",
        "variable twv_u atom c_twv_eint+v_twv_share",
        "compute twv_pe all reduce sum v_twv_u   # contact energy + internal energy sum esph",
        "compute twv_ep all smd/plastic/strain",
        "compute twv_stress all smd/tlsph/stress",
        *energy_watch_commands(e0, scale, ENERGY_JUMP_BOUND),  # one run command
    ]
    setup += output_commands(t_every, d_every, steps, DUMP, NAMES.strip())
    return Deck(setup=setup, steps=steps, data=smd_data_file(scene), dt=scene.run.dt, thermo_every=t_every,
                dump_every=d_every, dump_columns=DUMP, dump_names=NAMES, single_run=True)


_DELETED = re.compile(r"deleting particle \[(\d+)\] because det\(F\)=([-+0-9.eEnaif]+?)f?\s")  # LAMMPS writes ...=0.07f


def deleted_particles(folder: Path) -> str | None:
    """The first particle LAMMPS's smd/tlsph deleted (det F outside [0.2, 2], or a failed polar decomposition),
    as a message, from log.lammps; None when there was none."""
    log = Path(folder) / "log.lammps"
    if not log.exists():
        return None
    text = log.read_text(errors="replace")
    m = _DELETED.search(text)
    if m:
        return (f"LAMMPS deleted particle {m.group(1)} of the solid (det F = {m.group(2)}, outside [0.2, 2]) and went "
                "on without it; try a smaller dt or more viscosity (q1)")
    if "Polar decomposition of deformation gradient failed" in text:
        return "LAMMPS's polar decomposition of a deformation gradient failed (a particle was deleted)"
    return None
