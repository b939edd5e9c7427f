"""Gravitational equilibration and collapse of a SPAM column (Hoover 2007, section VI, Fig. 10).

The continuum analogue of the md-column scene: smooth particles with P = rho^3 - rho^2 (stress-free density
1), Lucy's summation density with the self term, Hoover's surface energy kappa sum |grad rho|^2, gravity g
along -y and a mirror floor at y = 0.  The section gives no g, h, size or times; the choices here:

* **One continuum column at every resolution.**  The column's mass M (``column_mass``, 640) and g are fixed;
  n = 640 k^2 particles (640, 2560, 10240 for k = 1, 2, 4) sit on a centred rectangular lattice of 20 k
  particles a row and 32 k rows (640 is not a square: this is the lattice with exactly these counts whose
  spacings halve together), each of mass m = M / n, so m = 1 at n = 640 as in the paper.  The smoothing
  length is ``h_over_spacing`` (3, as in the paper's fluid problems) times the stress-free spacing
  s = sqrt(m).
* **Square when equilibrated.**  The column's width W is chosen so that the exact hydrostatic column of
  this mass per width is exactly W deep (twoview.physics.spam_column: rho(s) = (2 + sqrt(1 + 6 g s)) / 3 at
  depth s): W Int_0^W rho ds = M.  The rows start at the depths that carry their mass in that exact profile,
  so the equilibration only removes the discreteness (the surface and floor layers, the lattice).
* **g = 1/32** makes g W ~ 0.7: the density runs from 1 at the top to 1.44 at the floor, a mean compression
  of 1.25, the MD column's (Fig. 9: 100 rows settle to a height of about 80); the sound speed
  sqrt(3 rho^2 - 2 rho) runs from 1 to 1.8, and the sound crossing time of the width (~15) and the free-fall
  time sqrt(2 W / g) (~38) set the collapse times.
* **Surface energy.**  Hoover's Phi_s = kappa sum_i |grad_i rho_i|^2 with kappa = 1/10, in the paper's units
  (unit particle mass and stress-free spacing).  ``surface_tension`` is that kappa in particle units at every
  resolution: lengths in spacings s = sqrt(m), energies in units of m, so Phi_s = kappa m s^2 sum |grad rho|^2
  and the model's coefficient is kappa m^2 (the paper's 1/10 exactly at n = 640, where m = 1).  The term is
  then the same particle-scale regulariser at every size, with the same stiffness against dt; its surface
  tension, ~kappa m^2 / (m h) per unit length, falls in proportion to the spacing, as in the paper's own
  three runs (all at unit mass).  0 gives the string fluid.  (Keeping instead the continuum functional
  kappa Int rho |grad rho|^2 fixed makes the under-resolved surface 16 times stiffer per particle at
  n = 10240 than at 640: velocity Verlet's energy drift over the collapse grew from 0.3 % to 2 %.)
* **Floor.**  The MD column's mirror Phi = 50 dy^4 at s = 1, scaled as 50 / s^2 so that it stops the
  column at the same fraction of a spacing at every resolution.
* **Equilibration.**  For ``equilibration`` time units x is periodic with period W and the velocities are
  damped at the end of every step, v <- v sqrt(1 - dt / tau) (LAMMPS's fix temp/berendsen towards T = 0;
  kinetic energy decays as exp(-t / tau)), ``tau`` = 5, for 60 time units (12 tau: the velocities fall by
  e^-6).  Then the periodic boundary is released and the column collapses for ``collapse`` time units (30;
  0: stop after the equilibration): rarefaction waves from the new edges put the interior in tension near
  10 after the release and the column recompresses near 20 (Fig. 10's stages).
* **Timestep.**  dt = 0.05 s = 0.05 sqrt(m) (0.05 at n = 640): h / dt is the same at every resolution, as the sound speed
  is; RK4's energy error over the collapse is then 3e-6 (n = 640) and 1.6e-6 (2560), velocity Verlet's
  2.6e-3 and 1.4e-3.

The dumps carry rho and e on the reference engine; on LAMMPS (eam/alloy + meam/spline) rho is recomputed
from the positions (twoview.analysis.spam_column).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..analysis.spam_column import convergence, mask_overlap, run_measures, window_of
from ..checks.measures import Measured, measurement, run_context
from ..errors import InputError
from ..physics.spam_column import column_depth, mass_above
from ..plotting_spam_column import fig10_figure, hydrostatic_figure
from ..scene.builder import Analysis, Built, SceneBuilder, ValidationReport
from ..scene.model import Box, Gravity, KineticControl, LateralRelease, MirrorWall, Particles, SmoothParticles
from ..scene.params import Param
from .spam_free_expansion import adiabat_energy, summation_density

ROWS, PER_ROW, BASE = 32, 20, 640  # the lattice at k = 1: 32 rows of 20


def lattice_factor(n: int) -> int:
    """k with n = 640 k^2, or InputError."""
    k = math.isqrt(n // BASE) if n % BASE == 0 else 0
    if k < 1 or BASE * k * k != n:
        raise InputError(f"n = {n} is not 640 k^2 (640, 2560, 5760, 10240, ...): the column is a lattice of "
                         "20 k particles a row and 32 k rows")
    return k


def column_width(mass: float, g: float) -> float:
    """W such that the exact hydrostatic column of mass M / W per unit width is W deep: W mass_above(W) = M."""
    lo, hi = 0.0, math.sqrt(mass)  # rho >= 1 gives W^2 <= M
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if mid * mass_above(mid, g) < mass else (lo, mid)
        if hi - lo <= 1e-15 * hi:
            break
    return 0.5 * (lo + hi)


def geometry(params: dict) -> dict:
    k = lattice_factor(params["n"])
    m = params["column_mass"] / params["n"]
    width = column_width(params["column_mass"], params["g"])
    s = math.sqrt(m)
    return {"k": k, "rows": ROWS * k, "per_row": PER_ROW * k, "mass": m, "width": width, "spacing": s,
            "h": params["h_over_spacing"] * s, "kappa": params["surface_tension"] * m * m, "wall": 50.0 / (s * s)}


def lattice(params: dict) -> np.ndarray:
    """Row r (0 at the top) at the height whose depth carries the mass of rows 0 .. r - 1 plus half its own, in
    the exact hydrostatic profile; even rows at (i + 1/4) dx, odd rows shifted by half a spacing (a centred
    rectangular lattice)."""
    geo = geometry(params)
    nx, ny, w, g = geo["per_row"], geo["rows"], geo["width"], params["g"]
    row_mass = nx * geo["mass"] / w  # per unit width
    depth = np.array([column_depth((r + 0.5) * row_mass, g) for r in range(ny)])
    dx = w / nx
    y = w - depth  # the square column's top is at y = W
    i, r = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    x = (i + 0.25 + 0.5 * (r % 2)) * dx  # a quarter spacing from the periodic edges, none on them
    return np.column_stack([x.ravel(), y[r.ravel()]])


class SpamColumnBuilder(SceneBuilder):
    name = "spam-column"
    description = ("gravitational equilibration and collapse of a SPAM column, P = rho^3 - rho^2 with surface "
                   "energy (Hoover 2007, section VI, Fig. 10)")
    parameters = {
        "n": Param(int, "number of particles: 640 k^2 (640, 2560, 10240), 20 k a row, 32 k rows", ge=640),
        "column_mass": Param(float, "mass of the column (fixed at every resolution; particle mass = "
                             "column_mass / n)", gt=0),
        "g": Param(float, "gravity along -y", gt=0),
        "h_over_spacing": Param(float, "smoothing length over the stress-free spacing sqrt(m)", gt=1),
        "surface_tension": Param(float, "kappa of Hoover's surface energy kappa sum |grad rho|^2 in particle units "
                                 "(unit mass and spacing; the model's coefficient is kappa m^2); the paper: 0.1; 0: "
                                 "the string fluid", ge=0),
        "tau": Param(float, "damping time of the equilibration: K decays as exp(-t / tau)", gt=0),
        "equilibration": Param(float, "time with periodic x and damped velocities (0: released at once)", ge=0),
        "collapse": Param(float, "time after the lateral release (0: stop after the equilibration)", ge=0),
    }

    def derived_parameters(self, params: dict) -> dict:
        geo = geometry(params)
        return {"width": geo["width"], "particle_mass": geo["mass"], "h": geo["h"], "spacing": geo["spacing"],
                "lattice": f"{geo['per_row']} x {geo['rows']}", "kappa_model": geo["kappa"],
                "floor_coefficient": geo["wall"], "bottom_density": (2.0 + math.sqrt(1.0 + 6.0 * params["g"]
                                                                                     * geo["width"])) / 3.0}

    def size_estimate(self, params: dict) -> tuple[float, float]:
        """n particles, pi (h/s)^2 neighbours each at the stress-free spacing s, 1.5 times as many at the floor's
        density (at most 1.44 at the default g)."""
        return float(params["n"]), 1.5 * math.pi * params["h_over_spacing"] ** 2

    def build(self, params: dict) -> Built:
        if params["equilibration"] + params["collapse"] <= 0:
            raise InputError("equilibration + collapse must be positive: nothing to run")
        geo = geometry(params)
        w = geo["width"]
        periodic = params["equilibration"] > 0
        if periodic and not w > 2.0 * geo["h"]:
            raise InputError(f"column_mass = {params['column_mass']:g} at g = {params['g']:g} makes a column "
                             f"W = {w:.4g} wide, not wider than 2 h = {2 * geo['h']:.4g} (h_over_spacing = "
                             f"{params['h_over_spacing']:g}): a particle would meet its own periodic image; choose g, "
                             "column_mass and h_over_spacing for a column wider than 2 h")
        x = lattice(params)
        box = Box(lo=(0.0, -1.0), hi=(w, 1.5 * w + 4.0 * geo["h"]), periodic=(periodic, False))
        sph = SmoothParticles(kernel="lucy", h=geo["h"], eos="cubic", density="summation",
                              surface_tension=geo["kappa"])
        rho = summation_density(x, np.full(len(x), geo["mass"]), box, "lucy", geo["h"])
        return Built(box=box, particles=Particles.create(x, np.zeros_like(x), geo["mass"], density=rho,
                                                         energy=adiabat_energy("cubic", rho)),
                     interactions=(sph,), fields=(Gravity(params["g"]),), walls=(MirrorWall(geo["wall"], 4, 0.0),))

    def controls(self, params: dict, dt: float) -> tuple:
        if params["equilibration"] <= 0:
            return ()
        until = round(params["equilibration"] / dt)
        return (KineticControl(kT=0.0, mode="relax", tau=params["tau"], until_step=until),
                LateralRelease(at_step=until))

    observables_doc = {
        "hydrostatic_max_deviation": "max |rho - rho_exact| over the bulk of the equilibrated column (2 h from its "
                                     "top and floor), rho_exact the hydrostatic density at the particle's mass "
                                     "coordinate (twoview.analysis.spam_column)",
        "hydrostatic_rms_deviation": "the rms of the same",
        "equilibrated_top": "height of the highest particle at the release (the exact column is W high)",
        "residual_kinetic_energy": "kinetic energy left at the end of the damping",
        "tensile_fraction_0": "area fraction of the material in tension (interpolated P < 0) at the release",
        "tensile_fraction_10": "the same 10 time units after the release",
        "tensile_fraction_20": "the same 20 time units after the release",
        "clumped_fraction_0": "fraction of particles whose third-nearest neighbour is more than 1.5 times as far "
                              "as the nearest (0 on a compact packing, ~1 for pairs and strings) at the release",
        "clumped_fraction_20": "the same 20 time units after the release",
        "string_anisotropy_final": "mean neighbour anisotropy 1 - lambda_min / lambda_max at the end (0 compact, "
                                   "1 strings one particle thick)",
    }

    def analyses(self) -> tuple[Analysis, ...]:
        return (Analysis("spam-column", column_observables, "the equilibrated column against the exact "
                         "hydrostatic profile, tensile area fractions, string measure (twoview.analysis.spam_column)"),)

    def validation_report(self, ctx) -> ValidationReport:
        return _report(ctx)

    def default_dt(self, params: dict) -> float:
        """0.05 at n = 640, proportional to the spacing (the sound speed is the same at every resolution)."""
        return 0.05 * geometry(params)["spacing"]

    def default_time(self, params: dict) -> float:
        return params["equilibration"] + params["collapse"]


def _finite(v):
    return None if v is None or not math.isfinite(v) else float(v)


def column_observables(scene, run_dir) -> dict:
    m = run_measures(scene, run_dir)
    h = m["hydrostatics"]
    out = {"hydrostatic_max_deviation": _finite(h["max_abs"]) if h["available"] else None,
           "hydrostatic_rms_deviation": _finite(h["rms"]) if h["available"] else None,
           "equilibrated_top": h["top"] if h["available"] else None,
           "residual_kinetic_energy": h["kinetic_energy"] if h["available"] else None,
           "string_anisotropy_final": _finite(m["strings"]["mean_anisotropy"])}
    for d, t, f, c in zip((0, 10, 20), m["stage_times"], m["tensile_fraction"], m["clumped_fraction"]):
        out[f"tensile_fraction_{d}"] = _finite(f)
        if d != 10:
            out[f"clumped_fraction_{d}"] = _finite(c)
    return out


BUILDER = SpamColumnBuilder()


def _measures(ctx, run):
    return ctx.memo(("spam-column", run.name), lambda: run_measures(run.scene, run.dir))


@measurement("spam-column.tensile_overlap", "overlap (Jaccard index) of the tensile regions of successive sizes "
             "(the runs sorted by n) on the common grid, at stage k (0: the release, 1: 10 later, 2: 20 later); "
             "one item per pair", runs="group", stage=(int, 2), region=(str, "tensile"))
def _m_tensile_overlap(ctx, runs, stage=2, region="tensile"):
    if region not in ("tensile", "positive", "inside"):
        raise InputError(f"spam-column.tensile_overlap: region must be tensile, positive or inside, not {region!r}")
    runs = sorted(runs, key=lambda r: r.scene.particles.n)
    out = []
    for a, b in zip(runs[:-1], runs[1:]):
        ma, mb = _measures(ctx, a)["maps"], _measures(ctx, b)["maps"]
        if stage >= min(len(ma), len(mb)):
            out.append(Measured(f"n = {a.scene.particles.n} vs {b.scene.particles.n}", None, run_context(b),
                                note=f"no stage {stage} in these runs"))
            continue
        value = mask_overlap(ma[stage][3][region], mb[stage][3][region])
        out.append(Measured(f"n = {a.scene.particles.n} vs {b.scene.particles.n}", value, run_context(b),
                            note=f"t = {ma[stage][0]:g}"))
    return out


def column_figures(measures: dict, folder: Path) -> list[tuple[str, str]]:
    sizes = sorted(measures)
    any_scene = measures[sizes[0]]["scene"]
    panels = {str(n): measures[n]["maps"] for n in sizes}
    k = min(len(p) for p in panels.values())
    fig10_figure(folder / "fig10.png", {n: p[:k] for n, p in panels.items()}, window_of(any_scene),
                 title="SPAM column: pressure at the release and 10, 20 later (positive pressure shaded)")
    out = [("Fig. 10 analogue: the columns at the release and two stages of the collapse, coloured by pressure, "
            "the positive-pressure regions shaded", "fig10.png")]
    curves = {str(n): measures[n]["hydrostatics"]["curve"] for n in sizes
              if measures[n]["hydrostatics"]["available"]}
    if curves:
        hydrostatic_figure(folder / "hydrostatic.png", curves)
        out.append(("The equilibrated columns' densities against the exact hydrostatic profile, in the mass "
                    "coordinate (bulk points solid)", "hydrostatic.png"))
    return out


def _sizes(ctx, engine: str) -> dict:
    return {r.scene.particles.n: r for name, r in ctx.runs.items()
            if name.startswith(f"{engine}-") and name[len(engine) + 1:].isdigit()}


def _report(ctx) -> ValidationReport:
    from ..plotting import comparison_figure
    figures, notes, extra = [], [], {}
    p = next(iter(ctx.runs.values())).scene.parameters
    geo = geometry(p)
    notes.append(f"Column: mass {p['column_mass']:g}, g = {p['g']:g}, equilibrated width = depth W = "
                 f"{geo['width']:.4f}, h = {p['h_over_spacing']:g} sqrt(m), kappa = {p['surface_tension']:g} "
                 f"(the paper's, in particle units), damping tau = {p['tau']:g} for {p['equilibration']:g}, then "
                 f"{p['collapse']:g} of collapse; dt = 0.05 sqrt(m).")
    for engine in ("reference", "lammps"):
        sizes = _sizes(ctx, engine)
        if not sizes:
            continue
        measures = {n: {**_measures(ctx, r), "scene": r.scene} for n, r in sorted(sizes.items())}
        if engine == "reference" or not figures:
            for cap, name in column_figures(measures, ctx.figures_dir):
                new = name.replace(".png", f"-{engine}.png")
                (ctx.figures_dir / name).rename(ctx.figures_dir / new)
                figures.append((f"{cap} ({engine})", new))
        rows = []
        for n, r in sorted(sizes.items()):
            obs = r.summary.get("observables") or {}
            rows.append(f"n = {n}: bulk hydrostatic deviation rms {obs.get('hydrostatic_rms_deviation') or float('nan'):.4f}"
                        f", max {obs.get('hydrostatic_max_deviation') or float('nan'):.4f}, "
                        f"tensile fractions " + ", ".join(f"{obs.get(f'tensile_fraction_{d}') or 0:.3f}"
                                                          for d in (0, 10, 20))
                        + f", wall {r.summary['wall_seconds']:.0f} s ({r.summary['integrator']})")
        notes.append(f"{engine}: " + "; ".join(rows) + ".")
        conv = convergence(measures)
        if conv:
            notes.append(f"{engine}, tensile-region overlap of successive sizes: " + "; ".join(
                f"{c['sizes'][0]}/{c['sizes'][1]} at t = {c['time']:g}: {c['tensile_overlap']:.3f}" for c in conv) + ".")
        extra[engine] = {"wall_seconds": {str(n): r.summary["wall_seconds"] for n, r in sizes.items()},
                         "observables": {str(n): r.summary.get("observables") for n, r in sizes.items()},
                         "convergence": conv}
    for n in sorted({r.scene.particles.n for r in ctx.runs.values()}):
        by_kappa = {r.scene.parameters["surface_tension"]: r for name, r in ctx.runs.items()
                    if r.scene.particles.n == n and r.summary["engine"] == "lammps"
                    and name.split("-")[0] in ("lammps", "strings", "strong")}
        if len(by_kappa) < 2:
            continue
        cells = {k: ((r.summary.get("observables") or {}).get("clumped_fraction_0"),
                     (r.summary.get("observables") or {}).get("clumped_fraction_20")) for k, r in sorted(by_kappa.items())}
        fmt = lambda v: "n/a" if v is None else f"{v:.3f}"  # noqa: E731
        notes.append(f"Pairs and strings (fraction of particles whose third neighbour is > 1.5 x as far as the "
                     f"first), n = {n}, LAMMPS: " + "; ".join(f"kappa = {k:g}: {fmt(a)} at the release, {fmt(b)} "
                                                             "20 later" for k, (a, b) in cells.items())
                     + ". The surface energy does not remove the strings: it adds pairs and chains (a coincident "
                     "pair adds nothing to each other's kernel gradient, w'(0) = 0).")
        extra.setdefault("clumping", {})[str(n)] = {f"{k:g}": v for k, v in cells.items()}
    if "short-reference" in ctx.runs and "short-lammps" in ctx.runs:
        a, b = ctx.runs["short-reference"], ctx.runs["short-lammps"]
        series = ctx.compare(a, b)[1]
        release = a.scene.parameters["equilibration"]
        comparison_figure(ctx.figures_dir / "step_for_step.png", series, ("reference/verlet", "lammps/verlet"),
                          events=[(release, f"release, t = {release:g}")])
        figures.append((_step_for_step_caption(series, release), "step_for_step.png"))
    return ValidationReport(figures=figures, notes=notes, extra=extra)


def _step_for_step_caption(series: dict, release: float) -> str:
    """The caption of the step-for-step figure, with the energy difference's jump at the release measured."""
    t, de = np.asarray(series["thermo_time"], float), np.asarray(series["energy_difference"], float)
    t_pos = np.asarray(series["frame_time"], float)
    dx = np.asarray(series["position_difference"], float)
    text = "Step for step with the surface energy on: 20 damped steps, the release (dashed), 30 free steps."
    before, after = de[t < release - 1e-9], de[t > release + 1e-9]
    if before.size and after.size:
        moved = dx[t_pos > release].max() if (t_pos > release).any() else 0.0
        text += (f" The energy difference jumps at the release from {before.max():.2g} to {after[-1]:.3g} and stays "
                 f"there (it varies by {np.ptp(after):.1g} over the free steps) while the positions keep agreeing "
                 f"(max |dx| {moved:.1g}): two energy accounts, not a drift. The reference integrates each particle's "
                 "internal energy e, which keeps its value when the particles at the new edges lose their neighbours "
                 "across the cut; LAMMPS's energy holds the adiabat sum m (rho - 1)^2 / 2 of the densities, which "
                 "change there at once (without the surface energy the reference's total is continuous at the "
                 "release and LAMMPS's drops by the jump). LAMMPS writes its row of the release step before its "
                 "change_box, so its part of the jump shows one step later. Before the release the two accounts "
                 "part slowly under the damping.")
    return text
