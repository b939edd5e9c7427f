"""Hoover's surface energy kappa sum |grad_i rho_i|^2 (section VI): its forces, and smooth particles with gravity."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from twoview.engines import get_engine
from twoview.engines.lammps.capabilities import md_equivalent, unsupported
from twoview.neighbors import pairs_within
from twoview.physics.kernels import lucy_d2wdr2, lucy_dwdr, lucy_weight
from twoview.physics.spam import density_sum
from twoview.physics.surface_tension import density_gradients, surface_energy_and_forces
from twoview.scene.model import Box, Gravity, MirrorWall, Particles, SmoothParticles
from twoview.scenes import load_scene
from twoview.workflows.run import run_scene

H = 2.0
RNG = np.random.default_rng(3)
X = RNG.uniform(0.0, 8.0, (60, 2))
M = RNG.uniform(0.5, 1.5, 60)


def _pairs(x):
    i, j, d, r = pairs_within(x, [0.0, 0.0], [8.0, 8.0], [False, False], H)
    return i, j, d, r * r


def _energy(x, kappa=0.1):
    return surface_energy_and_forces(*_pairs(x), M, H, kappa, 2)[0]


def test_lucy_second_derivative_is_the_derivative_of_the_first():
    r = np.linspace(0.0, 1.2 * H, 25)
    eps = 1e-6
    numeric = (lucy_dwdr(r + eps, H) - lucy_dwdr(r - eps, H)) / (2 * eps)
    inside = np.abs(r - H) > 2 * eps  # w'' is continuous at h, but the central difference straddles the kink of w'''
    assert np.allclose(lucy_d2wdr2(r, H)[inside], numeric[inside], rtol=0, atol=1e-8)


def test_density_gradient_is_the_derivative_of_the_summation_density():
    # grad_i rho_i with the other particles held: central differences of rho_i = m_i w(0) + sum_j m_j w(r_ij)
    grad = density_gradients(*_pairs(X), M, H, 2)
    eps = 1e-6
    for k in (0, 17, 42):
        for a in (0, 1):
            xp, xm = X.copy(), X.copy()
            xp[k, a] += eps
            xm[k, a] -= eps
            rho = [density_sum(*(_pairs(y)[:2]), lucy_weight(np.sqrt(_pairs(y)[3]), H), M, lucy_weight(0.0, H))[k]
                   for y in (xp, xm)]
            assert grad[k, a] == pytest.approx((rho[0] - rho[1]) / (2 * eps), rel=1e-7, abs=1e-9)


def test_forces_are_the_exact_gradient_of_the_surface_energy():
    energy, forces = surface_energy_and_forces(*_pairs(X), M, H, 0.1, 2)
    # Phi_s = kappa sum |G_i|^2 with G from the function above
    grad = density_gradients(*_pairs(X), M, H, 2)
    assert energy == pytest.approx(0.1 * np.sum(grad * grad), rel=1e-14)
    eps, numeric = 1e-6, np.zeros_like(X)
    for k in range(len(X)):
        for a in (0, 1):
            xp, xm = X.copy(), X.copy()
            xp[k, a] += eps
            xm[k, a] -= eps
            numeric[k, a] = -(_energy(xp) - _energy(xm)) / (2 * eps)
    # central differences: error ~ eps^2 f''' plus rounding ~1e-16 |Phi| / eps
    assert np.abs(forces - numeric).max() < 1e-7 * np.abs(forces).max()
    # each pair's forces are equal and opposite: the total vanishes to rounding
    assert np.abs(forces.sum(axis=0)).max() < 1e-13 * np.abs(forces).max() * len(X)
    # and the energy is quadratic in kappa's coefficient: forces scale with kappa
    assert np.allclose(surface_energy_and_forces(*_pairs(X), M, H, 0.3, 2)[1], 3 * forces, rtol=1e-13, atol=0)


def _blob(dt, steps, kappa=0.1):
    """A 6 x 6 patch of P = rho^3 - rho^2 smooth particles (spacing 1, mass 1, h = 3) falling under gravity towards a
    mirror wall it does not reach in these runs, with the surface energy: every force a gradient of the potential
    Phi_s + sum m g y + wall, and the internal energy tracks the pressure's work."""
    base = load_scene("spam-free-expansion", ["n=256", "h=2", "eos=cubic"], {"dt": dt, "steps": steps,
                                                                              "integrator": "rk4"})
    i, j = np.meshgrid(np.arange(6), np.arange(6), indexing="ij")
    x = np.column_stack([i.ravel(), j.ravel() + 0.3]).astype(float) + np.random.default_rng(7).uniform(-0.05, 0.05, (36, 2))
    sph = SmoothParticles(kernel="lucy", h=3.0, eos="cubic", density="summation", surface_tension=kappa)
    return dataclasses.replace(base, box=Box(lo=(-10.0, -5.0), hi=(16.0, 21.0), periodic=(False, False)),
                               particles=Particles.create(x, np.zeros_like(x), 1.0, density=1.0, energy=0.0),
                               interactions=(sph,), fields=(Gravity(0.05),), walls=(MirrorWall(position=-3.0),),
                               outputs=dataclasses.replace(base.outputs, dump_every=steps, thermo_every=1))


def _energy_errors(tmp_path, kappa, runs):
    out = []
    for k, (dt, steps) in enumerate(runs):
        s = run_scene(_blob(dt, steps, kappa), tmp_path / f"k{kappa}-{k}", "reference", progress=False)
        assert s["status"] == "ok"
        out.append(s["energy"]["max_abs_rel_error"])
    return out


def test_rk4_energy_error_with_gravity_is_fourth_order(tmp_path):
    # without the surface energy every force is C^1 or smoother (Lucy's w'' is continuous): classic RK4's energy
    # error of a conservative system scales as dt^4, 16 between dt and dt/2 (measured 15.9 and 16.9)
    e = _energy_errors(tmp_path, 0.0, ((0.1, 100), (0.05, 200), (0.025, 400)))
    assert e[0] / e[1] == pytest.approx(16.0, rel=0.25) and e[1] / e[2] == pytest.approx(16.0, rel=0.25)


def test_rk4_energy_error_with_the_surface_energy_converges_at_second_order(tmp_path):
    # The surface forces carry Lucy's w'', whose derivative jumps at r = h (w''' = -24 C / h^3 inside, 0 beyond):
    # the forces are only Lipschitz where pairs cross h, and each crossing costs RK4 a local error O(dt^2) instead
    # of O(dt^5), so the energy error falls as dt^2 on average.  Single halvings scatter (2.6, 0.3, 3.3 measured),
    # since the largest error is set by individual crossings; the mean order over three halvings is 2.1.
    e = _energy_errors(tmp_path, 0.1, ((0.1, 100), (0.05, 200), (0.025, 400), (0.0125, 800)))
    assert 1.5 <= np.log2(e[0] / e[3]) / 3.0 <= 3.0
    assert max(e) < 1e-6


def test_lammps_writes_the_surface_energy_only_where_it_is_exact():
    scene = dataclasses.replace(_blob(0.05, 10), run=dataclasses.replace(_blob(0.05, 10).run, integrator="verlet"))
    sph = scene.interactions[0]
    route, offset = md_equivalent(scene, sph)
    assert route.interactions[0].kind == "eam" and route.interactions[0].surface_tension == 0.1 and offset == 0.0
    assert not unsupported(scene)
    # P = rho^2/2 has no exact MD form with the surface energy, and meam/spline maps one type to each element
    ideal = dataclasses.replace(scene, interactions=(dataclasses.replace(sph, eos="hoover-ideal"),))
    assert md_equivalent(ideal, ideal.interactions[0]) is None
    assert any("surface energy" in r for r in unsupported(ideal))
    two = dataclasses.replace(scene, particles=dataclasses.replace(scene.particles,
                                                                   types=1 + (np.arange(36) % 2)))
    assert md_equivalent(two, sph) is None
    assert not get_engine("reference").unsupported(scene)
    quartic = dataclasses.replace(scene, interactions=(dataclasses.replace(sph, kernel="quartic"),))
    assert any("written for Lucy's weight" in r for r in get_engine("reference").unsupported(quartic))


def test_meam_spline_file_holds_the_mapping():
    from twoview.physics.spam_eam import meam_spline_text, surface_phi
    h, m, kappa = 3.0, 0.25, 0.1
    lines = meam_spline_text(h, m, kappa, knots=11).splitlines()
    assert lines[1] == "meam/spline 1 X"
    # five splines: phi (11 knots), rho, U, f, g (2 knots each)
    assert [lines[k] for k in (2, 16, 21, 26, 31)] == ["spline3eq"] * 5
    # phi's end slopes 4 kappa m^2 w' w'' vanish at 0 (w' = 0) and at h (w' = w'' = 0); rho = 0 everywhere
    assert lines[4] == "0.0 0.0" and lines[18] == "0.0 0.0" and lines[19:21] == ["0.0 0.0 0.0", "3.0 0.0 0.0"]
    phi = np.array([[float(v) for v in row.split()] for row in lines[5:16]])
    r = np.linspace(0, h, 11)
    # phi = 2 kappa m^2 w'^2, with Lucy's w' = -12 C q (1 - q)^2 / h, C = 5 / (pi h^2)
    c = 5.0 / (np.pi * h * h)
    q = r / h
    assert np.allclose(phi[:, 1], 2 * kappa * m * m * (12 * c * q * (1 - q) ** 2 / h) ** 2, rtol=1e-14, atol=1e-300)
    assert np.allclose(surface_phi(r, h, m, kappa), phi[:, 1], rtol=1e-14, atol=1e-300)
    # f = m w': end slopes m w''(0) = -12 m C / h^2 and 0
    assert [float(v) for v in lines[28].split()] == pytest.approx([-12 * m * c / h**2, 0.0], rel=1e-14)
    # U(n) = 2 kappa n (slopes 2 kappa at both ends), g(c) = c
    assert [float(v) for v in lines[23].split()] == pytest.approx([2 * kappa, 2 * kappa], rel=1e-14)
    assert [float(v.split()[1]) for v in lines[34:36]] == [-1.0, 1.0]
    with pytest.raises(ValueError, match="at least 2 knots"):
        meam_spline_text(h, m, kappa, knots=1)
    two = meam_spline_text(h, m, kappa, knots=2).splitlines()  # the smallest spline LAMMPS reads
    assert two[3] == "2" and two[5:7] == ["0.0 0.0 0.0", "3.0 0.0 0.0"] and two[-1] == "1.0 1.0 0.0"


def test_lammps_surface_energy_matches_the_reference_step_for_step(tmp_path):
    from twoview.comparison import compare_runs
    base = _blob(0.05, 50)
    scene = dataclasses.replace(base, run=dataclasses.replace(base.run, integrator="verlet"),
                                outputs=dataclasses.replace(base.outputs, dump_every=10, thermo_every=10))
    for eng in ("reference", "lammps"):
        assert run_scene(scene, tmp_path / eng, eng, progress=False)["status"] == "ok"
    rec, _ = compare_runs(tmp_path / "reference", tmp_path / "lammps")
    # the same equations; LAMMPS's only approximation is the interpolation of its tables (setfl f and F, 30001
    # r points; meam/spline phi, 5001 knots: ~1e-10 of the force each) and rounding: measured 1.3e-12 after 50
    # steps of velocity Verlet
    assert rec["max_position_difference"] < 1e-9
    # without the surface energy the trajectories part by far more than that: the term is in the deck
    plain = dataclasses.replace(scene, interactions=(dataclasses.replace(scene.interactions[0], surface_tension=0.0),))
    assert run_scene(plain, tmp_path / "plain", "lammps", progress=False)["status"] == "ok"
    assert compare_runs(tmp_path / "plain", tmp_path / "lammps")[0]["max_position_difference"] > 1e-4
    deck = (tmp_path / "lammps" / "in.lmp").read_text()
    assert "pair_style hybrid/overlay eam/alloy meam/spline" in deck
