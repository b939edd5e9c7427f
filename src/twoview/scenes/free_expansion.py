"""Free expansion of the Lucy fluid (Hoover 2007, section III, Figs. 5-7).

A 2D gas of Lucy particles (pair potential phi = Lucy's weight, range h = 3,
unit mass) fills one square of a periodic 2 x 2 cell at density rho0 = 4 and
expands into the other three.  Particles start on a square lattice of spacing
1/sqrt(rho0) (n must be a perfect square), quiescent: random velocities with
zero total momentum, scaled so that E/N equals ``energy_per_particle`` (2,
the paper's value) exactly for the configuration actually built.  The
compensating K/N is reported.

Mean-field (paper): P = rho^2/2, Phi/N = rho/2, so rho 4 -> 1 takes
K/N 0 -> 3/2 and Phi/N 2 -> 1/2.  The default duration is two sound-traversal
times of the box, L/c with the mean-field adiabatic sound speed
c^2 = dP/drho|_S = rho + 2T at the final state (rho = rho0/4, T = E/N - rho/2):
c = 2 and t = 128 for the paper's n = 16384.

Validation (validation/free-expansion.toml): the E/N = 2 start, Verlet's order,
RK4 against Verlet, the plateau against the random-phase approximation, step
for step against LAMMPS, the exponential growth of the engines' difference,
and the engines' agreement within their fluctuations.
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis.entropy import entropy_series
from ..analysis.fields import fields_at_times
from ..analysis.lyapunov import growth_rate
from ..analysis.partition import partition_from_thermo
from ..analysis.tradeoff import advice, pareto_front, summary_row
from ..checks.measures import Measured, measurement, partition, run_context
from ..errors import InputError
from ..physics.lucy_fluid import expanded_rpa_partition, mean_field_partition
from ..physics.potentials import Lucy
from ..plotting import (comparison_figure, divergence_figure, entropy_compare_figure, pareto_figure,
                        partition_compare_figure)
from ..plotting_fields import fig6_figure
from ..scene.builder import Built, SceneBuilder, ValidationReport
from ..scene.model import Box, PairPotential, Particles
from ..scene.params import Param


def _square(n: int) -> str | None:
    m = math.isqrt(n)
    return None if m * m == n else f"must be a perfect square (the gas fills a square lattice), got {n}; " \
                                   f"nearest: {m * m} or {(m + 1) ** 2}"


def geometry(params: dict) -> tuple[int, float, float]:
    """(lattice points per side m, lattice spacing a, box side L = 2 m a)."""
    m = math.isqrt(params["n"])
    a = 1.0 / math.sqrt(params["rho0"])
    return m, a, 2.0 * m * a


def sound_speed(params: dict) -> float:
    """Mean-field adiabatic sound speed of the expanded state: c^2 = rho + 2T, rho = rho0/4, T = E/N - rho/2."""
    rho = params["rho0"] / 4.0
    temp = params["energy_per_particle"] - rho / 2.0
    if not temp > 0:
        raise InputError(f"energy_per_particle = {params['energy_per_particle']:g} is not above rho0/8 = "
                         f"{rho / 2:g}, the mean-field Phi/N of the expanded state: its temperature would not be "
                         "positive; raise energy_per_particle or lower rho0")
    return math.sqrt(rho + 2.0 * temp)


def lattice_energy(m: int, a: float, potential: Lucy) -> float:
    """Total potential energy of the filled m x m square lattice of spacing a, summed by lattice displacement.

    A displacement (p, q) lattice steps joins (m - |p|)(m - |q|) ordered pairs of the block, so
    Phi = 1/2 sum over (p, q) != 0 of (m - |p|)(m - |q|) phi(a |(p, q)|): no neighbour search.  Exact for the
    block in its 2 m a periodic box as long as no pair interacts across the boundary, i.e. (m + 1) a >= h,
    which the box's side >= 4 h guarantees.
    """
    k = min(m - 1, int(potential.cutoff // a) + 1)
    p, q = np.meshgrid(np.arange(-k, k + 1), np.arange(-k, k + 1), indexing="ij")
    r = a * np.hypot(p, q)
    near = (r > 0.0) & (r < potential.cutoff)
    count = (m - np.abs(p[near])) * (m - np.abs(q[near]))
    return 0.5 * float(np.sum(count * potential.energy(r[near])))


def lattice_state(params: dict) -> tuple[np.ndarray, np.ndarray, float]:
    """(positions (N, 2), compensating velocities (N, 2), box side) of the filled square at E/N exactly."""
    m, a, side = geometry(params)
    h = params["h"]
    if side < 4.0 * h:
        raise InputError(f"n = {params['n']} gives a box of side {side:g}, less than 4 h = {4 * h:g}: "
                         "use more particles or a smaller h")
    i, j = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
    x = np.column_stack([(i.ravel() + 0.5) * a, (j.ravel() + 0.5) * a])
    n = len(x)
    phi = lattice_energy(m, a, Lucy(h=h, dim=2))
    ke = params["energy_per_particle"] * n - phi
    if ke <= 0:
        raise InputError(f"energy_per_particle = {params['energy_per_particle']:g} is below the lattice's own "
                         f"Phi/N = {phi / n:.6g}: no kinetic energy can make up the difference")
    rng = np.random.default_rng(params["seed"])
    v = rng.normal(size=(n, 2))
    v -= v.mean(axis=0)
    v *= math.sqrt(ke / (0.5 * np.sum(v * v)))
    return x, v, side


class FreeExpansionBuilder(SceneBuilder):
    name = "free-expansion"
    description = "2D Lucy fluid expanding from one square of a 2x2 periodic cell (Hoover 2007, section III, Figs. 5-7)"
    parameters = {
        "n": Param(int, "number of particles (a perfect square; the paper: 16384)", ge=4, check=_square),
        "h": Param(float, "range of Lucy's potential", ge=1e-3),
        "rho0": Param(float, "initial density of the filled square", gt=0),
        "energy_per_particle": Param(float, "E/N of the initial state", gt=0),
        "seed": Param(int, "random seed of the compensating velocities", ge=0),
    }
    observables_doc = {
        "compensating_ke_per_particle": "K/N at t = 0, the kinetic energy that brings E/N to its target",
        "initial_pe_per_particle": "Phi/N at t = 0 of the lattice actually built",
        "ke_per_particle_plateau": "mean K/N over the last quarter of the run",
        "pe_per_particle_plateau": "mean Phi/N over the last quarter of the run",
        "ke_per_particle_plateau_std": "standard deviation of K/N over the last quarter",
        "sound_traversal_time": "L/c, the box side over the mean-field sound speed at the final state",
    }
    stability_steps = 400

    def size_estimate(self, params: dict) -> tuple[float, float]:
        """n particles, pi h^2 rho0 neighbours each in the filled square."""
        return float(params["n"]), math.pi * params["h"] ** 2 * params["rho0"]

    def build(self, params: dict) -> Built:
        x, v, side = lattice_state(params)
        h = params["h"]
        return Built(box=Box(lo=(0.0, 0.0), hi=(side, side), periodic=(True, True)),
                     particles=Particles.create(x, v, 1.0),
                     interactions=(PairPotential(name="lucy", params=(("h", h), ("dim", 2)), cutoff=h),))

    def default_time(self, params: dict) -> float:
        """Two sound-traversal times of the box."""
        return 2.0 * geometry(params)[2] / sound_speed(params)

    def suggested_horizon(self, params: dict) -> float:
        """The Lucy fluid separates at a Lyapunov rate of about 0.3-0.35 per unit time (measured by validate
        free-expansion), so by t = 10 a difference has grown only ~30-fold."""
        return 10.0

    def observables(self, scene, final, thermo: dict) -> dict:
        part = partition_from_thermo(thermo, scene.particles.n)
        pl = part["plateau"]
        return {
            "compensating_ke_per_particle": float(part["ke_per_particle"][0]),
            "initial_pe_per_particle": float(part["pe_per_particle"][0]),
            "ke_per_particle_plateau": pl["ke_per_particle"]["mean"],
            "pe_per_particle_plateau": pl["pe_per_particle"]["mean"],
            "ke_per_particle_plateau_std": pl["ke_per_particle"]["std"],
            "sound_traversal_time": geometry(scene.parameters)[2] / sound_speed(scene.parameters),
        }

    def validation_report(self, ctx) -> ValidationReport:
        report = _report(ctx)
        add_error_split(ctx, report)
        add_entropy_sizes(ctx, report)
        return report


BUILDER = FreeExpansionBuilder()


def entropies(ctx, run) -> dict:
    """The entropy series of a run (cached)."""
    return ctx.memo(("entropy", run.name), lambda: entropy_series(run.dir, run.scene.parameters["h"]))


@measurement("free_expansion.entropy_difference", "max over common frames of |S_a(t) - S_b(t)|/N of the "
             "particle-based entropy of two runs; context sigma: sqrt(s_a^2 + s_b^2) of their spreads over the last "
             "quarter of the frames", runs="two")
def _m_entropy_difference(ctx, runs):
    a, b = runs
    ea, eb = entropies(ctx, a), entropies(ctx, b)
    common = min(len(ea["time"]), len(eb["time"]))
    tail = slice(int(0.75 * common), common)
    diff = np.abs(ea["particle"][:common] - eb["particle"][:common])
    sigma = float(np.hypot(np.std(ea["particle"][tail]), np.std(eb["particle"][tail])))
    return [Measured(None, float(diff.max()), {**run_context(a), "sigma": sigma}, note=f"{common} frames")]


def _report(ctx) -> ValidationReport:
    fig = ctx.figures_dir
    main = {name: ctx.runs[name] for name in ("reference-rk4", "reference-verlet", "lammps-exact", "lammps-table")}
    rk4 = main["reference-rk4"]
    p, n = rk4.scene.parameters, rk4.scene.particles.n
    rpa = expanded_rpa_partition(p["rho0"], p["energy_per_particle"], p["h"])
    mf = mean_field_partition(p["rho0"] / 4.0, p["energy_per_particle"])
    parts = {name: partition(ctx, r) for name, r in main.items()}
    partition_compare_figure(fig / "partition.png", parts, rpa, mf)
    entropy_compare_figure(fig / "entropy.png", {name: entropies(ctx, main[name])
                                                 for name in ("reference-rk4", "lammps-exact")})
    long_exact = ctx.compare(main["reference-verlet"], main["lammps-exact"])[1]
    long_table = ctx.compare(main["reference-verlet"], main["lammps-table"])[1]
    fit = growth_rate(long_exact["frame_time"], long_exact["position_difference"], lo=1e-12)
    fit_tab = growth_rate(long_table["frame_time"], long_table["position_difference"], lo=1e-12)
    lm = main["lammps-table"].scene.lammps
    divergence_figure(fig / "divergence.png",
                      {"exact potential": (long_exact["frame_time"], long_exact["position_difference"]),
                       f"{lm.table_points}-point {lm.table_style} table": (long_table["frame_time"],
                                                                             long_table["position_difference"])},
                      fit, title="reference Verlet against LAMMPS fix nve: max |dx| against time")
    sa, sb = ctx.check_runs("step_for_step_position_difference")
    rec_s, ser_s = ctx.compare(sa, sb)
    rec_t, _ = ctx.compare(sa, ctx.runs["short-lammps-table"])
    k = sa.scene.run.steps
    comparison_figure(fig / "step_for_step.png", ser_s, ("reference/verlet", f"lammps/verlet exact, first {k} steps"))
    f = fields_at_times(main["lammps-exact"].dir, h=p["h"])
    first = f["fields"][f["frames"][0]]
    fig6_figure(fig / "fig6.png", first["xg"], first["yg"], np.stack([f["fields"][i]["rho"] for i in f["frames"]]),
                np.stack([f["fields"][i]["ke"] for i in f["frames"]]), f["times"])
    rows = [summary_row(r.summary, integrator=r.summary["integrator"] + (" (table)" if "table" in name else ""))
            for name, r in ctx.runs.items() if not name.startswith("short")]
    key = "max_abs_rel_error"
    pareto_figure(fig / "speed_accuracy.png", rows, {key: [rows[i] for i in pareto_front(rows, key)]}, {},
                  keys=((key, "energy error"),), title="Energy error against cost: the runs of this validation")
    summ = {name: r.summary for name, r in main.items()}
    tab = summ["lammps-table"].get("potential", {}).get("force_error")
    tab0 = tab[0] if isinstance(tab, list) else {}
    obs = summ["reference-rk4"]["observables"]
    notes = [
        f"n = {n}, dt = {rk4.scene.run.dt:g}, t = {rk4.scene.run.time:g} (two sound-traversal times, "
        f"{rk4.scene.run.steps} steps).",
        f"Compensating kinetic energy K/N at t = 0: {obs['compensating_ke_per_particle']:.6g} (the lattice's Phi/N is "
        f"{obs['initial_pe_per_particle']:.6g}: surface and the missing self term w(0) both lower it below the "
        "mean-field 2).",
        f"Plateau K/N (reference RK4): {parts['reference-rk4']['plateau']['ke_per_particle']['mean']:.5g}; "
        f"RPA {rpa['ke_per_particle']:.5g}; the paper's mean-field 3/2.",
        (f"Lyapunov growth rate of the reference/LAMMPS difference: {fit['rate']:.4g} per unit time (R^2 "
         f"{fit['r2']:.3f}, {fit['decades']:.1f} decades)" + (f"; with the table: {fit_tab['rate']:.4g}" if fit_tab
                                                              else "") + "." if fit
         else "No exponential growth window was found."),
        f"Tabulation ({lm.table_points}-point {lm.table_style} {lm.table_spacing} table): max |dF|/rms|F| "
        f"= {tab0.get('force_max_rel_error', float('nan')):.3g} at step {tab0.get('step')}; after {k} steps the "
        f"table run differs from the reference by {rec_t['max_position_difference']:.3g} against "
        f"{rec_s['max_position_difference']:.3g} for the exact potential: the difference is tabulation error.",
        f"Energy error (max |dE|/E): reference RK4 {summ['reference-rk4']['energy']['max_abs_rel_error']:.3g}, "
        f"reference Verlet {summ['reference-verlet']['energy']['max_abs_rel_error']:.3g}, LAMMPS Verlet "
        f"{summ['lammps-exact']['energy']['max_abs_rel_error']:.3g} (exact), "
        f"{summ['lammps-table']['energy']['max_abs_rel_error']:.3g} (table).",
        f"Wall time: reference RK4 {summ['reference-rk4']['wall_seconds']:.1f} s, reference Verlet "
        f"{summ['reference-verlet']['wall_seconds']:.1f} s, LAMMPS exact {summ['lammps-exact']['wall_seconds']:.1f} s, "
        f"LAMMPS table {summ['lammps-table']['wall_seconds']:.1f} s.",
    ]
    return ValidationReport(
        figures=[("Energy partition K/N and Phi/N against time, all runs; dashed: RPA, dotted: mean field",
                  "partition.png"),
                 ("Entropy S/N - S(0)/N against time (Fig. 7 analogue): particle-based, cell-based, total-KE variant",
                  "entropy.png"),
                 ("Fig. 6 analogue (LAMMPS, exact potential): black above, white below the average density (top) and "
                  "kinetic energy (bottom), over two sound-traversal times", "fig6.png"),
                 ("Growth of the reference/LAMMPS difference: exact potential and table (Lyapunov instability)",
                  "divergence.png"),
                 (f"Step for step over the first {k} steps, exact potential", "step_for_step.png"),
                 ("Speed against accuracy: energy error against force evaluations", "speed_accuracy.png")],
        notes=notes,
        advice=advice(rows, key, "energy error") + [
            "RK4's observed order on this fluid is below 4 (Lucy's force has a discontinuous second derivative at "
            "r = h): run `twoview study timestep free-expansion` for the full trade and its RK4/Verlet crossover"],
        extra={"lyapunov": {"exact": fit, "table": fit_tab}, "rpa": rpa, "mean_field": mf,
               "plateau": {name: part["plateau"] for name, part in parts.items()},
               "step_for_step": {"exact": rec_s["max_position_difference"], "table": rec_t["max_position_difference"]},
               "fields": f["times"].tolist()})


# --- Hoover's claims about Figs. 6 and 7 as measurements -----------------------------------------------------

def _homogeneity(ctx, run, which: str, grid: int) -> tuple[dict, float]:
    """(field_homogeneity of the run's first or last frame, its time), cached."""
    from ..analysis.homogeneity import field_homogeneity  # numbers for the checks only
    from ..trajio import iter_frames, last_frame

    def compute():
        path = run.dir / "traj.dump"
        fr = next(iter_frames(path)) if which == "first" else last_frame(path)
        return field_homogeneity(fr.x, fr.v, 1.0, fr.lo, fr.hi, run.scene.parameters["h"], grid), \
            fr.step * run.scene.run.dt
    return ctx.memo(("homogeneity", run.name, which, grid), compute)


@measurement("free_expansion.field_homogeneity", "ratio of the relative variance var/mean^2 of a smooth-particle "
             "field (field = rho or ke, on a grid x grid grid, Lucy smoothing of range h) in the first or last frame "
             "(at = first | last) to that of fully mixed states of the same particles (positions uniform, "
             "velocities dealt out at random; twoview.analysis.homogeneity); 1 is particle noise; context sigma: "
             "the mixed states' relative spread", field=(str, ...), at=(str, "last"), grid=(int, 64))
def _m_field_homogeneity(ctx, runs, field, at="last", grid=64):
    if field not in ("rho", "ke") or at not in ("first", "last"):
        raise InputError(f"free_expansion.field_homogeneity: field must be rho or ke and at first or last, "
                         f"got field = {field!r}, at = {at!r}")
    out = []
    for r in runs:
        res, t = _homogeneity(ctx, r, at, grid)
        t_s = r.summary["observables"].get("sound_traversal_time") or float("nan")
        out.append(Measured(r.name, res[field]["ratio"], {**run_context(r), "sigma": res[field]["ratio_sigma"]},
                            note=f"t = {t:g} ({t / t_s:.2f} sound-traversal times); frame {res[field]['value']:.4g}, "
                                 f"mixed {res[field]['mixed_mean']:.4g} +- {res[field]['mixed_std']:.2g}"))
    return out


def _window_rise(ctx, run, fraction: float) -> dict:
    """Rises of the particle and total-K entropy estimators from t = 0 to the last frame at t <= fraction * time."""
    e = entropies(ctx, run)
    inside = np.flatnonzero(e["time"] <= fraction * run.scene.run.time + 1e-9)
    k = int(inside[-1]) if inside.size else 0
    return {"particle": float(e["particle"][k] - e["particle"][0]), "total_ke": float(e["total_ke"][k] -
                                                                                      e["total_ke"][0]),
            "time": float(e["time"][k])}


@measurement("free_expansion.adiabatic_entropy_rise", "the particle-based entropy's rise S(t_w)/N - S(0)/N over "
             "the total-K variant's, t_w the last frame at t <= fraction * the run's duration (the expansion before "
             "its fronts meet across the periodic boundary); the total-K variant's own rise is the item's context "
             "value total_ke_rise; quantity = total_ke gives that rise itself", fraction=(float, 0.05),
             quantity=(str, "ratio"))
def _m_adiabatic_entropy_rise(ctx, runs, fraction=0.05, quantity="ratio"):
    if quantity not in ("ratio", "total_ke"):
        raise InputError(f"free_expansion.adiabatic_entropy_rise: quantity must be ratio or total_ke, got {quantity!r}")
    out = []
    for r in runs:
        w = _window_rise(ctx, r, fraction)
        ratio = w["particle"] / w["total_ke"] if w["total_ke"] > 0 else float("nan")
        out.append(Measured(r.name, ratio if quantity == "ratio" else w["total_ke"],
                            {**run_context(r), "total_ke_rise": w["total_ke"]},
                            note=f"t_w = {w['time']:g}: particle {w['particle']:.4g}, total-K {w['total_ke']:.4g}"))
    return out


def entropy_increase_parts(ctx, run) -> dict:
    """The final particle-entropy increase (mean over the last quarter of the frames) beside its expected parts."""
    from ..analysis.entropy import expected_entropy_increase

    e = entropies(ctx, run)
    tail = slice(int(0.75 * len(e["time"])), None)
    obs, p = run.summary["observables"], run.scene.parameters
    parts = expected_entropy_increase(obs["compensating_ke_per_particle"], obs["ke_per_particle_plateau"],
                                      p["rho0"], p["rho0"] / 4.0, p["h"])
    measured = {k: float(np.mean(e[k][tail]) - e[k][0]) for k in ("particle", "cell", "total_ke")}
    return {"measured": measured, "expected": parts}


@measurement("free_expansion.entropy_increase_minus_expected", "the particle-based entropy's final increase "
             "(mean over the last quarter of the frames) minus its expected value for uniform states: ln 4 + "
             "ln(T_f/T_0) (T = K/N: the compensating K/N at the start, the plateau's at the end) + the estimator's "
             "self-term and sampling-bias changes (twoview.analysis.entropy.expected_entropy_increase)")
def _m_entropy_increase(ctx, runs):
    out = []
    for r in runs:
        d = entropy_increase_parts(ctx, r)
        out.append(Measured(r.name, d["measured"]["particle"] - d["expected"]["total"], run_context(r),
                            note=f"measured {d['measured']['particle']:.4g}, expected {d['expected']['total']:.4g} "
                                 f"(ln 4 = {d['expected']['ideal']:.4g}, heating {d['expected']['heating']:.4g})"))
    return out


# --- The cross-code difference in its parts ------------------------------------------------------------------

# (part, what the two runs share and what differs, the pair of 50-step runs, the pair of long runs); the parts
# "total", "tabulation", "integrator" and, last, "code (roundoff)" are what error_split needs of any scene's split
SPLIT_PARTS = (
    ("total", "reference RK4 (exact formula) against LAMMPS fix nve with the table: the cross-code difference",
     ("short-reference-rk4", "short-lammps-table"), ("reference-rk4", "lammps-table")),
    ("total, defaults", "reference RK4 against LAMMPS fix nve exact (each engine's default): integrator and code",
     ("short-reference-rk4", "short-lammps-exact"), ("reference-rk4", "lammps-exact")),
    ("tabulation", "LAMMPS table against LAMMPS exact (lepton), same integrator (fix nve)",
     ("short-lammps-exact", "short-lammps-table"), ("lammps-exact", "lammps-table")),
    ("integrator", "LAMMPS RK4 (twoview's driver) against LAMMPS fix nve, same LAMMPS forces (exact)",
     ("short-lammps-rk4", "short-lammps-exact"), ("lammps-rk4", "lammps-exact")),
    ("code (roundoff)", "reference RK4 against LAMMPS RK4: same integrator, same forces",
     ("short-reference-rk4", "short-lammps-rk4"), ("reference-rk4", "lammps-rk4")),
)


def _difference_at(ctx, pair, t: float) -> tuple[float, float]:
    """(max |dx| of two runs at their last common frame at or before time t, that frame's time)."""
    _, s = ctx.compare(ctx.runs[pair[0]], ctx.runs[pair[1]])
    k = int(np.flatnonzero(s["frame_time"] <= t + 1e-9)[-1])
    return float(s["position_difference"][k]), float(s["frame_time"][k])


def error_split(ctx, parts=SPLIT_PARTS, horizon: float | None = None) -> dict | None:
    """Each part of the cross-code difference at two times: the end of the short runs and the last common frame
    of the long runs at or before ``horizon`` (default: the free expansion's suggested horizon, t = 10, where the
    differences still grow exponentially, far from saturation); and the chaos, the Lyapunov rate of the code
    (roundoff) difference, the last of ``parts`` (its pairs: reference RK4, LAMMPS RK4).  None when the case lacks
    the runs."""
    if not {n for part in parts for pair in part[2:] for n in pair} <= set(ctx.runs):
        return None
    (ref_short, lmp_short), (ref_long, lmp_long) = parts[-1][2:]
    short_run, long_run = ctx.runs[lmp_short], ctx.runs[lmp_long]
    t_short = short_run.scene.run.time
    if horizon is None:
        horizon = BUILDER.suggested_horizon(long_run.scene.parameters)
    rows, t_long = [], None
    for name, what, short, long in parts:
        d_short, _ = _difference_at(ctx, short, t_short)
        d_long, t_long = _difference_at(ctx, long, horizon)
        rows.append({"part": name, "runs": what, "short": d_short, "long": d_long})
    code = ctx.compare(ctx.runs[ref_long], long_run)[1]
    fit = growth_rate(code["frame_time"], code["position_difference"], lo=1e-12)
    return {"t_short": t_short, "steps_short": short_run.scene.run.steps, "t_long": t_long,
            "rows": rows, "lyapunov": fit, "box": float(long_run.scene.box.lengths[0])}


def add_error_split(ctx, report: ValidationReport, parts=SPLIT_PARTS, horizon: float | None = None) -> None:
    """The table of :func:`error_split` (and its numbers in report.json); nothing when the case lacks the runs."""
    split = error_split(ctx, parts, horizon)
    if split is None:
        return
    ts, tl, fit = split["t_short"], split["t_long"], split["lyapunov"]
    g = lambda r: f"{r['long'] / r['short']:.3g}" if r["short"] > 0 else "-"  # noqa: E731
    rows = [[r["part"], r["runs"], f"{r['short']:.3g}", f"{r['long']:.3g}", g(r)] for r in split["rows"]]
    if fit:
        rows.append(["chaos", f"Lyapunov growth of the code difference: rate {fit['rate']:.3g} per unit time, fitted "
                     f"over t = {fit['window'][0]:g}..{fit['window'][1]:g} (R^2 {fit['r2']:.3f}); exp(rate (t2 - t1))",
                     "", "", f"{math.exp(fit['rate'] * (tl - ts)):.3g}"])
    else:
        rows.append(["chaos", "no exponential growth window of the code difference was found", "", "", ""])
    by_part = {r["part"]: r for r in split["rows"]}
    biggest = max(("tabulation", "integrator", "code (roundoff)"), key=lambda k: by_part[k]["short"])
    report.tables.append({
        "caption": "The cross-code difference split into its parts: max |dx| (largest distance of a particle in "
                   "the two runs, minimum image) at two stated times",
        "columns": ["part", "runs compared", f"t1 = {ts:g} ({split['steps_short']} steps)", f"t2 = {tl:g}",
                    "growth t1 -> t2"],
        "rows": rows,
        "note": (f"Box side L = {split['box']:g}. Particle by particle the differences telescope: reference RK4 - "
                 "LAMMPS table = code + integrator + tabulation, so the total differs from its largest part by at "
                 "most the sum of the others; each source (the table's force error, Verlet's against RK4's "
                 "truncation error, rounding) is amplified by the same chaos. Here the largest part is the "
                 f"{biggest} (total/{biggest} = {by_part['total']['short'] / by_part[biggest]['short']:.3g} at t1). The "
                 "code part is the check rk4_on_lammps_equals_reference_rk4: same integrator, same forces, "
                 "differences are roundoff.")})
    report.notes.append(
        f"Cross-code difference at t = {ts:g}: total {by_part['total']['short']:.3g} = tabulation "
        f"{by_part['tabulation']['short']:.3g} / integrator {by_part['integrator']['short']:.3g} / code "
        f"{by_part['code (roundoff)']['short']:.3g} (the table below; chaos amplifies each by the Lyapunov factor).")
    report.extra["error_split"] = split



# --- The final entropy increase against N, beside ln 4 -------------------------------------------------------

SIZE_RUNS = ("size-1024", "size-2304", "size-4096", "size-9216", "lammps-exact", "reference-rk4")


def add_entropy_sizes(ctx, report: ValidationReport) -> None:
    """A table of the final entropy increase of every run of SIZE_RUNS in the case, in order of N, beside ln 4 and
    the parts that make the difference (:func:`entropy_increase_parts`)."""
    runs = sorted((ctx.runs[n] for n in SIZE_RUNS if n in ctx.runs), key=lambda r: (r.scene.particles.n, r.name))
    if not runs:
        return
    rows, record = [], []
    for r in runs:
        d = entropy_increase_parts(ctx, r)
        m, e = d["measured"], d["expected"]
        rows.append([r.name, r.scene.particles.n, f"{m['particle']:.4f}", f"{m['cell']:.4f}", f"{m['total_ke']:.4f}",
                     f"{e['ideal']:.4f}", f"{e['heating']:.4f}", f"{e['self_term']:.4f}", f"{e['sampling']:.4f}",
                     f"{e['total']:.4f}", f"{m['particle'] - e['total']:+.4f}"])
        record.append({"run": r.name, "n": r.scene.particles.n, "measured": m, "expected": e})
    report.tables.append({
        "caption": "The final entropy increase S/N (mean over the last quarter of the frames, minus t = 0) against N, "
                   "beside the ideal gas's ln 4 and what makes the difference",
        "columns": ["run", "N", "particle", "cell", "total-K", "ln 4", "heating ln(T_f/T_0)", "self term",
                    "sampling bias", "expected (sum)", "particle - expected"],
        "rows": rows,
        "note": "An ideal gas expanding fourfold at fixed T gains ln 4. The Lucy fluid is not ideal: its potential "
                "energy Phi/N falls from about 2 to 1/2 as it expands and becomes kinetic energy, so T rises from the "
                "compensating K/N to the plateau's (T = K/N in 2D) and adds ln(T_f/T_0), which grows with N because "
                "a larger lattice has less surface and so a higher Phi/N at the start. The estimator's own biases "
                "take a little off: densities include the self term w(0), and temperatures measured about a local "
                "mean over N_eff = rho / int w^2 neighbours are low by -1.5/N_eff "
                "(twoview.analysis.entropy.expected_entropy_increase, for uniform uncorrelated states).",
    })
    report.extra["entropy_sizes"] = record
