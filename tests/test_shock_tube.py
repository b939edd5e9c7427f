"""The SPH shock tube: LAMMPS's own example through twoview, summation density on both engines, profile errors."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from twoview.analysis.shock import convergence_order, profile_errors
from twoview.cli import main
from twoview.comparison import compare_runs
from twoview.engines import get_engine
from twoview.engines.lammps.capabilities import caveats, unsupported
from twoview.engines.lammps.sph_deck import write_sph_deck
from twoview.engines.reference.system import System
from twoview.errors import InputError
from twoview.physics import riemann
from twoview.physics.kernels import kernel_self, quartic_weight_rsq
from twoview.rundir import read_thermo
from twoview.scene.model import SmoothParticles
from twoview.scenes import load_scene

LEFT, RIGHT = riemann.State(1.0, 0.0, 1.0), riemann.State(0.25, 0.0, 0.25)

# Thermo of LAMMPS's own example, examples/PACKAGES/sph/shock_tube/log.26Oct2026.shock2d.g++.1 (and .g++.4, which
# prints the same digits on 4 ranks): step, c_ke, c_esph, v_etot as printed there.
EXAMPLE_LOG = [
    (10, 1.1118997, 2768.8879, 2769.9998),
    (100, 37.086145, 2732.912, 2769.9981),
    (200, 77.341874, 2692.6561, 2769.9979),
    (300, 117.62969, 2652.3682, 2769.9979),
    (400, 157.95295, 2612.0449, 2769.9979),
]


def test_lammps_run_reproduces_the_example_log(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "shock-tube", "--engine", "lammps", "-q", "-o", str(out)]) == 0
    th = read_thermo(out)
    for step, ke, esph, etot in EXAMPLE_LOG:
        k = int(np.flatnonzero(th["step"] == step)[0])
        # the log prints 8 significant digits: agreement to its rounding
        assert th["ke"][k] == pytest.approx(ke, rel=6e-8)
        assert th["pe"][k] == pytest.approx(esph, rel=6e-8)
        assert th["etotal"][k] == pytest.approx(etot, rel=6e-8)
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok" and s["n_particles"] == 2008  # 251 columns x 8 rows, as the example's create_atoms
    assert s["parameters"]["left"] == {"rho": 1.0, "u": 0.0, "p": 1.0}
    assert s["parameters"]["right"] == {"rho": 0.25, "u": 0.0, "p": 0.25}
    assert s["parameters"]["x0"] == 0.5 and s["parameters"]["gamma"] == 1.4
    assert any("viscosity[j][i]" in w for w in s["warnings"])  # the two-type caveat of sph/idealgas
    # mean |rho - exact| over the wave region: LAMMPS's example against the exact solution (p* = 0.48212)
    assert s["observables"]["rho_mean_abs"] < 0.05 and s["observables"]["rho_l1"] < s["observables"]["rho_l1_bound"]


def test_example_scene_matches_the_example_setup():
    scene = load_scene("shock-tube")
    p = scene.particles
    # LAMMPS's example: type 1 (x <= 0) mass 1, e 2.5 per particle; type 2 (x >= 1) mass 0.25, e 0.625 per particle
    assert np.sum(p.types == 1) == 808 and np.sum(p.types == 2) == 1200
    assert set(p.masses[p.types == 1]) == {1.0} and set(p.masses[p.types == 2]) == {0.25}
    assert np.allclose(p.masses * p.energy, np.where(p.types == 1, 2.5, 0.625), rtol=1e-15)
    assert np.all(p.positions[p.types == 1, 0] <= 0.0) and np.all(p.positions[p.types == 2, 0] >= 1.0)
    deck = write_sph_deck(scene).text
    for line in ("pair_style hybrid/overlay sph/rhosum 1 sph/idealgas", "pair_coeff * * sph/rhosum 4.0",
                 "pair_coeff * * sph/idealgas 0.75 4.0", "fix twv_frozen all setforce NULL 0.0 NULL",
                 "boundary s p p", "neighbor 0.5 bin", "atom_modify map array\n", "timestep 0.05"):
        assert line in deck
    assert "2 atom types" in write_sph_deck(scene).data


def test_conductivity_adds_lammps_heat_conduction_to_the_deck():
    deck = write_sph_deck(load_scene("shock-tube", ["conductivity=0.5"])).text
    assert "pair_style hybrid/overlay sph/rhosum 1 sph/idealgas sph/heatconduction" in deck
    assert "pair_coeff * * sph/heatconduction 0.5 4.0" in deck
    assert "sph/heatconduction" not in write_sph_deck(load_scene("shock-tube")).text


def test_summation_density_is_the_quartic_sum_with_its_self_term():
    # rho_i = sum_j m_j W(r_ij) over all j including i (sph/rhosum), W = 5/(pi h^2)(1 - r^2/h^2)^4: brute force
    scene = load_scene("shock-tube", ["x_min=-6", "x_max=7"])
    p, h = scene.particles, 4.0
    rho = System(scene).summation_density(p.positions)
    d = p.positions[:, None, :] - p.positions[None, :, :]
    d[..., 1] -= 8.0 * np.round(d[..., 1] / 8.0)  # periodic width 8
    r2 = np.sum(d * d, axis=2)
    w = np.where(r2 < h * h, 5.0 / (np.pi * h * h) * (1.0 - r2 / (h * h)) ** 4, 0.0)
    assert np.allclose(rho, w @ p.masses, rtol=1e-13, atol=0)
    assert kernel_self("quartic", h, 2) == pytest.approx(5.0 / (np.pi * 16.0), rel=1e-15)
    assert quartic_weight_rsq(np.array([h * h]), h, 2)[0] == 0.0
    assert not get_engine("reference").unsupported(scene)


def test_lammps_accepts_quartic_summation_and_refuses_lucy_summation():
    scene = load_scene("shock-tube")
    assert unsupported(scene) == []
    sph = scene.interactions[0]
    lucy = dataclasses.replace(scene, interactions=(dataclasses.replace(sph, density_kernel="lucy"),))
    assert any("sph/rhosum sums with the quartic kernel" in r for r in unsupported(lucy))
    assert isinstance(sph, SmoothParticles) and sph.density == "summation"


def test_two_type_viscosity_caveat_only_where_it_applies():
    assert caveats(load_scene("shock-tube"))
    assert not caveats(load_scene("shock-tube", ["layout=equal-mass"]))  # one type
    assert not caveats(load_scene("shock-tube", ["viscosity=0"]))
    # sph/taitwater's init_one symmetrises its viscosity (src/SPH/pair_sph_taitwater.cpp): no caveat there
    scene = load_scene("shock-tube")
    tait = dataclasses.replace(scene.interactions[0], eos="tait", eos_params=(("c0", 10.0), ("rho0", 1.0)))
    assert not caveats(dataclasses.replace(scene, interactions=(tait,)))


def test_equal_mass_layout_runs_step_for_step_on_both_engines(tmp_path):
    sets = ["--set", "layout=equal-mass", "--set", "x_min=-30", "--set", "x_max=40"]
    for e in ("reference", "lammps"):
        assert main(["run", "shock-tube", "--engine", e, "--steps", "60", "--dump-every", "20", "-q",
                     "-o", str(tmp_path / e), *sets]) == 0
    rec, _ = compare_runs(tmp_path / "reference", tmp_path / "lammps")
    # the same equations and update order: rounding only
    assert rec["max_position_difference"] < 1e-12 and rec["max_velocity_difference"] < 1e-12
    assert rec["max_column_difference"]["rho"] < 1e-12 and rec["max_column_difference"]["e"] < 1e-12
    scene = load_scene("shock-tube", ["layout=equal-mass"])
    assert set(scene.particles.types) == {1} and np.ptp(scene.particles.masses) == 0.0
    # the right lattice is twice as coarse: 4 rows of spacing 2 carry density 1/4 with the left mass 1
    right = scene.particles.positions[:, 0] > 0.5
    assert len(np.unique(scene.particles.positions[right, 1])) == 4


@pytest.mark.parametrize("sets, message", [
    (["layout=equal-mass", "case=sod"], "rho_left / rho_right = k^2"),
    (["rows=7"], "narrower than 2 h"),
    (["x_min=1"], "on both sides of the diaphragm"),
    (["h_over_spacing=0.5"], "h_over_spacing must be a number at least 1"),
])
def test_bad_tubes_are_refused_by_name(sets, message):
    with pytest.raises(InputError, match=message.replace("(", r"\(").replace("^", r"\^")):
        load_scene("shock-tube", sets)


def test_profile_errors_of_the_exact_solution_and_of_a_shifted_one():
    t, x0, h = 20.0, 0.5, 4.0
    x = np.linspace(-60.0, 80.0, 140001)
    rho, u, p = riemann.solution(LEFT, RIGHT, 1.4, x, t, x0)
    vol = np.full_like(x, (x[1] - x[0]) * 8.0)  # rows of width 8: area per particle dx * 8
    exact = profile_errors(x, rho, u, p, vol, 8.0, LEFT, RIGHT, 1.4, t, x0, 2 * h, h)
    assert exact["rho"]["l1"] == 0.0 and exact["u"]["mean_abs"] == 0.0
    # the profile of an exact solution half a unit late: its L1 is, to the quadrature error, the integral of the
    # shift's error; for the shock (the rightmost jump) and the contact each jump D moved by dx costs D dx.
    star = riemann.star_region(LEFT, RIGHT, 1.4)
    fronts = riemann.wave_fronts(LEFT, RIGHT, 1.4, t, x0)
    rho_s, _, _ = riemann.solution(LEFT, RIGHT, 1.4, x - 0.5 * (fronts["right_head"] - x0) / t, t, x0)
    moved = profile_errors(x, rho_s, u, p, vol, 8.0, LEFT, RIGHT, 1.4, t, x0, 2 * h, h)
    assert moved["rho"]["l1"] > 0.0
    # total variation of the exact density: monotone from 1 to 0.25, so TV = 0.75 and the bound is h 0.75 / L
    length = fronts["right_head"] - fronts["left_head"]
    assert exact["rho"]["l1_bound"] == pytest.approx(h * 0.75 / length, rel=1e-9)
    # u rises from 0 to u* through the fan and falls back to 0 at the shock: TV(u) = 2 u*
    assert exact["u"]["l1_bound"] == pytest.approx(h * 2 * star.u / length, rel=1e-9)
    assert exact["length"] == pytest.approx(length) and star.p == pytest.approx(0.48212, abs=5e-6)


def test_profile_error_of_a_displaced_contact_is_its_area():
    # a pure contact (equal pressure and velocity: both other waves have zero strength) moving at u = 1, the
    # profile's jump D = 0.5 displaced by d: L1 = D d / L exactly, L the head-to-head width (u + c_R) - (u - c_L)
    left, right = riemann.State(1.0, 1.0, 1.0), riemann.State(0.5, 1.0, 1.0)
    t, x0, d = 1.0, 0.0, 0.3
    x = (np.arange(-40000, 40000) + 0.5) * 1e-4
    rho = np.where(x < x0 + 1.0 * t + d, 1.0, 0.5)
    vol = np.full_like(x, 1e-4)
    out = profile_errors(x, rho, np.ones_like(x), np.ones_like(x), vol, 1.0, left, right, 1.4, t, x0, 0.5, 1.0)
    length = 2.0 * np.sqrt(1.4) * (1.0 + np.sqrt(2.0)) / 2.0  # c_L + c_R = sqrt(1.4) + sqrt(2.8)
    assert out["length"] == pytest.approx(length, rel=1e-9)
    assert out["rho"]["l1"] == pytest.approx(0.5 * d / length, rel=1e-3)
    assert out["u"]["l1"] == 0.0 and out["p"]["l1"] == 0.0


def test_convergence_order_is_the_log_log_slope():
    s = np.array([1.0, 0.5, 0.25])
    assert convergence_order(s, 0.03 * s) == pytest.approx(1.0, rel=1e-12)
    assert convergence_order(s, 0.03 * s ** 0.5) == pytest.approx(0.5, rel=1e-12)
    assert convergence_order([1.0], [0.1]) is None and convergence_order(s, [0.0, 0.0, 0.0]) is None


def test_profile_errors_region_and_refusals():
    t, x0, h = 20.0, 0.5, 4.0
    fronts = riemann.wave_fronts(LEFT, RIGHT, 1.4, t, x0)
    lo, hi = fronts["left_head"] - 2 * h, fronts["right_head"] + 2 * h
    x = np.array([lo - 1e-9, lo, 0.0, hi, hi + 1e-9])  # the region's ends belong to it
    rho, u, p = riemann.solution(LEFT, RIGHT, 1.4, x, t, x0)
    out = profile_errors(x, rho, u, p, np.ones(5), 8.0, LEFT, RIGHT, 1.4, t, x0, 2 * h, h)
    assert out["region"] == pytest.approx([lo, hi], rel=1e-15) and out["n_in_region"] == 3
    for k, name in enumerate(("x", "rho", "u", "p", "volume")):
        arrays = [x.copy(), rho.copy(), u.copy(), p.copy(), np.ones(5)]
        arrays[k][2] = np.nan
        with pytest.raises(ValueError, match=f"non-finite {name}:"):
            profile_errors(*arrays, 8.0, LEFT, RIGHT, 1.4, t, x0, 2 * h, h)
    with pytest.raises(ValueError, match="no particle lies in the wave region"):
        profile_errors(np.array([500.0]), *(np.ones(1),) * 4, 8.0, LEFT, RIGHT, 1.4, t, x0, 2 * h, h)


def test_convergence_order_leaves_out_unusable_points():
    # a zero spacing or a zero / non-finite error has no logarithm: the slope uses the other points
    assert convergence_order([0.0, 1.0, 0.5], [0.1, 0.04, 0.02]) == pytest.approx(1.0, rel=1e-12)
    assert convergence_order([1.0, 0.5, 0.25], [0.04, 0.02, np.inf]) == pytest.approx(1.0, rel=1e-12)
    assert convergence_order([1.0, 1.0], [0.04, 0.02]) is None  # no spread in the spacing
