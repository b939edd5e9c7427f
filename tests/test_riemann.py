"""The exact Riemann solver (twoview.physics.riemann) against Toro's tables, an independent
high-precision root, and the jump conditions, invariants and conservation laws it must obey."""

from decimal import Decimal, getcontext

import numpy as np
import pytest

from twoview.errors import InputError
from twoview.physics.riemann import State, internal_energy, sample, solution, star_region, wave_fronts

G = 1.4
# Toro (2009), Table 4.1: initial data of Tests 1-5 (left | right), gamma = 1.4.
SOD = (State(1.0, 0.0, 1.0), State(0.125, 0.0, 0.1))
T123 = (State(1.0, -2.0, 0.4), State(1.0, 2.0, 0.4))
T3 = (State(1.0, 0.0, 1000.0), State(1.0, 0.0, 0.01))
T4 = (State(1.0, 0.0, 0.01), State(1.0, 0.0, 100.0))
T5 = (State(5.99924, 19.5975, 460.894), State(5.99242, -6.19633, 46.0950))
# LAMMPS examples/PACKAGES/sph/shock_tube (in.shock2d): rho 1, e 2.5 | rho 0.25, sph/e 0.625 per particle of mass
# 0.25, i.e. e = 2.5 per mass; pair sph/idealgas has p = 0.4 rho e, so p = 1 | 0.25.
LAMMPS = (State(1.0, 0.0, 1.0), State(0.25, 0.0, 0.25))
ALL = [SOD, T123, T3, T4, T5, LAMMPS]


def near_printed(value, printed: str):
    """|value - printed| <= half a unit in the last printed digit."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    return abs(value - float(printed)) <= 0.5 * 10.0**-decimals * (1 + 1e-9)


def oracle(left, right, gamma=1.4, digits=40):
    """Independent p*, u*: 40-digit bisection on u*_from_left(p) = u*_from_right(p), the shock branch written as
    u* = u_K -/+ (p - p_K)/m_K with the Rankine-Hugoniot mass flux m_K = sqrt(rho_K ((g+1) p + (g-1) p_K)/2),
    the rarefaction branch from the isentrope and the Riemann invariant u +/- 2c/(g-1)."""
    getcontext().prec = digits
    g = Decimal(repr(gamma))

    def u_star(p, s, sgn):
        rho, u, pk = (Decimal(repr(v)) for v in (s.rho, s.u, s.p))
        if p > pk:
            return u - sgn * (p - pk) / (rho * ((g + 1) * p + (g - 1) * pk) / 2).sqrt()
        c = (g * pk / rho).sqrt()
        return u - sgn * 2 * c / (g - 1) * ((p / pk) ** ((g - 1) / (2 * g)) - 1)

    lo, hi = Decimal(0), Decimal(10) ** 6
    for _ in range(200):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if u_star(mid, left, 1) > u_star(mid, right, -1) else (lo, mid)
    return float(lo), float(u_star(lo, left, 1))


# Toro (2009), Table 4.2: exact p*, u*, rho*L, rho*R as printed.
TABLE_4_2 = [(SOD, ("0.30313", "0.92745", "0.42632", "0.26557")),
             (T3, ("460.894", "19.5975", "0.57506", "5.99924")),
             (T4, ("46.0950", "-6.19633", "5.99242", "0.57511"))]


@pytest.mark.parametrize("problem, row", TABLE_4_2)
def test_star_values_match_toro_table_4_2(problem, row):
    s = star_region(*problem, G)
    for value, printed in zip((s.p, s.u, s.rho_left, s.rho_right), row):
        assert near_printed(value, printed), (value, printed)


def test_123_problem_star_values_exact():
    # Two symmetric fans: u* = 0 and 2 f_K(p*) = uR - uL = 4 with f_K = (2c/(g-1))((p/pK)^(1/7) - 1), c = sqrt(0.56):
    # (p*/0.4)^(1/7) = 1 - 0.4/c = w, p* = 0.4 w^7, rho* = (p*/0.4)^(1/1.4) = w^5.  Table 4.2: 0.00189, 0, 0.02185.
    s = star_region(*T123, G)
    w = 1.0 - 0.4 / np.sqrt(0.56)
    assert s.p == pytest.approx(0.4 * w**7, rel=1e-13) and near_printed(s.p, "0.00189")
    assert s.u == pytest.approx(0.0, abs=1e-14)
    assert s.rho_left == pytest.approx(w**5, rel=1e-13) == s.rho_right and near_printed(s.rho_left, "0.02185")
    assert (s.left_wave, s.right_wave) == ("rarefaction", "rarefaction")


def test_toro_test_5_is_the_collision_of_tests_3_and_4():
    # Table 4.2 Test 5 (1691.64, 8.68975, 14.2823, 31.0426) is the collision of Test 3's right star state with
    # Test 4's left one at full precision; with the 6-digit inputs of Table 4.1 the 40-digit oracle gives
    # p* = 1691.64696, u* = 8.68977, i.e. the table's last digit moves with the rounding of the inputs.
    s3, s4 = star_region(*T3, G), star_region(*T4, G)
    s = star_region(State(s3.rho_right, s3.u, s3.p), State(s4.rho_left, s4.u, s4.p), G)
    for value, printed in zip((s.p, s.u, s.rho_left, s.rho_right), ("1691.64", "8.68975", "14.2823", "31.0426")):
        assert near_printed(value, printed), (value, printed)
    assert (s.left_wave, s.right_wave) == ("shock", "shock")
    r = star_region(*T5, G)
    p, u = oracle(*T5)
    assert r.p == pytest.approx(p, rel=1e-12) and r.u == pytest.approx(u, rel=1e-12)
    assert r.p == pytest.approx(1691.64, rel=5e-6) and r.u == pytest.approx(8.68975, rel=5e-6)


def test_lammps_sph_shock_tube_states():
    # LAMMPS examples/PACKAGES/sph/shock_tube states; values cross-checked by the independent 40-digit oracle
    # above (p* = 0.4821155787, u* = 0.5855557847); the measured reference prints p* = 0.48212, u* = 0.58556.
    s = star_region(*LAMMPS, G)
    p, u = oracle(*LAMMPS)
    assert s.p == pytest.approx(p, rel=1e-12) and s.u == pytest.approx(u, rel=1e-12)
    assert near_printed(s.p, "0.48212") and near_printed(s.u, "0.58556")
    assert (s.left_wave, s.right_wave) == ("rarefaction", "shock")


@pytest.mark.parametrize("problem", ALL)
def test_star_pressure_agrees_with_independent_root(problem):
    # Same 40-digit oracle: a different form of the shock branch and bisection instead of Newton.
    s = star_region(*problem, G)
    p, u = oracle(*problem)
    assert s.p == pytest.approx(p, rel=1e-12)
    assert s.u == pytest.approx(u, rel=1e-12, abs=1e-13)


def test_strong_shocks_near_isothermal_gas():
    # Two strong shocks at gamma = 1.01, where the two-rarefaction estimate is ~1e150: the iteration must still
    # converge in the default 100 steps and agree with the oracle.
    left, right = State(159.927, -2.18806, 0.0542448), State(1.82817, -84.5144, 0.00882518)
    s = star_region(left, right, 1.01)
    p, u = oracle(left, right, 1.01)
    assert s.p == pytest.approx(p, rel=1e-12) and s.u == pytest.approx(u, rel=1e-12)
    assert (s.left_wave, s.right_wave) == ("shock", "shock")


def _fluxes(rho, u, p, s=0.0):
    """Mass, momentum and energy flux through a surface moving at speed s."""
    v = u - s
    return np.array([rho * v, rho * v * v + p, v * (rho * (internal_energy(rho, p, G) + 0.5 * v * v) + p)])


@pytest.mark.parametrize("problem, side", [(SOD, "right"), (T3, "right"), (T4, "left"), (T5, "left"), (T5, "right")])
def test_rankine_hugoniot_across_shocks(problem, side):
    # In the shock frame mass, momentum and energy fluxes are the same on both sides (exact jump conditions).
    speed = wave_fronts(*problem, G, t=1.0)[f"{side}_head"]
    assert speed == wave_fronts(*problem, G, t=1.0)[f"{side}_tail"]
    eps = 1e-9 * max(1.0, abs(speed))
    rho, u, p = sample(*problem, G, np.array([speed - eps, speed + eps]))
    a, b = _fluxes(rho[0], u[0], p[0], speed), _fluxes(rho[1], u[1], p[1], speed)
    scale = np.array([abs(a[0]), a[1], abs(a[2]) + abs(a[0]) * p[0] / rho[0]])
    assert np.all(np.abs(a - b) <= 1e-10 * scale), (a, b)
    assert rho[0] != rho[1]


@pytest.mark.parametrize("problem, side", [(SOD, "left"), (T123, "left"), (T123, "right"), (T3, "left"),
                                           (T4, "right"), (LAMMPS, "left")])
def test_rarefaction_invariants(problem, side):
    # Inside a fan: p/rho^g and u -/+ 2c/(g-1) of the outer state (left fan: u + 2c/(g-1)); the fan is centred,
    # so u - c = xi (left) or u + c = xi (right).
    left, right = problem
    outer, sgn = (left, 1.0) if side == "left" else (right, -1.0)
    f = wave_fronts(*problem, G, t=1.0)
    xi = np.linspace(f[f"{side}_head"], f[f"{side}_tail"], 101)
    rho, u, p = sample(*problem, G, xi)
    c = np.sqrt(G * p / rho)
    c0 = np.sqrt(G * outer.p / outer.rho)
    assert np.allclose(p / rho**G, outer.p / outer.rho**G, rtol=1e-12, atol=0)
    assert np.allclose(u + sgn * 2 * c / (G - 1), outer.u + sgn * 2 * c0 / (G - 1), rtol=1e-12, atol=1e-12)
    assert np.allclose(u - sgn * c, xi, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("problem", ALL)
def test_contact_carries_pressure_and_velocity(problem):
    s = star_region(*problem, G)
    eps = 1e-9 * max(1.0, abs(s.u))
    rho, u, p = sample(*problem, G, np.array([s.u - eps, s.u + eps]))
    assert p[0] == pytest.approx(p[1], rel=1e-12) and u[0] == pytest.approx(u[1], rel=1e-12, abs=1e-14)
    assert (rho[0], rho[1]) == (s.rho_left, s.rho_right)


@pytest.mark.parametrize("problem, a, b, x0, t", [(SOD, 0.0, 1.0, 0.5, 0.25), (T123, 0.0, 1.0, 0.5, 0.15),
                                                  (T5, 0.0, 1.5, 0.8, 0.035), (LAMMPS, -1.0, 1.0, 0.0, 0.5)])
def test_integral_conservation(problem, a, b, x0, t):
    # d/dt int_a^b U dx = F(U(a)) - F(U(b)); the ends stay in the initial states (all waves inside, checked), so
    # int U(t) = U_L (x0 - a) + U_R (b - x0) + t (F_L - F_R).  Trapezoid on 200001 points: the error in a cell is at
    # most h times the oscillation of the integrand in it, so in all at most h * (total variation), ~1e-5 here.
    left, right = problem
    fr = wave_fronts(*problem, G, t, x0)
    assert a < fr["left_head"] and fr["right_head"] < b
    x = np.linspace(a, b, 200001)
    h = x[1] - x[0]
    rho, u, p = solution(*problem, G, x, t, x0)
    dens = np.array([rho, rho * u, rho * (internal_energy(rho, p, G) + 0.5 * u * u)])

    def cons(s):
        return np.array([s.rho, s.rho * s.u, s.rho * (internal_energy(s.rho, s.p, G) + 0.5 * s.u * s.u)])

    expect = cons(left) * (x0 - a) + cons(right) * (b - x0) + t * (_fluxes(left.rho, left.u, left.p)
                                                                   - _fluxes(right.rho, right.u, right.p))
    got = np.trapezoid(dens, x, axis=1)
    bound = h * np.sum(np.abs(np.diff(dens, axis=1)), axis=1)
    assert np.all(np.abs(got - expect) <= bound), (got - expect, bound)


def test_sod_wave_positions_and_plateaus():
    left, right = SOD
    t, x0 = 0.25, 0.5
    s = star_region(left, right, G)
    f = wave_fronts(left, right, G, t, x0)
    cl = np.sqrt(G)  # sqrt(g pL / rhoL)
    assert f["left_head"] == pytest.approx(x0 - cl * t, abs=1e-14)
    # Tail: u* - c*L with c*L = cL (p*/pL)^((g-1)/(2g)) on the isentrope.
    assert f["left_tail"] == pytest.approx(x0 + (s.u - cl * s.p ** ((G - 1) / (2 * G))) * t, abs=1e-13)
    assert f["contact"] == pytest.approx(x0 + s.u * t, abs=1e-14)
    # Shock speed from Rankine-Hugoniot mass conservation, S = (rho*R u* - rhoR uR) / (rho*R - rhoR).
    shock = (s.rho_right * s.u - right.rho * right.u) / (s.rho_right - right.rho)
    assert f["right_head"] == f["right_tail"] == pytest.approx(x0 + shock * t, abs=1e-12)
    # The same from the Table 4.2 values (0.26557 * 0.92745 / (0.26557 - 0.125) = 1.75217): x = 0.93804.
    assert f["right_head"] == pytest.approx(0.5 + 0.25 * 0.26557 * 0.92745 / (0.26557 - 0.125), abs=1e-4)

    x = np.linspace(0.0, 1.0, 2001)
    rho, u, p = solution(left, right, G, x, t, x0)
    regions = [(x < f["left_head"], (1.0, 0.0, 1.0)), ((x > f["left_tail"]) & (x < f["contact"]),
               (s.rho_left, s.u, s.p)), ((x > f["contact"]) & (x < f["right_head"]), (s.rho_right, s.u, s.p)),
               (x > f["right_head"], (0.125, 0.0, 0.1))]
    for mask, (r0, u0, p0) in regions:
        assert mask.sum() > 50
        assert np.all(rho[mask] == r0) and np.all(u[mask] == u0) and np.all(p[mask] == p0)
    plateau = (x > f["left_tail"]) & (x < f["contact"])
    assert near_printed(rho[plateau][0], "0.42632") and near_printed(p[plateau][0], "0.30313")
    fan = (x > f["left_head"]) & (x < f["left_tail"])
    assert np.all(np.diff(rho[fan]) < 0) and np.all((s.rho_left < rho[fan]) & (rho[fan] < 1.0))


def test_initial_step_and_shapes():
    x = np.array([[-0.5, 0.0], [0.25, -1e-12]])
    rho, u, p = solution(*T123, G, x, 0.0)
    assert np.array_equal(rho, [[1.0, 1.0], [1.0, 1.0]]) and np.array_equal(u, [[-2.0, 2.0], [2.0, -2.0]])
    rho, u, p = solution(*SOD, G, x, 0.0)  # t = 0: the initial step itself, x < x0 left
    assert np.array_equal(rho, [[1.0, 0.125], [0.125, 1.0]]) and np.array_equal(p, [[1.0, 0.1], [0.1, 1.0]])
    rho, u, p = solution(*SOD, G, x, 0.1)
    assert rho.shape == u.shape == p.shape == (2, 2)
    assert internal_energy(1.0, 1.0, G) == pytest.approx(2.5, rel=1e-15)  # 1 / (0.4 * 1)


@pytest.mark.parametrize("problem", ALL)
def test_mirror_symmetry(problem):
    # x -> -x, u -> -u maps the problem (L, R) onto (R', L') with R' = (rhoR, -uR, pR), L' = (rhoL, -uL, pL).
    left, right = problem
    ml, mr = State(right.rho, -right.u, right.p), State(left.rho, -left.u, left.p)
    s, m = star_region(left, right, G), star_region(ml, mr, G)
    assert m.p == pytest.approx(s.p, rel=1e-13) and m.u == pytest.approx(-s.u, rel=1e-13, abs=1e-14)
    assert (m.rho_left, m.rho_right) == pytest.approx((s.rho_right, s.rho_left), rel=1e-13)
    assert (m.left_wave, m.right_wave) == (s.right_wave, s.left_wave)
    scale = max(abs(left.u), abs(right.u)) + np.sqrt(G * max(left.p / left.rho, right.p / right.rho))
    xi = scale * (np.linspace(-2.0, 2.0, 4001) + np.pi * 1e-5)  # offset: no point on a wave edge
    rho, u, p = sample(left, right, G, xi)
    mrho, mu, mp = sample(ml, mr, G, -xi)
    assert np.allclose(mrho, rho, rtol=1e-12, atol=0) and np.allclose(mp, p, rtol=1e-12, atol=0)
    assert np.allclose(mu, -u, rtol=1e-12, atol=1e-12 * scale)


@pytest.mark.parametrize("left, right, gamma, problem", [
    (State(0.0, 0.0, 1.0), SOD[1], G, "left density"),
    (SOD[0], State(-0.125, 0.0, 0.1), G, "right density"),
    (State(1.0, 0.0, -1.0), SOD[1], G, "left pressure"),
    (SOD[0], State(0.125, 0.0, 0.0), G, "right pressure"),
    (State(float("nan"), 0.0, 1.0), SOD[1], G, "left density"),
    (*SOD, 1.0, "gamma"),
    (*SOD, 0.5, "gamma"),
    # (2/(g-1))(cL + cR) = 5 * 2 sqrt(0.56) = 7.48 <= uR - uL = 10: vacuum.
    (State(1.0, -5.0, 0.4), State(1.0, 5.0, 0.4), G, "vacuum"),
    # Exactly at the limit: uR - uL = 10 sqrt(0.56) = (2/(g-1))(cL + cR).
    (State(1.0, -5.0 * np.sqrt(0.56), 0.4), State(1.0, 5.0 * np.sqrt(0.56), 0.4), G, "vacuum"),
])
def test_invalid_input_raises(left, right, gamma, problem):
    for call in (lambda: star_region(left, right, gamma), lambda: sample(left, right, gamma, np.zeros(3)),
                 lambda: solution(left, right, gamma, np.zeros(3), 0.0), lambda: wave_fronts(left, right, gamma, 1.0)):
        with pytest.raises(InputError, match=problem) as err:
            call()
        assert "\n" not in str(err.value)


def test_unconverged_newton_raises_and_negative_time():
    with pytest.raises(InputError, match="not converged"):
        star_region(*SOD, G, max_iter=1)
    for t in (-1.0, float("inf"), float("nan")):
        with pytest.raises(InputError, match=r"time must be >= 0 and finite; got"):
            solution(*SOD, G, np.zeros(2), t)
    # the vacuum message quotes both sides of the condition: 5 (2 sqrt(0.56)) = 7.48331 <= 10
    with pytest.raises(InputError, match=r"7\.48331 <= uR - uL = 10"):
        star_region(State(1.0, -5.0, 0.4), State(1.0, 5.0, 0.4), G)
    with pytest.raises(InputError, match="left velocity must be finite"):
        star_region(State(1.0, float("inf"), 1.0), SOD[1], G)


@pytest.mark.parametrize("problem", ALL + [(State(1.0, 1.0, 1.0), State(1.0, -1.0, 1.0)),
                                      (State(1.0, -0.5, 1.0), State(1.0, 0.5, 1.0))])
def test_newton_converges_quadratically_from_its_estimates(problem):
    # From the two-rarefaction estimate (exact when both waves are fans) or the linearised two-shock estimate,
    # Newton's quadratic convergence reaches |dp|/p < 1e-12 in at most 6 steps on these problems (3 to 6 measured;
    # a bisection of the bracket alone would need ~40).  A wrong estimate, derivative sign or bracket update
    # shows up as more steps, which max_iter turns into an error.
    left, right = problem
    star = star_region(left, right, G, max_iter=6)
    assert abs(star.p - star_region(left, right, G, tol=1e-14).p) <= 1e-11 * star.p


def test_two_fans_need_one_step():
    # both waves rarefactions: the two-rarefaction estimate is the root itself (Toro eq. 4.46), one step confirms it
    star = star_region(State(1.0, -0.5, 1.0), State(1.0, 0.5, 1.0), G, max_iter=1)
    assert star.left_wave == star.right_wave == "rarefaction" and star.u == pytest.approx(0.0, abs=1e-15)


def test_wave_fronts_at_the_start_and_bad_times():
    # at t = 0 every front sits at the diaphragm
    assert set(wave_fronts(*SOD, G, 0.0, 0.5).values()) == {0.5}
    for t in (-1.0, float("inf")):
        with pytest.raises(InputError, match="time must be >= 0 and finite"):
            wave_fronts(*SOD, G, t)
