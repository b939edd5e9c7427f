"""Heat conduction in smooth particles at rest: Hoover's heat flux and LAMMPS's, against exact decay rates."""

import dataclasses
import math
import re

import numpy as np
import pytest

from twoview.analysis import decay
from twoview.comparison import compare_runs
from twoview.engines import get_engine
from twoview.engines.lammps.deck import write_deck
from twoview.engines.reference.system import System
from twoview.engines.reference.terms import State
from twoview.errors import EngineUnavailable, InputError, ReadError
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


# --- The rate functions of twoview.physics.heat_conduction and the fit of twoview.analysis.decay, one by one ---


def test_unknown_forms_and_integrators_are_refused_with_the_accepted_names():
    form = re.escape("unknown heat-flux form 'fourier'; accepted: lammps, hoover")
    for call in (lambda: hc.continuum_rate("fourier", 0.5, 1.0, 1.0),
                 lambda: hc.lattice_rate("fourier", 0.5, 3.0, 1.0, 1.0), lambda: hc.lattice_factor("fourier", 3.0),
                 lambda: hc.smoothed_ratio("fourier", 0.5), lambda: hc.largest_rate("fourier", 3.0, 1.0, 1.0)):
        with pytest.raises(InputError, match=form):
            call()
    integrator = re.escape("unknown integrator 'euler'; accepted: rk4, verlet")
    with pytest.raises(InputError, match=integrator):
        hc.amplification("euler", 0.1)
    with pytest.raises(InputError, match=integrator):
        hc.amplitude_factors("euler", 1.0, 0.1, [0, 1])
    with pytest.raises(InputError, match=integrator):
        hc.largest_stable_dt("lammps", "euler", 3.0, 1.0, 1.0)


def test_continuum_rates_of_both_forms():
    # lammps: e_dot = D lap e, so lambda = D k^2 whatever rho and c; hoover: rho c T_dot = kappa lap T with T = e/c,
    # so lambda = kappa k^2 / (rho c), c = 1 by default.
    assert hc.continuum_rate("lammps", 0.5, 3.0, 2.0, 5.0) == pytest.approx(3.0 * 0.25, rel=1e-15)
    assert hc.continuum_rate("lammps", 0.5, 3.0, 2.0) == pytest.approx(0.75, rel=1e-15)
    assert hc.continuum_rate("hoover", 0.5, 3.0, 2.0) == pytest.approx(3.0 * 0.25 / 2.0, rel=1e-15)
    assert hc.continuum_rate("hoover", 0.5, 3.0, 2.0, 0.75) == pytest.approx(3.0 * 0.25 / 1.5, rel=1e-15)


def offsets_by_enumeration(h, spacing):
    """The integer pairs (p, q) with 0 < spacing |(p, q)| < h, from a generous square of candidates (h/spacing is
    an integer or its square is not, so the comparison p^2 + q^2 < (h/spacing)^2 is exact in floating point)."""
    m = int(h / spacing) + 5
    return {(p, q) for p in range(-m, m + 1) for q in range(-m, m + 1) if 0 < p * p + q * q < (h / spacing) ** 2}


@pytest.mark.parametrize("h,spacing,count", [
    # |d|^2 < 9 on the unit lattice: |d|^2 = 1, 2, 4, 5, 8 with 4, 4, 4, 8, 4 vectors; |d| = 3 itself (where the
    # kernel vanishes) is left out.
    (3.0, 1.0, 24),
    # |d|^2 < 12.25 adds |d|^2 = 9 (4 vectors) and 10 (8): 36.
    (3.5, 1.0, 36),
    # |d|^2 < 25 adds 13, 16, 17, 18, 20 (8, 4, 8, 4, 8 vectors) to those 36; |d| = 5 is both (5, 0) and (3, 4),
    # 12 lattice vectors on the kernel's edge, all left out.
    (5.0, 1.0, 68),
    # spacing 1/2 at h/spacing = 3: the unit lattice's 24 vectors, halved.
    (1.5, 0.5, 24),
    # (h/spacing)^2 = 11.1: |(p, q)|^2 <= 10, the 36 of h = 3.5.
    (2.0, 0.6, 36),
])
def test_lattice_offsets_are_the_lattice_vectors_inside_the_kernel(h, spacing, count):
    d = hc.lattice_offsets(h, spacing) if spacing != 1.0 else hc.lattice_offsets(h)
    pq = np.rint(d / spacing).astype(int)
    assert d.shape == (count, 2) and np.all(np.abs(d - spacing * pq) < 1e-12)
    assert {tuple(v) for v in pq.tolist()} == offsets_by_enumeration(h, spacing)
    assert len(offsets_by_enumeration(h, spacing)) == count


def symbols_by_loop(kvecs, h, spacing=1.0):
    """(L (K,), g (K, 2)) of the lattice of ``spacing``: L = 2 V sum_d (1 - cos k.d) f(|d|) and
    g = V sum_d sin(k.d) d f(|d|), V = spacing^2, accumulated lattice vector by lattice vector."""
    kvecs = np.asarray(kvecs, float).reshape(-1, 2)
    lap, grad = np.zeros(len(kvecs)), np.zeros((len(kvecs), 2))
    n = int(h / spacing) + 2
    for p in range(-n, n + 1):
        for q in range(-n, n + 1):
            r = spacing * math.hypot(p, q)
            if 0 < r < h:
                d = spacing * np.array([p, q], float)
                phase, vf = kvecs @ d, spacing * spacing * lucy_f(r, h)
                lap += 2.0 * (1.0 - np.cos(phase)) * vf
                grad += np.sin(phase)[:, None] * d * vf
    return lap, grad


def test_lattice_symbols_and_rates_are_the_lattice_sums():
    k = np.array([[0.3, 0.0], [0.7, -0.4], [math.pi, math.pi], [2.0, 1.1]])
    lap, grad = hc.lattice_symbols(k, 3.0)  # the unit lattice by default
    lap_ref, grad_ref = symbols_by_loop(k, 3.0)
    assert np.allclose(lap, lap_ref, rtol=1e-13, atol=0) and np.allclose(grad, grad_ref, rtol=1e-12, atol=1e-15)
    # spacing 0.6 at h = 2 (V = 0.36, the 36 vectors of |(p, q)|^2 <= 10).
    lap, grad = hc.lattice_symbols(k, 2.0, 0.6)
    lap_ref, grad_ref = symbols_by_loop(k, 2.0, 0.6)
    assert np.allclose(lap, lap_ref, rtol=1e-13, atol=0) and np.allclose(grad, grad_ref, rtol=1e-12, atol=1e-15)
    # A single wavevector (2,) is a list of one.
    lap, grad = hc.lattice_symbols([0.7, -0.4], 3.0)
    assert lap.shape == (1,) and grad.shape == (1, 2)
    assert lap[0] == pytest.approx(symbols_by_loop([0.7, -0.4], 3.0)[0][0], rel=1e-13)
    # The rates of sin(k x): D L and kappa g_x^2 / (rho c), here with D = kappa = 1.5, rho = 2, c = 0.75, on both
    # lattices; c = 1 by default.
    for h, a in ((3.0, 1.0), (2.0, 0.6)):
        (lap_x,), ((gx, _),) = symbols_by_loop([0.4, 0.0], h, a)
        assert hc.lattice_rate("lammps", 0.4, h, 1.5, 2.0, 0.75, a) == pytest.approx(1.5 * lap_x, rel=1e-13)
        assert hc.lattice_rate("hoover", 0.4, h, 1.5, 2.0, 0.75, a) == pytest.approx(1.5 * gx**2 / 1.5, rel=1e-12)
    (lap_x,), ((gx, _),) = symbols_by_loop([0.4, 0.0], 3.0)
    assert hc.lattice_rate("hoover", 0.4, 3.0, 1.5, 2.0) == pytest.approx(1.5 * gx**2 / 2.0, rel=1e-12)
    assert hc.lattice_rate("lammps", 0.4, 3.0, 1.5, 2.0) == pytest.approx(1.5 * lap_x, rel=1e-13)


def test_second_moment_and_lattice_factor_on_a_finer_lattice():
    # M2 = V sum_d d_x^2 f(|d|) written out for spacing 0.5, h = 1.5.
    a, h = 0.5, 1.5
    m2 = sum(a * a * (a * p) ** 2 * lucy_f(a * math.hypot(p, q), h) for p in range(-4, 5) for q in range(-4, 5)
             if 0 < a * math.hypot(p, q) < h)
    assert hc.second_moment(h, a) == pytest.approx(m2, rel=1e-13)
    # Scaling d = a (p, q), h = a H: f_h(a r) = f_H(r) / a^4, so M2 depends on h / spacing alone; the same sum for
    # spacing 1 and h = 3 (the existing continuum-limit test's lattice).
    m2_unit = sum(p * p * lucy_f(math.hypot(p, q), 3.0) for p in range(-3, 4) for q in range(-3, 4)
                  if 0 < math.hypot(p, q) < 3.0)
    assert m2 == pytest.approx(m2_unit, rel=1e-13)
    assert hc.lattice_factor("lammps", h, a) == pytest.approx(m2, rel=1e-13)  # p = 1
    assert hc.lattice_factor("hoover", h, a) == pytest.approx(m2 * m2, rel=1e-13)  # p = 2
    # A coarse lattice (h / spacing = 1.5: 8 neighbours) is far from the continuum's 1, and the sum says by how much.
    m2_coarse = sum(p * p * lucy_f(math.hypot(p, q), 1.5) for p in (-1, 0, 1) for q in (-1, 0, 1) if p or q)
    assert hc.second_moment(1.5) == pytest.approx(m2_coarse, rel=1e-13) and abs(m2_coarse - 1) > 0.05
    # The continuum limit: the quadrature of integral x^2 f d^2x = 1 converges as the spacing shrinks.
    assert hc.second_moment(1.0, 0.05) == pytest.approx(1.0, abs=1e-3)


def fix_sph_iteration(rate, dt, steps):
    """e_n / e_0 of e' = -rate e under fix sph's scheme: two half kicks per step, the first with the rate of the
    previous force call (at e_0 before the first step), the second with the rate at the half-kicked e."""
    e, de, out = 1.0, -rate * 1.0, [1.0]
    for _ in range(steps):
        e += 0.5 * dt * de
        de = -rate * e
        e += 0.5 * dt * de
        out.append(e)
    return np.array(out)


def rk4_iteration(rate, dt, steps):
    """e_n / e_0 of e' = -rate e under the classical fourth-order Runge-Kutta method."""
    e, out = 1.0, [1.0]
    for _ in range(steps):
        k1 = -rate * e
        k2 = -rate * (e + 0.5 * dt * k1)
        k3 = -rate * (e + 0.5 * dt * k2)
        k4 = -rate * (e + dt * k3)
        e += dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(e)
    return np.array(out)


def test_amplitude_factors_are_the_integrators_iterations_of_the_decay():
    rate, dt = 2.5, 0.1  # z = 0.25
    steps = [0, 1, 2, 3, 7, 20]
    # By hand for fix sph's scheme: 1 at n = 0, (1 - z/2)^2 = 0.765625 at n = 1, then a factor 1 - z = 0.75 per step.
    got = hc.amplitude_factors("verlet", rate, dt, steps)
    assert got[:3] == pytest.approx([1.0, 0.765625, 0.765625 * 0.75], rel=1e-14)
    assert got == pytest.approx(fix_sph_iteration(rate, dt, 20)[steps], rel=1e-13)
    # RK4: G^n with G = 1 - z + z^2/2 - z^3/6 + z^4/24 = 0.77880859375 at z = 1/4 (exact in binary).
    got = hc.amplitude_factors("rk4", rate, dt, np.array(steps))
    assert got[:3] == pytest.approx([1.0, 0.77880859375, 0.77880859375**2], rel=1e-14)
    assert got == pytest.approx(rk4_iteration(rate, dt, 20)[steps], rel=1e-13)
    assert hc.amplification("rk4", 0.25) == pytest.approx(rk4_iteration(rate, dt, 1)[1], rel=1e-15)
    assert hc.amplification("verlet", 0.25) == pytest.approx(0.75, rel=1e-15)
    # A larger z, where the first step's (1 - z/2)^2 = 0.16 and the following 1 - z = -0.2 differ most.
    got = hc.amplitude_factors("verlet", 12.0, 0.1, [0, 1, 2, 3])
    assert got == pytest.approx(fix_sph_iteration(12.0, 0.1, 3), rel=1e-12)
    assert got == pytest.approx([1.0, 0.16, -0.032, 0.0064], rel=1e-12)
    # The rate the frames after the first step show: -ln(1 - z)/dt for fix sph's scheme.
    assert hc.observed_rate("verlet", rate, dt) == pytest.approx(-math.log(0.75) / dt, rel=1e-14)


def test_observed_rate_refuses_a_factor_that_is_not_positive():
    # z = 4 x 0.25 = 1 exactly: fix sph's 1 - z = 0 wipes the amplitude out in one step, and ln 0 has no rate.
    message = ("dt = 0.25 is too large for a decay rate 4 with verlet: the amplitude's factor per step is 0, "
               "not in (0, 1)")
    with pytest.raises(InputError, match=re.escape(message)):
        hc.observed_rate("verlet", 4.0, 0.25)
    assert hc.observed_rate("verlet", 3.0, 0.25) == pytest.approx(math.log(4.0) / 0.25, rel=1e-14)  # 1 - z = 1/4
    # RK4's polynomial is the even-degree Taylor polynomial of exp(-z): positive for every z, so it always has a rate.
    assert hc.observed_rate("rk4", 4.0, 0.25) == pytest.approx(-math.log(1 - 1 + 0.5 - 1 / 6 + 1 / 24) / 0.25,
                                                               rel=1e-14)


def largest_rate_by_search(form, h, conductivity, rho, c, spacing=1.0):
    """The largest lattice rate over all wavevectors: a grid over the whole Brillouin zone [-pi/a, pi/a]^2, then a
    Nelder-Mead polish from its best point."""
    from scipy.optimize import minimize

    def rates(kvecs):
        lap, grad = symbols_by_loop(kvecs, h, spacing)
        return conductivity * lap if form == "lammps" else conductivity * np.sum(grad * grad, axis=1) / (rho * c)

    q = np.linspace(-math.pi / spacing, math.pi / spacing, 161)
    kx, ky = np.meshgrid(q, q, indexing="ij")
    kvecs = np.column_stack([kx.ravel(), ky.ravel()])
    r = rates(kvecs)
    best = minimize(lambda k: -rates(k)[0], kvecs[np.argmax(r)], method="Nelder-Mead",
                    options={"xatol": 1e-9, "fatol": 1e-15})
    return max(-best.fun, float(r.max()))


def rk4_stability_limit():
    """RK4's G(z) = 1 - z + z^2/2 - z^3/6 + z^4/24 is positive for all z, so |G| <= 1 ends where G = 1 again:
    z (z^3 - 4 z^2 + 12 z - 24) / 24 = 0, the cubic's one real root."""
    roots = np.roots([1.0, -4.0, 12.0, -24.0])
    return float(roots[np.abs(roots.imag) < 1e-9].real[0])


@pytest.mark.parametrize("form,h,conductivity,rho,c,spacing", [
    ("lammps", 3.0, 1.0, 1.0, 1.0, 1.0),  # fastest mode: the checkerboard k = (pi, pi)
    ("lammps", 2.5, 0.7, 2.0, 3.0, 1.0),  # fastest mode off the zone's corner, near (1.64, pi)
    ("hoover", 3.0, 2.0, 1.5, 0.8, 1.0),  # inside the zone, near (0.76, 0.76)
    ("hoover", 1.5, 1.3, 0.9, 1.0, 0.5),  # the finer lattice of h/spacing = 3
    ("hoover", 2.0, 1.7, 1.2, 1.0, 1.0),  # on the axis, at (0, pi/2); c = 1 by default
    ("lammps", 1.5, 0.6, 1.0, 1.0, 0.5),  # the checkerboard of the finer lattice, (2 pi, 2 pi)
])
def test_largest_rate_and_stable_dt_against_a_search_of_the_zone(form, h, conductivity, rho, c, spacing):
    lam = largest_rate_by_search(form, h, conductivity, rho, c, spacing)
    args = (h, conductivity, rho) + ((c,) if c != 1.0 else ()) + ((1.0, spacing) if spacing != 1.0 else ())
    got = hc.largest_rate(form, *args)
    # A grid maximum never exceeds the supremum, and the 129 x 129 grid of the quarter zone comes within 1e-4 of it.
    assert lam * (1 - 1e-4) <= got <= lam * (1 + 1e-12)
    # Forward Euler's 1 - z (fix sph's scheme after its first step) keeps |G| <= 1 up to z = 2; RK4 up to the root.
    z_rk4 = rk4_stability_limit()
    assert z_rk4 == pytest.approx(2.785293563405282, rel=1e-12)
    for integrator, z in (("verlet", 2.0), ("rk4", z_rk4)):
        dt = hc.largest_stable_dt(form, integrator, *args)
        assert z / lam * (1 - 1e-12) <= dt <= z / lam * (1 + 1e-4)
        assert abs(hc.amplification(integrator, lam * dt)) == pytest.approx(1.0, abs=2e-4 * z)


def test_smoothed_ratio_against_an_independent_quadrature():
    # Gauss-Legendre with 200 nodes on [0, h] (h = 1): the integrands are smooth, so this is exact to rounding for
    # k h up to 7 (the unit lattice's h = 3 resolves k h <= 3 pi). lammps: (2/k^2) int 2 pi r (1 - J0(k r)) f dr;
    # hoover: (int 2 pi r^2 J1(k r) f dr / k)^2.
    from scipy.special import j0, j1

    x, w = np.polynomial.legendre.leggauss(200)
    r, w = 0.5 * (x + 1.0), 0.5 * w
    f = lucy_f(r, 1.0)
    for kh in (0.3, 1.0, 3.0, 7.0):
        lammps = 2.0 * np.sum(w * 2 * np.pi * r * (1 - j0(kh * r)) * f) / kh**2
        hoover = (np.sum(w * 2 * np.pi * r * r * j1(kh * r) * f) / kh) ** 2
        assert hc.smoothed_ratio("lammps", kh) == pytest.approx(lammps, rel=1e-12)
        assert hc.smoothed_ratio("hoover", kh) == pytest.approx(hoover, rel=1e-11)
    # k -> 0: J0 = 1 - (kr)^2/4, J1 = kr/2, so both tend to int pi r^3 f dr = 60 B(4, 3) = 1, the continuum's rate,
    # less C (k h)^2 <= (5/56) 10^-4 at k h = 0.01.
    assert hc.smoothed_ratio("lammps", 0.01) == pytest.approx(1.0, abs=1e-5)
    assert hc.smoothed_ratio("hoover", 0.01) == pytest.approx(1.0, abs=1e-5)


def test_sine_amplitude_recovers_the_wave_and_drops_offset_and_cosine():
    # 40 lattice columns, 3 wavelengths: sum sin = sum sin cos = 0 over whole periods, so the projection onto
    # sin(k x) returns A of e0 + A sin(k x + phi) times cos(phi), the cosine part being orthogonal.
    x = np.repeat(np.arange(40) + 0.5, 3)
    k = 2 * math.pi * 3 / 40
    assert decay.sine_amplitude(x, 2.0 + 0.3 * np.sin(k * x), k) == pytest.approx(0.3, rel=1e-13)
    assert decay.sine_amplitude(x, 2.0 + 0.3 * np.sin(k * x + 0.6), k) == pytest.approx(0.3 * math.cos(0.6), rel=1e-13)
    assert decay.sine_amplitude(x, 2.0 + 0.3 * np.cos(k * x), k) == pytest.approx(0.0, abs=1e-15)
    # Scattered positions over a fraction of a wavelength (sum sin != 0): a uniform offset still drops out, and the
    # amplitude is linear in q.
    rng = np.random.default_rng(3)
    x = rng.uniform(0.2, 2.0, 50)
    q = 0.4 * np.sin(1.1 * x) + rng.normal(0, 0.05, 50)
    a = decay.sine_amplitude(x, q, 1.1)
    assert decay.sine_amplitude(x, q + 7.0, 1.1) == pytest.approx(a, abs=1e-13)
    assert decay.sine_amplitude(x, 3.0 * q - 1.0, 1.1) == pytest.approx(3.0 * a, rel=1e-12)
    s = np.sin(1.1 * x)  # the least-squares projection onto s of q minus its mean, written out
    assert a == pytest.approx(np.sum((q - q.mean()) * s) / np.sum(s * s), rel=1e-12)


def test_decay_rate_of_a_known_exponential():
    lam, t = 0.37, 0.1 * np.arange(30)
    assert decay.decay_rate(t, 0.05 * np.exp(-lam * t)) == pytest.approx(lam, rel=1e-12)
    # Two points are a line: ln(1/e^-0.5) / 1.
    assert decay.decay_rate([0, 1], [1.0, math.exp(-0.5)]) == pytest.approx(0.5, rel=1e-14)
    # A growing amplitude has a negative rate.
    assert decay.decay_rate([0.0, 2.0, 4.0], [1.0, math.e, math.e**2]) == pytest.approx(-0.5, rel=1e-14)
    # Frames late in a long run: the time origin does not enter the slope (t = 2^20 + 0.125 n, exact in binary).
    t = 0.125 * np.arange(30)
    assert decay.decay_rate(2.0**20 + t, 0.05 * np.exp(-lam * t)) == pytest.approx(lam, rel=1e-12)
    # No rate: fewer than two frames, or an amplitude that is zero, negative or not finite.
    assert decay.decay_rate([], []) is None
    assert decay.decay_rate([1.0], [0.5]) is None
    assert decay.decay_rate([0.0, 1.0, 2.0], [1.0, 0.5, 0.0]) is None
    assert decay.decay_rate([0.0, 1.0, 2.0], [1.0, -0.5, 0.25]) is None
    assert decay.decay_rate([0.0, 1.0, 2.0], [1.0, math.inf, 0.25]) is None
    assert decay.decay_rate([0.0, 1.0, 2.0], [1.0, math.nan, 0.25]) is None


def write_wave_run(run_dir, frames, columns):
    """A traj.dump of particles on a 24 x 2 lattice whose per-particle ``columns`` (name -> function of x, y, step)
    are written at the given steps."""
    from twoview.trajio import write_frame

    i, j = np.meshgrid(np.arange(24), np.arange(2), indexing="ij")
    x = np.column_stack([i.ravel() + 0.5, j.ravel() + 0.5])
    run_dir.mkdir(parents=True, exist_ok=True)
    with (run_dir / "traj.dump").open("w") as fh:
        for step in frames:
            write_frame(fh, step, (0, 0, -0.5), (24, 2, 0.5), (True, True, False), np.arange(1, len(x) + 1),
                        np.ones(len(x)), x, np.zeros_like(x),
                        {name: fn(x[:, 0], x[:, 1], step) for name, fn in columns.items()})
    return run_dir


def test_sine_amplitudes_of_a_trajectory_and_their_rate(tmp_path):
    # e = 1 + 0.2 e^{-lam t} sin(k x + 0.4), t = step dt: the projection reads 0.2 cos(0.4) e^{-lam t} in every frame
    # (the phase's cosine part is orthogonal over whole periods), and the fit returns lam.
    k, lam, dt = 2 * math.pi * 2 / 24, 0.8, 0.05
    wave = lambda x, y, step: 1.0 + 0.2 * math.exp(-lam * step * dt) * np.sin(k * x + 0.4)  # noqa: E731
    across = lambda x, y, step: 3.0 + 0.1 * np.sin(math.pi * y) + 0 * x  # noqa: E731
    run = write_wave_run(tmp_path / "run", [0, 10, 20, 40], {"e": wave, "T": across})
    steps, amps = decay.sine_amplitudes(run, k)
    assert steps.tolist() == [0, 10, 20, 40] and steps.dtype.kind == "i"
    assert amps == pytest.approx(0.2 * math.cos(0.4) * np.exp(-lam * dt * np.array([0, 10, 20, 40])), rel=1e-13)
    assert decay.decay_rate(steps * dt, amps) == pytest.approx(lam, rel=1e-12)
    # Another column, along y (2 rows, k = pi: sin(pi (j + 1/2)) = +-1).
    steps, amps = decay.sine_amplitudes(run, math.pi, column="T", axis=1)
    assert amps == pytest.approx([0.1] * 4, rel=1e-13)
    with pytest.raises(ReadError, match=re.escape(f"{run / 'traj.dump'}: frame at step 0 has no rho column")):
        decay.sine_amplitudes(run, k, column="rho")
    # A run that wrote no frame: empty series, still step numbers, and no rate.
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "traj.dump").write_text("")
    steps, amps = decay.sine_amplitudes(tmp_path / "empty", k)
    assert steps.shape == amps.shape == (0,) and steps.dtype.kind == "i"
    assert decay.decay_rate(steps * dt, amps) is None
