"""Heat conduction in smooth particles at rest: Hoover's heat flux and LAMMPS's, against exact decay rates."""

import dataclasses
import math

import numpy as np
import pytest

from twoview.compare import compare_runs
from twoview.engines import get_engine
from twoview.engines.lammps.deck import write_deck
from twoview.engines.reference.system import System
from twoview.engines.reference.terms import State
from twoview.errors import EngineUnavailable, InputError
from twoview.physics import heat_conduction as hc
from twoview.scene.model import Particles
from twoview.scenes import load_scene
from twoview.trajio import iter_frames
from twoview.workflows.run import run_scene


def lucy_f(r, h):
    """-(1/r) dw/dr of Lucy's 2D weight w = 5/(pi h^2)(1 + 3r/h)(1 - r/h)^3, differentiated by hand."""
    return 60.0 / (math.pi * h**4) * (1.0 - r / h) ** 2


def lattice_sum_rate(form, k, h, conductivity, rho, c):
    """The eigenvalue of sin(k x) on the unit square lattice, written out as a loop over lattice vectors (derivation:
    sin(k(x - d_x)) = sin kx cos kd_x - cos kx sin kd_x, the odd parts cancel over +-d)."""
    lap = grad = 0.0
    n = int(h) + 1
    for p in range(-n, n + 1):
        for q in range(-n, n + 1):
            r = math.hypot(p, q)
            if 0 < r < h:
                lap += 2.0 * (1.0 - math.cos(k * p)) * lucy_f(r, h)
                grad += math.sin(k * p) * p * lucy_f(r, h)
    return conductivity * lap if form == "lammps" else conductivity * grad**2 / (rho * c)


@pytest.mark.parametrize("form,sets", [("lammps", []), ("hoover", ["rho0=2", "heat_capacity=0.75", "conductivity=2"])])
def test_reference_rate_is_the_exact_lattice_rate(tmp_path, form, sets):
    scene = load_scene("heat-conduction", [f"form={form}", "nx=24", "steps=30", "dump_every=5", *sets])
    s = run_scene(scene, tmp_path / form, "reference", progress=False)
    p, dt = scene.parameters, scene.run.dt
    lam = lattice_sum_rate(form, 2 * math.pi / 24, 3.0, p["conductivity"], p["rho0"], p["heat_capacity"])
    # fix sph's scheme multiplies the amplitude by exactly 1 - lambda dt per step after the first (its half-kicks of
    # e use the rate of the previous half step): the fitted rate is -ln(1 - lambda dt)/dt, to rounding.
    assert s["observables"]["decay_rate"] == pytest.approx(-math.log(1 - lam * dt) / dt, rel=1e-10)
    assert s["observables"]["decay_rate_lattice"] == pytest.approx(lam, rel=1e-13)
    # The continuum rates: D k^2, and kappa k^2 / (rho c) = (4/3) k^2 for kappa = 2, rho = 2, c = 0.75.
    k2 = (2 * math.pi / 24) ** 2
    assert s["observables"]["decay_rate_exact"] == pytest.approx(k2 if form == "lammps" else 4 / 3 * k2, rel=1e-14)
    assert s["observables"]["max_displacement"] == 0.0  # Tait's P(rho0) = 0: nothing moves, exactly
    assert s["energy"]["max_abs_rel_error"] < 1e-14  # antisymmetric pair sums: sum m e to rounding


def test_rk4_amplification_of_the_decay():
    # RK4 on e' = -lambda e multiplies e by its stability polynomial per step: 1 - z + z^2/2 - z^3/6 + z^4/24.
    z = 0.3
    assert hc.amplification("rk4", z) == pytest.approx(math.exp(-z), abs=z**5 / 120 * 1.01)
    assert hc.observed_rate("rk4", 3.0, 0.1) == pytest.approx(-math.log(1 - z + z * z / 2 - z**3 / 6 + z**4 / 24) / 0.1,
                                                               rel=1e-15)
    with pytest.raises(InputError, match="too large"):
        hc.observed_rate("verlet", 20.0, 0.1)  # 1 - z < 0: the amplitude changes sign every step


def test_continuum_limit_is_approached_as_k_h_squared():
    # Expanding 1 - cos and sin in k d_x: lattice / continuum = M2^p (1 - C (kh)^2 + O((kh)^4)), with C from Lucy's
    # <r^2> = integral r^2 w = 5 h^2 / 28 (Beta integrals): C = (3/2)(5/28)/12 = 5/224 (lammps) and 5/56 (hoover).
    assert hc.SMOOTHING_COEFFICIENT == {"lammps": pytest.approx(5 / 224, rel=1e-15),
                                        "hoover": pytest.approx(5 / 56, rel=1e-15)}
    for form, c in hc.SMOOTHING_COEFFICIENT.items():
        # The kernel-smoothed continuum operator, by quadrature: 1 - C (kh)^2 to O((kh)^4).
        assert (1 - hc.smoothed_ratio(form, 0.05)) / 0.05**2 == pytest.approx(c, rel=1e-3)
    h = 3.0
    # M2 = sum_d d_x^2 f over the unit lattice: written out here, 1 for the continuum integral.
    m2 = sum(p * p * lucy_f(math.hypot(p, q), h) for p in range(-4, 5) for q in range(-4, 5)
             if 0 < math.hypot(p, q) < h)
    assert hc.second_moment(h) == pytest.approx(m2, rel=1e-14) and abs(m2 - 1) < 1e-3
    for form, power in (("lammps", 1), ("hoover", 2)):
        errors = []
        for nx in (24, 48, 96):
            k = 2 * math.pi / nx
            ratio = lattice_sum_rate(form, k, h, 1.0, 1.0, 1.0) / (k * k)
            errors.append((ratio - m2**power) / (m2**power * (k * h) ** 2))
        c = hc.SMOOTHING_COEFFICIENT[form]
        # The coefficient of (kh)^2 tends to -C as kh halves (0.785, 0.393, 0.196); the lattice's fourth moment
        # leaves it within 1% of C at kh = 0.196.
        assert all(abs(a + c) > abs(b + c) for a, b in zip(errors, errors[1:]))
        assert errors[-1] == pytest.approx(-c, rel=0.01)


def hoover_by_hand(x, m, rho, e, kappa, c, h, box):
    """Paper IV.D written as double loops: (grad T)_i = sum_j (m_j/rho_i)(T_j - T_i) grad_i w_ij, Q = -kappa grad T,
    e_dot_i = -sum_j m_j [(Q/rho^2)_i + (Q/rho^2)_j] . grad_i w_ij, grad_i w_ij = -f(r) (x_i - x_j)."""
    n = len(x)
    t = e / c
    grad = np.zeros((n, 2))
    pairs = []
    for i in range(n):
        for j in range(n):
            d = x[i] - x[j]
            d -= box * np.round(d / box)
            r = math.hypot(*d)
            if i != j and r < h:
                gw = -lucy_f(r, h) * d
                pairs.append((i, j, gw))
                grad[i] += m[j] / rho[i] * (t[j] - t[i]) * gw
    q = -kappa * grad / (rho * rho)[:, None]
    edot = np.zeros(n)
    for i, j, gw in pairs:
        edot[i] -= m[j] * np.dot(q[i] + q[j], gw)
    return edot


def test_hoover_heat_flux_is_the_papers_and_conserves_energy_to_roundoff():
    # A disordered state: jittered lattice, unequal masses, densities and energies; at rest, so that the heat flux is
    # the only energy rate (the compressive work vanishes with v = 0).
    scene = load_scene("heat-conduction", ["form=hoover", "nx=12", "ny=12", "h=2.5", "conductivity=0.7",
                                           "heat_capacity=1.3"])
    rng = np.random.default_rng(5)
    n = scene.particles.n
    x = scene.particles.positions + rng.uniform(-0.3, 0.3, (n, 2))
    m = rng.uniform(0.5, 1.5, n)
    rho = rng.uniform(0.8, 1.2, n)
    e = rng.uniform(0.5, 1.5, n)
    scene = dataclasses.replace(scene, particles=Particles.create(x, np.zeros_like(x), m, density=rho, energy=e))
    rates = System(scene).rates(State(x, np.zeros_like(x), rho, e))
    expected = hoover_by_hand(x, m, rho, e, 0.7, 1.3, 2.5, scene.box.lengths)
    assert np.max(np.abs(rates.edot - expected)) < 1e-13 * np.max(np.abs(expected))
    # sum m e_dot: each pair's two contributions cancel; what is left is the rounding of the sum.
    assert abs(np.sum(m * rates.edot)) < 1e-14 * np.sum(np.abs(m * rates.edot))


def test_lammps_refuses_hoovers_heat_flux_and_writes_taits_coefficients():
    with pytest.raises(EngineUnavailable, match="Hoover's heat flux Q = -kappa grad T: LAMMPS's "
                                                "sph/heatconduction is a diffusivity of e"):
        write_deck(load_scene("heat-conduction", ["form=hoover"]))
    odd = load_scene("heat-conduction")
    odd = dataclasses.replace(odd, interactions=(dataclasses.replace(odd.interactions[0], heat_flux="fourier"),))
    assert "no heat flux 'fourier'; accepted: lammps, hoover" in get_engine("reference").unsupported(odd)
    assert any("heat flux 'fourier'" in r for r in get_engine("lammps").unsupported(odd))
    text = write_deck(load_scene("heat-conduction", ["rho0=2", "c0=7", "conductivity=0.5"])).text
    # sph/taitwater's coefficients are rho0 c0 alpha h; sph/heatconduction's D h.
    assert "pair_style hybrid/overlay sph/taitwater sph/heatconduction" in text
    assert "pair_coeff * * sph/taitwater 2.0 7.0 0.0 3.0" in text
    assert "pair_coeff * * sph/heatconduction 0.5 3.0" in text


def test_lammps_form_matches_lammps_step_for_step(tmp_path):
    scene = load_scene("heat-conduction", ["nx=24", "steps=20", "dump_every=1"])
    ref = run_scene(scene, tmp_path / "ref", "reference", progress=False)
    lmp = run_scene(scene, tmp_path / "lmp", "lammps", progress=False)
    rec, _ = compare_runs(tmp_path / "ref", tmp_path / "lmp")
    # One set of equations in one operation order: positions exactly (no force), e to rounding.
    assert rec["n_frames_compared"] == 21 and rec["max_position_difference"] == 0.0
    assert rec["max_column_difference"]["e"] < 1e-13
    frames = list(iter_frames(tmp_path / "lmp" / "traj.dump"))
    assert np.all(frames[-1].columns["rho"] == 1.0)  # the continuity equation keeps rho0 exactly at rest
    assert lmp["observables"]["decay_rate"] == pytest.approx(ref["observables"]["decay_rate_discrete"], rel=1e-10)
    assert lmp["energy"]["max_abs_rel_error"] < 1e-13


@pytest.mark.parametrize("sets,message", [
    (["nx=5"], "nx = 5 gives a periodic box side of 5, shorter than 2h = 6"),
    (["mode=12", "nx=24"], "mode = 12 is not resolved by nx = 24"),
    (["amplitude=1.5"], "amplitude = 1.5 must be below e0 = 1"),
    (["form=fourier"], "form must be one of lammps, hoover"),
    (["heat_capacity=0"], "heat_capacity must be a number greater than 0"),
])
def test_bad_heat_conduction_inputs_are_refused_in_one_line(sets, message):
    with pytest.raises(InputError, match=message) as err:
        load_scene("heat-conduction", sets)
    assert "\n" not in str(err.value)


def test_stability_limit_of_the_fastest_lattice_mode():
    # Forward Euler (fix sph's half-step values of e) is stable for lambda_max dt <= 2; for the lammps form the
    # fastest mode is the checkerboard k = (pi, pi): lambda = 2 D sum_d (1 - cos(pi (p + q))) f, written out here.
    h = 3.0
    lam = sum(2 * (1 - math.cos(math.pi * (p + q))) * lucy_f(math.hypot(p, q), h)
              for p in range(-3, 4) for q in range(-3, 4) if 0 < math.hypot(p, q) < h)
    assert hc.largest_rate("lammps", h, 1.0, 1.0) >= lam * (1 - 1e-12)
    assert hc.largest_stable_dt("lammps", "verlet", h, 1.0, 1.0) <= 2 / lam * (1 + 1e-12)


def test_heat_conduction_validates_quick(tmp_path):
    from twoview.workflows.validate import validate

    r = validate("heat-conduction", tmp_path / "v", progress=False, quick=True)
    assert r["passed"], [c["name"] for c in r["checks"] if not c["passed"]]
