"""Heat conduction of a sinusoidal temperature in smooth particles at rest: a verification with an exact solution.

A periodic 2D box of nx x ny particles on a square lattice of spacing 1 (mass
rho0, density rho0 by the continuity equation), at rest, with internal energy
per unit mass e(x) = e0 + A sin(k x), k = 2 pi mode / nx.  Tait's equation of
state B((rho/rho0)^7 - 1) depends on rho alone and vanishes at rho0: with the
density uniform every pressure is exactly zero, no particle moves and the
density stays rho0, so the problem is pure diffusion of e (an ideal gas,
P = 0.4 rho e, would turn the temperature gradient into a pressure gradient and
move the gas).  The amplitude decays as exp(-lambda t):

* form "lammps" (LAMMPS's sph/heatconduction, ``conductivity`` = D, a diffusivity of e): lambda = D k^2;
* form "hoover" (paper IV.D, Q = -kappa grad T, T = e/c, ``conductivity`` = kappa): lambda = kappa k^2 / (rho c).

The discrete system's rate is a lattice sum (twoview.physics.heat_conduction),
which approaches the continuum one as M2^p (1 - C (k h)^2); the integrator's
per-step factor of the amplitude is known exactly too.  Both forms run on the
reference engine; the "lammps" form also on LAMMPS (sph/taitwater and
sph/heatconduction under pair_style hybrid/overlay); Hoover's form is refused there.
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis.decay import decay_rate, sine_amplitudes
from ..checks.measures import Measured, measurement, run_context
from ..errors import InputError
from ..physics import heat_conduction as hc
from ..plotting import decay_figure
from ..scene.builder import Analysis, Built, SceneBuilder, ValidationReport
from ..scene.model import Box, Particles, SmoothParticles
from ..scene.params import Param
from ..space import minimum_image

PARAMETERS = {
    "nx": Param(int, "lattice columns along the wave (box length L = nx, spacing 1)", ge=2),
    "ny": Param(int, "lattice rows across the wave (box height ny)", ge=2),
    "h": Param(float, "Lucy kernel range (the LAMMPS pair cutoff)", ge=1e-3),
    "rho0": Param(float, "density (= particle mass at spacing 1); Tait's reference density", gt=0),
    "e0": Param(float, "mean internal energy per unit mass", gt=0),
    "amplitude": Param(float, "amplitude A of the sinusoid in e (below e0: T = e/c stays positive)", gt=0),
    "mode": Param(int, "wavelengths across the box (k = 2 pi mode / nx)", ge=1),
    "form": Param(str, "heat flux: lammps (sph/heatconduction, diffusivity D of e) or hoover (Q = -kappa grad T)",
                  choices=hc.FORMS),
    "conductivity": Param(float, "D (form lammps) or kappa (form hoover)", gt=0),
    "heat_capacity": Param(float, "heat capacity c per unit mass, T = e/c (form hoover; a diffusivity of e is one "
                                  "of T, so the lammps form does not depend on it)", gt=0),
    "c0": Param(float, "Tait's sound speed (B = c0^2 rho0 / 7); no pressure acts, so it does not enter", gt=0),
}

OBSERVABLES = {
    "kh": "k h, the wavenumber in units of the kernel range",
    "decay_rate_exact": "the continuum rate: D k^2 (form lammps) or kappa k^2 / (rho0 c) (form hoover)",
    "decay_rate_lattice": "the exact rate of the discrete equations on the lattice, a lattice sum "
                          "(physics.heat_conduction.lattice_rate)",
    "decay_rate_discrete": "the rate the run's integrator shows for decay_rate_lattice: -ln G(lambda dt)/dt, G the "
                           "amplitude's exact factor per step (null when G is not in (0, 1))",
    "max_displacement": "largest |x - x0| of a particle at the end (minimum image): 0 when the gas stays at rest",
    "decay_rate": "measured: minus the slope of ln(amplitude) against time over the frames after the first step, "
                  "the amplitude the projection of e onto sin(k x) over the particles",
    "decay_rate_ratio": "decay_rate / decay_rate_exact",
    "amplitude_initial": "the projected amplitude at t = 0",
    "amplitude_final": "the projected amplitude in the last frame",
}


def wavenumber(params: dict) -> float:
    """k = 2 pi mode / L with L = nx (spacing 1)."""
    return 2.0 * math.pi * params["mode"] / params["nx"]


def exact_rates(params: dict) -> dict:
    """The continuum and lattice rates of the scene's parameters."""
    k = wavenumber(params)
    args = (params["form"], k)
    tail = (params["conductivity"], params["rho0"], params["heat_capacity"])
    return {"kh": k * params["h"], "decay_rate_exact": hc.continuum_rate(*args, *tail),
            "decay_rate_lattice": hc.lattice_rate(*args, params["h"], *tail)}


def observed_or_none(integrator: str, rate: float, dt: float) -> float | None:
    try:
        return hc.observed_rate(integrator, rate, dt)
    except InputError:
        return None


class HeatConductionBuilder(SceneBuilder):
    name = "heat-conduction"
    description = "a sinusoidal temperature decays in smooth particles at rest: both heat-flux forms against " \
                  "their exact rates"
    parameters = PARAMETERS
    observables_doc = OBSERVABLES

    def size_estimate(self, params: dict) -> tuple[float, float]:
        """nx ny particles at spacing 1, pi h^2 neighbours each."""
        return float(params["nx"]) * float(params["ny"]), math.pi * params["h"] ** 2

    def build(self, params: dict) -> Built:
        nx, ny, h = params["nx"], params["ny"], params["h"]
        for key, side in (("nx", nx), ("ny", ny)):
            if not side >= 2.0 * h:
                raise InputError(f"{key} = {side} gives a periodic box side of {side}, shorter than 2h = {2 * h:g}: a "
                                 "particle would meet two images of another")
        if not 2 * params["mode"] < nx:
            raise InputError(f"mode = {params['mode']} is not resolved by nx = {nx} lattice columns: it must be "
                             f"below nx/2 = {nx / 2:g}")
        if not params["amplitude"] < params["e0"]:
            raise InputError(f"amplitude = {params['amplitude']:g} must be below e0 = {params['e0']:g}, so that "
                             "the temperature e/c stays positive")
        i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
        x = np.column_stack([i.ravel() + 0.5, j.ravel() + 0.5])
        e = params["e0"] + params["amplitude"] * np.sin(wavenumber(params) * x[:, 0])
        sph = SmoothParticles(kernel="lucy", h=h, eos="tait", density="continuity",
                              eos_params=(("c0", params["c0"]), ("rho0", params["rho0"])),
                              conductivity=params["conductivity"], heat_flux=params["form"],
                              heat_capacity=params["heat_capacity"])
        return Built(box=Box(lo=(0.0, 0.0), hi=(float(nx), float(ny)), periodic=(True, True)),
                     particles=Particles.create(x, np.zeros_like(x), params["rho0"], density=params["rho0"],
                                                energy=e),
                     interactions=(sph,))

    def observables(self, scene, final, thermo: dict) -> dict:
        p = scene.parameters
        out = exact_rates(p)
        out["decay_rate_discrete"] = observed_or_none(scene.run.integrator, out["decay_rate_lattice"], scene.run.dt)
        dx = final.x[:, :2] - scene.particles.positions
        minimum_image(dx, scene.box.lengths, scene.box.periodic, out=dx)
        out["max_displacement"] = float(np.max(np.abs(dx)))
        return out

    def analyses(self) -> tuple[Analysis, ...]:
        return (Analysis("decay", decay_observables, "the measured decay rate of the sinusoid's amplitude "
                                                     "(twoview.analysis.decay)"),)

    def stability_theory(self, params: dict, integrator: str) -> float | None:
        return hc.largest_stable_dt(params["form"], integrator, params["h"], params["conductivity"], params["rho0"],
                                    params["heat_capacity"])

    def validation_report(self, ctx) -> ValidationReport:
        return _report(ctx)


BUILDER = HeatConductionBuilder()


def amplitude_series(scene, run_dir) -> tuple[np.ndarray, np.ndarray]:
    """(times (F,), amplitudes (F,)) of the run's frames."""
    steps, amps = sine_amplitudes(run_dir, wavenumber(scene.parameters))
    return steps * scene.run.dt, amps


def decay_observables(scene, run_dir) -> dict:
    """The measured rate: frames after the first step (fix sph's first step has its own factor, (1 - z/2)^2)."""
    t, a = amplitude_series(scene, run_dir)
    later = t > 0
    rate = decay_rate(t[later], a[later])
    exact = exact_rates(scene.parameters)["decay_rate_exact"]
    return {"decay_rate": rate, "decay_rate_ratio": None if rate is None else rate / exact,
            "amplitude_initial": float(a[0]), "amplitude_final": float(a[-1])}


def rate_context(run) -> dict:
    """The numbers the heat-conduction theories read: the run's parameters, dt, steps, its integrator and k h."""
    return {**run_context(run), "integrator": run.scene.run.integrator, "kh": wavenumber(run.scene.parameters)
            * run.scene.parameters["h"]}


@measurement("heat-conduction.decay_rate", "the measured decay rate of the sinusoid (summary.json's decay_rate) "
             "per run, with the run's integrator in its context")
def _m_decay_rate(ctx, runs):
    return [Measured(r.name, (r.summary.get("observables") or {}).get("decay_rate"), rate_context(r),
                     note=f"k h = {rate_context(r)['kh']:.4g}") for r in runs]


def smoothing_error(run) -> tuple[float, float] | None:
    """(k h, E - M2^p): E the measured rate over the continuum rate as the run's integrator shows it, M2^p its
    k -> 0 limit on the lattice, so that what is left is the kernel's smoothing error -M2^p C (k h)^2 + ..."""
    p, c = run.scene.parameters, rate_context(run)
    rate = (run.summary.get("observables") or {}).get("decay_rate")
    exact = observed_or_none(c["integrator"], exact_rates(p)["decay_rate_exact"], c["dt"])
    if rate is None or exact is None:
        return None
    return c["kh"], rate / exact - hc.lattice_factor(p["form"], p["h"])


@measurement("heat-conduction.smoothing_order", "least-squares slope of log |E - M2^p| against log (k h) over "
             "runs at several resolutions (E the measured over the continuum rate, M2^p its lattice limit)",
             runs="group")
def _m_smoothing_order(ctx, runs):
    pts = [smoothing_error(r) for r in runs]
    if any(q is None for q in pts) or len(pts) < 2:
        return [Measured(None, None, run_context(runs[0]), note="a run has no measured rate")]
    kh, err = (np.array(v) for v in zip(*pts))
    ok = np.all(err != 0) and len(set(kh)) == len(kh)
    slope = float(np.polyfit(np.log(kh), np.log(np.abs(err)), 1)[0]) if ok else None
    return [Measured(None, slope, run_context(runs[0]),
                     note="k h = " + ", ".join(f"{a:.3g}" for a in kh) + "; E - M2^p = "
                          + ", ".join(f"{b:.3e}" for b in err))]


def _g(v) -> str:
    return "none" if v is None else f"{v:.10g}"


def _report(ctx) -> ValidationReport:
    runs = [r for r in ctx.runs.values() if (r.summary.get("observables") or {}).get("decay_rate") is not None]
    panels: dict = {}
    rows = []
    for r in runs:
        p, obs = r.scene.parameters, r.summary["observables"]
        t, a = amplitude_series(r.scene, r.dir)
        key = f"nx = {p['nx']}, k h = {obs['kh']:.3g}"
        label = f"{p['form']} form, {r.summary['engine']} ({r.scene.run.integrator})"
        steps = np.rint(t / r.scene.run.dt)
        panels.setdefault(key, []).append({"label": label, "t": t, "a": a / a[0],
                                           "exact": np.exp(-obs["decay_rate_exact"] * t),
                                           "discrete": hc.amplitude_factors(r.scene.run.integrator,
                                                                            obs["decay_rate_lattice"],
                                                                            r.scene.run.dt, steps)})
        rows.append(f"{r.name}: measured {obs['decay_rate']:.10g}, discrete {_g(obs['decay_rate_discrete'])} "
                    f"(lattice {obs['decay_rate_lattice']:.10g}), continuum {obs['decay_rate_exact']:.10g}, "
                    f"ratio {obs['decay_rate_ratio']:.6f}; wall {r.summary['wall_seconds']:.2f} s")
    decay_figure(ctx.figures_dir / "decay.png", panels)
    return ValidationReport(
        figures=[("Amplitude of the sinusoid against time: measured (points) and the continuum decay "
                  "exp(-lambda t) (lines); below, the measured amplitude's deviation from the continuum decay "
                  "(solid) and from the discrete system's exact amplitudes (dotted), per resolution", "decay.png")],
        notes=["Decay rates per run: " + "; ".join(rows) + "."],
        extra={"decay_rates": {r.name: {k: r.summary["observables"][k] for k in
                                        ("kh", "decay_rate", "decay_rate_discrete", "decay_rate_lattice",
                                         "decay_rate_exact", "decay_rate_ratio")} for r in runs}})
