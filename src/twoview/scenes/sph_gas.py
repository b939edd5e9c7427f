"""A 2D ideal gas of smooth particles that both engines express exactly: the cross-code SPAM scene.

Lucy's kernel (range h), the continuity equation for the density, LAMMPS's
ideal gas P = 0.4 rho e (gamma = 1.4, sph/idealgas) or Tait's equation
B((rho/rho0)^7 - 1) (sph/taitwater, where the hot disc only heats), Monaghan's linear
artificial viscosity (alpha) and optionally sph/heatconduction's diffusivity
D, integrated with fix sph's scheme (integrator "verlet") or with RK4
(reference only).  A jittered square lattice (spacing 1, mass rho0) at rest
up to small random velocities, internal energy e0 per unit mass, with a hot
disc of radius ``blast_radius`` at the centre where e is ``blast`` times e0:
its pressure drives a circular blast wave through the periodic box.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..plotting import comparison_figure
from ..scene.builder import Built, SceneBuilder, ValidationReport
from ..scene.model import Box, Particles, SmoothParticles
from ..scene.params import Param
from .free_expansion import _square

PARAMETERS = {
    "n": Param(int, "number of particles (a perfect square; spacing 1)", ge=16, check=_square),
    "h": Param(float, "kernel range (the LAMMPS pair cutoff)", ge=1e-3),
    "rho0": Param(float, "initial density (= particle mass at spacing 1)", gt=0),
    "e0": Param(float, "internal energy per unit mass", gt=0),
    "blast": Param(float, "energy factor inside the hot disc", ge=1),
    "blast_radius": Param(float, "radius of the hot disc", ge=0),
    "eos": Param(str, "equation of state: ideal-gas (0.4 rho e, LAMMPS sph/idealgas) or tait (sph/taitwater)",
                 choices=("ideal-gas", "tait")),
    "c0": Param(float, "Tait equation of state: sound speed (B = c0^2 rho0 / 7)", gt=0),
    "viscosity": Param(float, "Monaghan's artificial-viscosity alpha", ge=0),
    "conductivity": Param(float, "heat-conduction diffusivity D (sph/heatconduction)", ge=0),
    "jitter": Param(float, "random lattice displacement (fraction of the spacing)", ge=0, le=0.4),
    "velocity_noise": Param(float, "standard deviation of the initial velocities", ge=0),
    "seed": Param(int, "random seed", ge=0),
}

OBSERVABLES = {
    "momentum_change": "|P_end - P_0|",
    "internal_energy_fraction_final": "sum m e / E at the end (heat made from the blast's kinetic energy)",
}


class SphGasBuilder(SceneBuilder):
    name = "sph-gas"
    description = "2D SPH ideal gas with a hot disc (blast wave): the scene both engines express exactly"
    parameters = PARAMETERS
    observables_doc = OBSERVABLES

    def size_estimate(self, params: dict) -> tuple[float, float]:
        """n particles at spacing 1, pi h^2 neighbours each."""
        return float(params["n"]), math.pi * params["h"] ** 2

    def build(self, params: dict) -> Built:
        m = math.isqrt(params["n"])
        side = float(m)
        if side < 2.6 * params["h"]:
            raise InputError(f"n = {params['n']} gives a box of side {side:g}, too small for h = {params['h']:g}")
        rng = np.random.default_rng(params["seed"])
        i, j = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
        x = np.column_stack([i.ravel() + 0.5, j.ravel() + 0.5]) + rng.uniform(-1, 1, (m * m, 2)) * params["jitter"]
        v = rng.normal(scale=params["velocity_noise"], size=x.shape) if params["velocity_noise"] else np.zeros_like(x)
        v -= v.mean(axis=0)
        e = np.full(len(x), params["e0"])
        r = np.linalg.norm(x - side / 2.0, axis=1)
        e[r < params["blast_radius"]] *= params["blast"]
        eos_params = (("c0", params["c0"]), ("rho0", params["rho0"])) if params["eos"] == "tait" else ()
        sph = SmoothParticles(kernel="lucy", h=params["h"], eos=params["eos"], density="continuity",
                              eos_params=eos_params, viscosity=params["viscosity"],
                              conductivity=params["conductivity"])
        return Built(box=Box(lo=(0.0, 0.0), hi=(side, side), periodic=(True, True)),
                     particles=Particles.create(x, v, params["rho0"], density=params["rho0"], energy=e),
                     interactions=(sph,))

    def observables(self, scene, final, thermo: dict) -> dict:
        p = scene.particles
        mom = (final.v[:, :2] * p.masses[:, None]).sum(axis=0) - (p.velocities * p.masses[:, None]).sum(axis=0)
        return {"momentum_change": float(np.linalg.norm(mom)),
                "internal_energy_fraction_final": float(thermo["pe"][-1] / thermo["etotal"][-1])}

    def validation_report(self, ctx) -> ValidationReport:
        ref, lmp = ctx.check_runs("step_for_step_position")
        comparison_figure(ctx.figures_dir / "step_for_step.png", ctx.compare(ref, lmp)[1],
                          ("reference SPAM (fix sph scheme)", "LAMMPS SPH"))
        half = ctx.runs["lammps-half-dt"]
        p, s = ref.scene.parameters, ref.scene
        err = {name: r.summary["energy"]["max_abs_rel_error"] for name, r in (("ref", ref), ("lmp", lmp), ("half", half))}
        return ValidationReport(
            figures=[("Reference SPAM against LAMMPS's SPH package, frame by frame", "step_for_step.png")],
            notes=[f"n = {s.particles.n}, h = {p['h']:g}, alpha = {p['viscosity']:g}, D = {p['conductivity']:g}, "
                   f"dt = {s.run.dt:g}, {s.run.steps} steps.",
                   f"Energy error (max |dE|/E): reference {err['ref']:.3g}, LAMMPS {err['lmp']:.3g}; at dt/2 "
                   f"{err['half']:.3g}.",
                   f"Wall time: reference {ref.summary['wall_seconds']:.2f} s, LAMMPS {lmp.summary['wall_seconds']:.2f} s."],
            extra={"step_for_step": {k: ctx.compare(ref, lmp)[0][k] for k in ("max_position_difference",
                                                                               "max_velocity_difference",
                                                                               "max_column_difference")}})


BUILDER = SphGasBuilder()
