"""The physics layer, formula by formula, at non-unit parameters and in every dimension it supports.

Expected values are the formulas of the module docstrings evaluated by hand (or in closed form) in the tests;
the parameters are chosen away from 1 so that a wrong power, product or quotient of them shows.
"""

import math

import numpy as np
import pytest

from twoview.errors import InputError
from twoview.physics import bonds, chain, kernels, linear_theory as lt, spam, spam_eam
from twoview.physics.potentials import Lucy, Poly8, make_potential
from twoview.scene.model import PairPotential


# --- harmonic bonds: phi = (k/2)(r - r0)^2, F/r = -k (r - r0)/r, LAMMPS K = k/2 ---------------------------------

def test_harmonic_bonds_at_non_unit_stiffness_and_length():
    k, r0 = 2.5, 1.3
    r = np.array([0.0, 0.65, 1.3, 2.0])
    assert np.allclose(bonds.harmonic_bond_energy(r, k, r0), 1.25 * (r - 1.3) ** 2, rtol=1e-15, atol=0)
    # F/r = -k (r - r0)/r, and 0 at r = 0 (no direction: the formula would divide by zero)
    assert np.allclose(bonds.harmonic_bond_fscalar(r[1:], k, r0), -2.5 * (r[1:] - 1.3) / r[1:], rtol=1e-15, atol=0)
    assert bonds.harmonic_bond_fscalar(np.array([0.0]), k, r0)[0] == 0.0
    assert bonds.lammps_bond_coeff(4.0) == 2.0  # E = K (r - r0)^2 with K = k/2
    spring = bonds.HarmonicSpring(k, r0)
    assert np.allclose(spring.force(r), -2.5 * (r - 1.3), rtol=1e-15, atol=0)  # -dphi/dr
    assert np.allclose(spring.energy(r), 1.25 * (r - 1.3) ** 2, rtol=1e-15, atol=0)
    assert spring.table_range() == pytest.approx((0.05 * 1.3, 3.0 * 1.3), rel=1e-15)


# --- Lucy's weight and the quartic kernel ----------------------------------------------------------------------

LUCY_C = {1: 5 / 4, 2: 5 / math.pi, 3: 105 / (16 * math.pi)}


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_lucy_kernel_in_every_dimension(dim):
    h = 2.5
    r = np.array([0.0, 0.5, 1.25, 2.4, 2.5, 2.6, 4.0])  # inside, at and beyond h
    s = r / h
    c = LUCY_C[dim] / h**dim
    inside = s < 1
    assert kernels.lucy_constant(h, dim) == pytest.approx(c, rel=1e-15)
    assert np.allclose(kernels.lucy_weight(r, h, dim), np.where(inside, c * (1 + 3 * s) * (1 - s) ** 3, 0), atol=0)
    assert np.allclose(kernels.lucy_dwdr(r, h, dim), np.where(inside, -12 * c / h * s * (1 - s) ** 2, 0), atol=0)
    fs = np.where(inside, 12 * c / h**2 * (1 - s) ** 2, 0)
    assert np.allclose(kernels.lucy_fscalar(r, h, dim), fs, atol=0)
    # The fast path: the same F/r and the sum of w; LAMMPS's operation order for (1/r) dw/dr = -F/r.
    f_fast, w_sum = kernels.lucy_rsq(r * r, h, dim)
    assert np.allclose(f_fast, fs, rtol=1e-14, atol=0)
    assert w_sum == pytest.approx(float(np.sum(kernels.lucy_weight(r, h, dim))), rel=1e-14)
    assert np.allclose(kernels.kernel_wfd("lucy", r * r, h, dim), -fs, rtol=1e-13, atol=0)
    assert np.allclose(kernels.kernel_w("lucy", r * r, h, dim), kernels.lucy_weight(r, h, dim), rtol=1e-15, atol=0)
    assert kernels.kernel_self("lucy", h, dim) == pytest.approx(c, rel=1e-15)


def test_lammps_lucy_constants_are_12_c_d():
    # pair_sph_idealgas.cpp's 60/pi (2D) and 315/(4 pi) (3D) are 12 C_d.
    assert kernels.LUCY_WFD_LAMMPS[2] == pytest.approx(12 * 5 / math.pi, rel=1e-15)
    assert kernels.LUCY_WFD_LAMMPS[3] == pytest.approx(12 * 105 / (16 * math.pi), rel=1e-15)


@pytest.mark.parametrize("dim", [2, 3])
def test_quartic_kernel_and_its_derivative(dim):
    h = 1.7
    r = np.array([0.0, 0.4, 1.0, 1.69, 1.7, 2.0])
    q = {2: 5 / math.pi, 3: 2.1541870227086614782}[dim] / h**dim
    t = np.clip(1 - (r / h) ** 2, 0, None)
    assert np.allclose(kernels.quartic_weight_rsq(r * r, h, dim), q * t**4, rtol=1e-12, atol=0)
    # (1/r) dw/dr with w = q (1 - r^2/h^2)^4: -8 q t^3 / h^2
    assert np.allclose(kernels.kernel_wfd("quartic", r * r, h, dim), -8 * q * t**3 / h**2, rtol=1e-12, atol=0)
    assert kernels.kernel_self("quartic", h, dim) == pytest.approx(q, rel=1e-15)


def test_kernels_refuse_what_they_do_not_define():
    assert kernels.check_kernel("lucy", 2) is None and kernels.check_kernel("quartic", 3) is None
    assert kernels.check_kernel("gauss", 2) == "unknown kernel 'gauss'; accepted: lucy, quartic"
    assert kernels.check_kernel("quartic", 1) == "the quartic kernel is defined here in 2D, 3D only, not 1D"
    for f in (kernels.kernel_w, kernels.kernel_wfd):
        with pytest.raises(InputError, match="quartic kernel is defined here in 2D, 3D only, not 1D"):
            f("quartic", np.array([0.1]), 1.0, 1)
        with pytest.raises(InputError, match="unknown kernel 'gauss'"):
            f("gauss", np.array([0.1]), 1.0, 2)


def test_lucy_lepton_expression_writes_the_numbers_out():
    h = 2.5
    assert kernels.lucy_lepton(h, 3) == f"{105 / (16 * math.pi) / h**3!r}*(1+3*r/2.5)*(1-r/2.5)^3"


# --- pair potentials ---------------------------------------------------------------------------------------------

def test_pair_potentials_force_is_minus_the_derivative_of_the_energy():
    r = np.linspace(0.05, 3.2, 40)
    for pot in (Lucy(2.0, 3), Poly8()):
        e = pot.energy
        num = -(e(r + 1e-6) - e(r - 1e-6)) / 2e-6
        assert np.allclose(pot.force(r), num, rtol=1e-6, atol=1e-7)
        assert np.allclose(pot.force(r), pot.fscalar(r) * r, rtol=1e-15, atol=0)
    # (2 - r^2)^8 - 2 (2 - r^2)^4 at r = 0.9 (u = 1.19), zero beyond sqrt 2; F/r = 16 u^7 - 16 u^3
    p = Poly8()
    assert p.energy(np.array([0.9]))[0] == pytest.approx(1.19**8 - 2 * 1.19**4, rel=1e-14)
    assert p.fscalar(np.array([0.9]))[0] == pytest.approx(16 * 1.19**7 - 16 * 1.19**3, rel=1e-14)
    assert p.energy(np.array([1.5]))[0] == 0.0 and p.fscalar(np.array([1.5]))[0] == 0.0
    assert p.cutoff == math.sqrt(2) and p.lepton() == "(2-r^2)^8-2*(2-r^2)^4"
    fs, total = p.evaluate_rsq(np.array([0.81, 0.25, 2.25]))
    assert np.allclose(fs, p.fscalar(np.array([0.9, 0.5, 1.5])), rtol=1e-14, atol=0)
    assert total == pytest.approx(float(np.sum(p.energy(np.array([0.9, 0.5, 1.5])))), rel=1e-14)
    lucy = make_potential(PairPotential(name="lucy", params=(("h", 2.0), ("dim", 3)), cutoff=2.0))
    assert lucy == Lucy(2.0, 3) and lucy.cutoff == 2.0 and lucy.lepton() == kernels.lucy_lepton(2.0, 3)


# --- SPAM: density sums, equations of state, the embedded-atom form ----------------------------------------------

def test_density_sum_counts_each_pair_for_both_particles_with_the_self_term():
    i, j = np.array([0, 0, 1]), np.array([1, 2, 2])
    w = np.array([0.5, 0.25, 0.125])
    m = np.array([1.0, 2.0, 4.0])
    # rho_0 = 1 w0 + 2 (0.5) + 4 (0.25), rho_1 = 2 w0 + 1 (0.5) + 4 (0.125), rho_2 = 4 w0 + 1 (0.25) + 2 (0.125)
    w0 = 0.75
    assert np.allclose(spam.density_sum(i, j, w, m, w0), [0.75 + 1 + 1, 1.5 + 0.5 + 0.5, 3 + 0.25 + 0.25],
                       rtol=1e-15, atol=0)


def test_equations_of_state_and_sound_speeds():
    rho, e = np.array([0.5, 2.0]), np.array([3.0, 0.25])
    assert np.allclose(spam.pressure("hoover-ideal", rho, e, {}), [0.125, 2.0])
    assert np.allclose(spam.pressure("cubic", rho, e, {}), [0.125 - 0.25, 8 - 4])
    assert np.allclose(spam.pressure("ideal-gas", rho, e, {}), [0.4 * 1.5, 0.4 * 0.5])
    tait = {"c0": 3.0, "rho0": 2.0}  # B = c0^2 rho0 / 7 = 18/7
    assert np.allclose(spam.pressure("tait", rho, e, tait), [18 / 7 * (0.25**7 - 1), 0.0], atol=1e-15)
    assert np.allclose(spam.sound_speed("ideal-gas", rho, e, {}), np.sqrt(0.4 * e))  # LAMMPS: sqrt((gamma-1) e)
    assert np.allclose(spam.sound_speed("tait", rho, e, tait), [3.0, 3.0])
    assert np.allclose(spam.sound_speed("hoover-ideal", rho, e, {}), np.sqrt(rho))  # dP/drho = rho
    # cubic: dP/drho = 3 rho^2 - 2 rho, negative (clipped to 0) in the mechanically unstable range rho < 2/3
    assert np.allclose(spam.sound_speed("cubic", rho, e, {}), [0.0, math.sqrt(12 - 4)])
    with pytest.raises(InputError, match="unknown equation of state 'van-der-waals'"):
        spam.pressure("van-der-waals", rho, e, {})
    with pytest.raises(InputError, match="density must be positive; got min -1"):
        spam.pressure("cubic", np.array([-1.0, 1.0]), e, {})


def test_embedded_atom_form_of_the_cubic_fluid():
    h, m = 2.0, 0.5
    w0 = 5 / (math.pi * 4)
    r = np.array([0.0, 1.0, 2.0])
    assert np.allclose(spam_eam.density_function(r, h, m), m * kernels.lucy_weight(r, h, 2), rtol=1e-15, atol=0)
    # F(rho_bar) = m (rho_bar + m w0 - 1)^2 / 2
    assert spam_eam.embedding(np.array([1.2]), h, m)[0] == pytest.approx(0.5 * m * (1.2 + m * w0 - 1) ** 2, rel=1e-14)
    text = spam_eam.setfl_text(h, m, 4.0, nrho=11, nr=5, title="t")
    lines = text.splitlines()
    assert lines[3] == "1 X" and lines[4] == "11 0.4 5 0.5 2.0" and lines[5] == "1 0.5 0.0 none"
    values = [float(v) for ln in lines[6:] for v in ln.split()]
    assert len(values) == 11 + 5 + 5 and values[-5:] == [0.0] * 5  # F on 11 points, f on 5, r*phi = 0
    assert values[0] == pytest.approx(0.5 * m * (m * w0 - 1) ** 2, rel=1e-14)
    assert values[11 + 4] == 0.0 and values[11] == pytest.approx(m * w0, rel=1e-14)  # f(0) = m w(0), f(h) = 0


# --- the chain's normal modes and the integrators' exact errors -----------------------------------------------

def test_chain_frequencies_and_mode_shapes():
    # w_q = 2 sqrt(k/m) |sin(pi q/n)|: with k = 2, m = 0.5, n = 6 the factor is 4
    assert np.allclose(chain.frequencies(6, 2.0, 0.5), 4 * np.abs(np.sin(np.pi * np.arange(6) / 6)), atol=1e-15)
    assert chain.excited_modes(6, "all") == [1, 2, 3] and chain.excited_modes(6, "2") == [2]
    u = chain.displacements(6, "2", 0.3)
    assert np.allclose(u, 0.3 * np.cos(2 * np.pi * 2 * np.arange(6) / 6), atol=1e-15)
    # mode all: sum_q (w_1/w_q) cos(2 pi q i/n), w_1/w_q = sin(pi/6)/sin(pi q/6) = 1, 1/sqrt3, 1/2, scaled to max 0.3
    i = np.arange(6)
    s = sum((0.5 / np.sin(np.pi * q / 6)) * np.cos(2 * np.pi * q * i / 6) for q in (1, 2, 3))
    assert np.allclose(chain.displacements(6, "all", 0.3), 0.3 * s / np.max(np.abs(s)), atol=1e-15)


def test_chain_forces_and_stiffness_at_non_unit_spring():
    k, a, n = 3.0, 1.5, 5
    u = np.array([0.1, -0.2, 0.05, 0.3, -0.1])
    x = (np.arange(n) + 0.5) * a + u
    kmat = chain.stiffness_matrix(n, k)
    assert kmat[0, 0] == 6.0 and kmat[0, 1] == kmat[0, 4] == -3.0 and kmat[0, 2] == 0.0
    f = chain.chain_forces(x, n * a, k, a)
    assert np.allclose(f, k * (np.roll(u, 1) - 2 * u + np.roll(u, -1)), atol=1e-14)  # Hoover's equation times k
    assert np.allclose(f, -kmat @ u, atol=1e-14)


def test_chain_theories():
    # RK4 from rest in mode 1 of n = 4 (w = 2 sin(pi/4) sqrt(k/m) = sqrt2 sqrt(k/m)): per step the energy is
    # multiplied by 1 - y^6/72 + y^8/576, y = w dt; k = 2, m = 0.5: w = 2 sqrt2, dt = 0.1: y^2 = 0.08.
    y2 = 0.08
    g = 1 - y2**3 / 72 + y2**4 / 576
    assert chain.rk4_final_rel_error(4, "1", 0.2, 2.0, 0.5, 0.1, 50) == pytest.approx(g**50 - 1, rel=1e-9)
    expected, allowance = chain.verlet_max_rel_error(4, "1", 2.0, 0.5, 0.1, 50)
    assert expected == pytest.approx(y2 / 4, rel=1e-13) and allowance == pytest.approx(y2 / 4 * y2 / 4 + 5e-14)
    with pytest.raises(ValueError):
        chain.verlet_max_rel_error(4, "all", 2.0, 0.5, 0.1, 50)
    # Stability: w_max dt = 2 sqrt 2 (RK4) or 2 (Verlet); w_max = 2 sqrt(k/m) = 4 for all modes of n = 4
    assert chain.stability_limit(4, "all", 2.0, 0.5, "rk4") == pytest.approx(2 * math.sqrt(2) / 4, rel=1e-15)
    assert chain.stability_limit(4, "all", 2.0, 0.5, "verlet") == pytest.approx(0.5, rel=1e-15)
    assert chain.stability_limit(4, "1", 2.0, 0.5, "verlet") == pytest.approx(2 / (2 * math.sqrt(2)), rel=1e-15)


def test_rk4_energy_loss_and_change_without_cancellation():
    y = np.array([0.01, 0.5, 2 * math.sqrt(2)])
    # the same as 1 - |R|^2 (which loses ~1e-16 absolute to cancellation)
    assert np.allclose(lt.rk4_energy_loss(y), 1 - np.abs(lt.rk4_amplification(1j * y)) ** 2, rtol=1e-9, atol=1e-15)
    assert lt.rk4_energy_loss(0.01) == pytest.approx(1e-12 / 72 - 1e-16 / 576, rel=1e-14)  # kept to full precision
    assert lt.rk4_amplification(2.0) == 1 + 2 + 2 + 8 / 6 + 16 / 24  # R(z) = sum z^k / k!, k <= 4
    # Two modes with energies 1 and 3 (masses 1, stiffness diag(1, 4): w = 1, 2): the weighted change.
    kmat, m = np.diag([1.0, 4.0]), np.ones(2)
    u, v = np.array([math.sqrt(2), math.sqrt(1.5)]), np.zeros(2)  # energies w^2 u^2 / 2 = 1, 3
    steps = np.array([10, 20])
    got = lt.rk4_energy_change(u, v, kmat, m, 0.1, steps)
    c = lt.rk4_energy_loss(np.array([0.1, 0.2]))
    want = [(1 * ((1 - c[0]) ** s - 1) + 3 * ((1 - c[1]) ** s - 1)) / 4 for s in steps]
    assert np.allclose(got, want, rtol=1e-10, atol=0)
    assert lt.rk4_energy_ratio(u, v, kmat, m, 0.1, 10) == pytest.approx(1 + want[0], rel=1e-14)


def test_normal_modes_with_unequal_masses_and_the_shadow_energy():
    kmat, m = np.array([[2.0, -1.0], [-1.0, 2.0]]), np.array([1.0, 4.0])
    w, q = lt.normal_modes(kmat, m)
    # det(K - w^2 M) = 0: (2 - w^2)(2 - 4 w^2) - 1 = 0 -> 4 w^4 - 10 w^2 + 3 = 0
    assert np.allclose(np.sort(w**2), [(10 - math.sqrt(52)) / 8, (10 + math.sqrt(52)) / 8], rtol=1e-13)
    e, w2 = lt.modal_energies(np.array([0.3, -0.1]), np.array([0.2, 0.5]), kmat, m)
    u, v = np.array([0.3, -0.1]), np.array([0.2, 0.5])
    assert e.sum() == pytest.approx(0.5 * np.sum(m * v * v) + 0.5 * u @ kmat @ u, rel=1e-13)
    # K + Phi - (dt^2/8) sum |F|^2 / m for 3 particles in 2D and in 1D
    f2 = np.array([[1.0, 2.0], [0.5, -1.0], [0.0, 3.0]])
    masses = np.array([1.0, 2.0, 4.0])
    shadow = 10.0 + 2.0 - 0.01 / 8 * (5 / 1 + 1.25 / 2 + 9 / 4)
    assert lt.verlet_shadow_energy(10.0, 2.0, f2, masses, 0.1) == pytest.approx(shadow, rel=1e-15)
    f1 = np.array([1.0, 2.0, 3.0])
    assert lt.verlet_shadow_energy(1.0, 0.0, f1, masses, 0.2) == pytest.approx(1 - 0.005 * (1 + 2 + 9 / 4), rel=1e-15)
    assert lt.rk4_stability_limit() == 2 * math.sqrt(2) and lt.verlet_stability_limit() == 2.0


def test_default_dimension_is_two():
    # Lucy's C_2 = 5/pi and the quartic's Q_2 = 5/pi when no dimension is given.
    h = 1.5
    assert kernels.lucy_constant(h) == 5 / math.pi / h**2
    r = np.array([0.3])
    assert kernels.lucy_weight(r, h)[0] == kernels.lucy_weight(r, h, 2)[0]
    assert kernels.lucy_rsq(r * r, h)[1] == kernels.lucy_rsq(r * r, h, 2)[1]
    assert kernels.quartic_weight_rsq(r * r, h)[0] == kernels.quartic_weight_rsq(r * r, h, 2)[0]
    assert kernels.quartic_wfd_rsq(r * r, h)[0] == kernels.quartic_wfd_rsq(r * r, h, 2)[0]
    assert kernels.lucy_lepton(h) == kernels.lucy_lepton(h, 2) != kernels.lucy_lepton(h, 3)
    assert Lucy(h).evaluate_rsq(r * r)[0][0] == kernels.lucy_fscalar(r, h, 2)[0]
    fs3, _ = Lucy(h, 3).evaluate_rsq(r * r)  # the potential passes its own dimension on
    assert fs3[0] == pytest.approx(kernels.lucy_fscalar(r, h, 3)[0], rel=1e-15)


@pytest.mark.parametrize("dim", [2, 3])
def test_lucy_wfd_uses_lammps_constant_and_order(dim):
    # The smooth-particle force must round as LAMMPS's pair styles do: -K w^2 / h^6 (/ h in 3D), w = h - r,
    # K = 60/pi (2D) or 315/(4 pi) (3D), evaluated as LAMMPS writes it (pair_sph_idealgas.cpp).
    h = 2.5
    r2 = np.array([0.0, 0.49, 2.25, 6.0, 6.25, 7.0])
    w = np.clip(h - np.sqrt(r2), 0.0, None)
    ihsq = 1.0 / (h * h)
    want = -kernels.LUCY_WFD_LAMMPS[dim] * w * w * ihsq * ihsq * ihsq
    if dim == 3:
        want = want * (1.0 / h)
    assert np.array_equal(kernels.lucy_wfd_lammps(r2, h, dim), want)


def test_rpa_against_an_independent_quadrature():
    # Phi/N = rho/2 - (1/2) int d^2k/(2 pi)^2 (rho/T) phi^2 / (1 + rho phi/T), phi(k) = 2 pi int w(r) J0(kr) r dr:
    # here by adaptive quadrature in r and in k (the code uses Gauss-Legendre in r and the trapezoid rule in k).
    from scipy.integrate import quad
    from scipy.special import j0

    from twoview.physics.lucy_fluid import expanded_rpa_partition, rpa_partition, rpa_potential_energy

    h, rho, temp = 3.0, 1.0, 1.5

    def phi_hat(k):
        return 2 * np.pi * quad(lambda r: float(kernels.lucy_weight(r, h)) * j0(k * r) * r, 0, h, limit=200)[0]

    g = rho / temp

    def integrand(k):
        p = phi_hat(k)
        return g * p * p / (1 + g * p) * k / (2 * np.pi)

    tail = quad(integrand, 0, 40.0 / h, limit=400)[0]  # phi^ decays as k^-5: beyond 40/h the rest is < 1e-9
    assert rpa_potential_energy(rho, temp, h) == pytest.approx(rho / 2 - tail / 2, rel=1e-6)
    # Weak coupling at T != 1: the correction tends to -(rho/2T) int w^2 d^2r.
    i2 = quad(lambda r: float(kernels.lucy_weight(r, h)) ** 2 * 2 * np.pi * r, 0, h)[0]
    assert rpa_potential_energy(1e-3, 2.5, h) - 5e-4 == pytest.approx(-1e-3 / 5.0 * i2, rel=2e-3)
    # The partition solves T + Phi/N(T) = E/N; after the fourfold expansion the density is rho0/4.
    part = rpa_partition(1.0, 2.0, h)
    assert part["pe_per_particle"] == pytest.approx(rpa_potential_energy(1.0, part["ke_per_particle"], h), rel=1e-12)
    assert expanded_rpa_partition(4.0, 2.0, h) == rpa_partition(1.0, 2.0, h)


def test_edge_cases_of_the_smooth_particle_sums():
    # A particle in no pair keeps its self term only, also when it is the last one.
    i, j, w = np.array([0]), np.array([1]), np.array([0.5])
    assert np.allclose(spam.density_sum(i, j, w, np.array([1.0, 1.0, 2.0]), 0.25), [0.75, 0.75, 0.5])
    # The ideal gas is defined at e = 0 (no pressure), not below.
    assert spam.pressure("ideal-gas", np.array([1.0]), np.array([0.0]), {})[0] == 0.0


def test_setfl_header_lines():
    text = spam_eam.setfl_text(2.0, 1.0, 4.0, nrho=3, nr=3)
    lines = text.splitlines()
    assert lines[:3] == ["# ", "# SPAM with P = rho^3 - rho^2 as EAM: F(rho) = m (rho + m w0 - 1)^2/2, f = m w",
                         "# pair term zero"]
    full = spam_eam.setfl_text(2.0, 1.0, 4.0).splitlines()
    assert full[4] == f"20001 {4.0 / 20000!r} 6001 {2.0 / 6000!r} 2.0"  # the default grids of the facts file


def test_verlet_bound_refuses_all_modes_by_name():
    with pytest.raises(ValueError, match=r"^the \(w dt\)\^2/4 bound holds for a single mode only$"):
        chain.verlet_max_rel_error(8, "all", 1.0, 1.0, 0.1, 10)


def test_bond_force_of_integer_lengths():
    # Lengths may come as integers (a table's grid): F/r = -k (r - r0)/r all the same, as floats.
    f = bonds.harmonic_bond_fscalar(np.array([0, 1, 2]), 2.5, 1.5)
    assert f.dtype == np.float64 and np.allclose(f, [0.0, 1.25, -0.625], rtol=1e-15, atol=0)
