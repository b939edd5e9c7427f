"""What the LAMMPS engine can express: the one place its capabilities are checked.

Molecular dynamics: harmonic bonds (bond_style harmonic or table), one pair
potential between all types (pair_style lepton or table), the embedded-atom
form of SPAM with P = rho^3 - rho^2 (eam/alloy), gravity (fix gravity), the
mirror wall (fix wall/lepton), kinetic-energy control (fix temp/rescale or
temp/berendsen) and the lateral release (change_box), integrated by fix nve;
masses per type.  Classic RK4 on LAMMPS forces (twoview.engines.lammps.rk4_driver,
in-process, one rank): bonds, pair potentials, gravity and the mirror wall as forces, the
kinetic-energy control and the lateral release applied by the driver as the reference engine
applies them (:func:`rk4_unsupported`).

Smooth particles: exactly when the scene is LAMMPS's own SPH model (Lucy's
kernel with h the pair cutoff; the continuity equation, or summation density
with the quartic kernel of sph/rhosum; sph/idealgas with gamma = 1.4 or
sph/taitwater; Monaghan's linear viscosity; optional sph/heatconduction (a
diffusivity of e: the "lammps" heat flux, not Hoover's Q = -kappa grad T); fix
sph; masses per type; frozen axes as fix setforce; 2D or 3D), or when it is exactly
molecular dynamics (:func:`md_equivalent`: inviscid, non-conducting, no
Monaghan's trick; P = rho^2/2 is Lucy-potential MD, P = rho^3 - rho^2 with Lucy
summation density is eam/alloy, and its surface energy meam/spline).

Solids: one smooth-particle elastic-plastic body (pair smd/tlsph, fix smd/integrate_tlsph) and balls pressing on
it (one particle each, fix nve, a lepton contact law), 2D, open boundaries (twoview.engines.lammps.smd_deck).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ...physics.kernels import kernel_self
from ...scene.model import EmbeddedAtom, PairPotential
from .smd_deck import solid_reasons

MD_KINDS = {"harmonic_bonds", "pair", "eam", "gravity", "mirror_wall", "kinetic_control", "lateral_release"}


def md_equivalent(scene, sph):
    """(the exact molecular-dynamics form of a SPAM scene, pe offset) or None when it has none.

    P = rho^2/2: P/rho^2 = 1/2 makes it Lucy-potential MD (phi = m^2 w); LAMMPS's pe is then the pair
    energy, which differs from sum m e = sum m rho/2 by the self terms N m^2 w(0)/2, added back in thermo.csv.
    P = rho^3 - rho^2 with Lucy summation density: eam/alloy (physics.spam_eam), with Hoover's surface energy
    as meam/spline beside it (hybrid/overlay; one particle type).  Both integrate with fix nve,
    which is the reference's fix-sph scheme when forces depend on x only.
    """
    if sph.xsph or sph.viscosity or sph.conductivity or sph.kernel != "lucy" \
            or scene.run.integrator != "verlet":
        return None
    if "frozen_axes" in scene.kinds():  # the MD decks have no fix setforce
        return None
    masses = {float(m) for m in scene.particles.masses}
    if len(masses) != 1 or scene.dimension != 2:
        return None
    m = masses.pop()
    if sph.eos == "hoover-ideal" and m == 1.0:
        pair = PairPotential(name="lucy", params=(("h", sph.h), ("dim", 2)), cutoff=sph.h)
        md = dataclasses.replace(scene, interactions=(pair,), lammps=dataclasses.replace(scene.lammps,
                                                                                          potential="exact"))
        return (None if sph.surface_tension else
                (md, 0.5 * scene.particles.n * m * m * kernel_self("lucy", sph.h, 2)))
    if sph.eos == "cubic" and sph.density == "summation" and sph.density_kernel == "lucy":
        rho = scene.particles.density
        if sph.surface_tension and len(np.unique(scene.particles.types)) > 1:
            return None  # meam/spline maps one atom type to each element
        eam = EmbeddedAtom(name="spam-cubic", h=sph.h, mass=m, rho_max=float(4.0 * np.max(rho)),
                           surface_tension=sph.surface_tension)
        return dataclasses.replace(scene, interactions=(eam,)), 0.0
    return None


def surface_energy_term(scene):
    """The EmbeddedAtom of a scene whose exact MD route carries Hoover's surface energy, else None."""
    sph = next((o for o in scene.interactions if o.kind == "spam"), None)
    route = md_equivalent(scene, sph) if sph is not None else None
    if route is None:
        return None
    return next((o for o in route[0].interactions if o.kind == "eam" and o.surface_tension), None)


def _sph_reasons(scene, sph) -> list[str]:
    missing = []
    if sph.xsph:
        missing.append("Monaghan's trick (XSPH): LAMMPS's SPH package has no XSPH")
    if sph.surface_tension:
        missing.append("the surface energy kappa sum |grad rho|^2: LAMMPS writes it (meam/spline) only for "
                       "P = rho^3 - rho^2 with Lucy summation density, inviscid, one particle type and mass, "
                       "2D, verlet")
    if sph.kernel != "lucy":
        missing.append(f"the {sph.kernel} kernel in the force: the SPH pair styles use Lucy's")
    if sph.conductivity and sph.heat_flux == "hoover":
        missing.append("Hoover's heat flux Q = -kappa grad T: LAMMPS's sph/heatconduction is a diffusivity of e")
    elif sph.conductivity and sph.heat_flux != "lammps":
        missing.append(f"the heat flux {sph.heat_flux!r}: LAMMPS's sph/heatconduction is a diffusivity of e")
    if sph.density == "summation" and sph.density_kernel != "quartic":
        missing.append(f"summation density with the {sph.density_kernel} kernel: sph/rhosum sums with the quartic "
                       "kernel (density_kernel = \"quartic\")")
    if sph.eos not in ("ideal-gas", "tait"):
        hint = " (P = rho^2/2 is Lucy-potential MD: run the free-expansion scene on LAMMPS)" \
            if sph.eos == "hoover-ideal" else ""
        missing.append(f"the {sph.eos} equation of state{hint}")
    if scene.run.integrator != "verlet":
        missing.append(f"integrator {scene.run.integrator}: LAMMPS integrates SPH with fix sph (use verlet)")
    missing += _per_type_masses(scene.particles)
    if scene.dimension not in (2, 3):
        missing.append(f"a {scene.dimension}D scene: LAMMPS's SPH kernels are written for 2D and 3D")
    others = [k for k in scene.kinds() if k not in ("spam", "frozen_axes")]
    if others:
        missing.append("other interactions beside the smooth particles: " + ", ".join(others))
    return missing


def _per_type_masses(p) -> list[str]:
    return [f"particles of type {t} have different masses; LAMMPS masses are per type"
            for t in np.unique(p.types) if np.ptp(p.masses[p.types == t]) != 0]


def unsupported(scene) -> list[str]:
    """Every reason LAMMPS cannot run ``scene`` as it stands."""
    sph = next((o for o in scene.interactions if o.kind == "spam"), None)
    if sph is not None:
        return [] if md_equivalent(scene, sph) is not None else _sph_reasons(scene, sph)
    if any(o.kind == "tlsph" for o in scene.interactions):
        return solid_reasons(scene)
    reasons = []
    missing = sorted({k for k in scene.kinds() if k not in MD_KINDS})
    if missing:
        reasons.append("it cannot express: " + ", ".join(missing))
    if scene.run.integrator != "verlet":
        reasons.append(f"a LAMMPS deck integrates with velocity Verlet (fix nve) only, not {scene.run.integrator}; "
                       "use --integrator verlet (`twoview run --engine lammps --integrator rk4` drives RK4 "
                       "in-process on LAMMPS forces)")
    reasons += _per_type_masses(scene.particles)
    if sum(o.kind == "pair" for o in scene.interactions) > 1:
        reasons.append("it writes one pair potential, acting between all particle types")
    return reasons


# What the RK4 driver (twoview.engines.lammps.rk4_driver) integrates exactly as the reference engine's RK4 time
# loop: forces that depend on the positions alone and that LAMMPS sums in its force evaluation (bonds, pairs,
# fix gravity and fix wall/lepton before the driver's fix external), and the controls the driver applies itself
# between steps (the reference's control_kinetic after every step, release_lateral at its step).
RK4_KINDS = {"harmonic_bonds", "pair", "gravity", "mirror_wall", "kinetic_control", "lateral_release"}
RK4_MISSING = {"eam": "the embedded-atom SPAM forces (eam/alloy)"}


def rk4_unsupported(scene) -> list[str]:
    """Every reason the RK4 driver cannot run ``scene``: molecular dynamics as the LAMMPS deck writes it, except
    the embedded-atom forces; smooth particles and solids integrate with their own LAMMPS fixes."""
    sph = next((o for o in scene.interactions if o.kind == "spam"), None)
    if sph is not None or any(o.kind == "tlsph" for o in scene.interactions):
        return unsupported(scene)  # their fixes (fix sph, smd/integrate_tlsph) integrate: rk4 is refused there
    verlet = dataclasses.replace(scene, run=dataclasses.replace(scene.run, integrator="verlet"))
    reasons = unsupported(verlet)
    missing = sorted({k for k in scene.kinds() if k in MD_KINDS and k not in RK4_KINDS})
    if missing:
        reasons.insert(0, "the RK4 driver on LAMMPS forces has no " + ", ".join(RK4_MISSING.get(k, k) for k in missing)
                       + " (it integrates bonds, pair potentials, gravity and the mirror wall, with the "
                       "kinetic-energy control and the lateral release); use --integrator verlet, or "
                       "--engine reference for rk4")
    return reasons


def caveats(scene) -> list[str]:
    """What a run LAMMPS can express still does differently from the scene's equations (reported as warnings)."""
    sph = next((o for o in scene.interactions if o.kind == "spam"), None)
    out = []
    if sph is not None and sph.eos == "ideal-gas" and sph.viscosity and len(np.unique(scene.particles.types)) > 1:
        out.append("LAMMPS's sph/idealgas sets the artificial viscosity only for type pairs "
                   "i <= j (init_one leaves viscosity[j][i] unset, uninitialised memory): a pair of unlike types "
                   "that LAMMPS visits from the higher type gets no viscosity in a fresh lmp process (where this "
                   "deck was run) and an undefined one elsewhere, so the result depends on the atom order; the "
                   "reference engine applies alpha to every pair")
    return out
