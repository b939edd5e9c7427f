"""Numerical stability at the extremes: each case asserts what the engines must do there."""

import math

import numpy as np
import pytest

from twoview.comparison import compare_runs
from twoview.workflows.run import run_scene
from twoview.rundir import read_thermo
from twoview.scenes import load_scene

# Linear stability of the all-mode chain (w_max = 2): RK4 stable for dt <= 2 sqrt 2 / 2 = 1.41421,
# velocity Verlet for dt < 2 / 2 = 1 (twoview.physics.linear_theory).
LIMITS = [("reference", "rk4", 1.41, 1.42), ("reference", "verlet", 0.995, 1.005), ("lammps", "verlet", 0.995, 1.005)]


@pytest.mark.parametrize("engine,integrator,below,above", LIMITS)
def test_dt_just_below_and_above_the_theoretical_limit(tmp_path, engine, integrator, below, above):
    sets = ["mode=all", "amplitude=0.3", f"integrator={integrator}", "steps=5000", "dump_every=5000"]
    ok = run_scene(load_scene("chain", sets + [f"dt={below}"]), tmp_path / "below", engine, progress=False)
    bad = run_scene(load_scene("chain", sets + [f"dt={above}"]), tmp_path / "above", engine, progress=False)
    # Below the limit no mode grows, and the final energy is the exact linear theory's (physics.linear_theory):
    # RK4 damps every mode by |R(i w dt)|^(2n) < 1; Verlet keeps each mode started at rest within
    # -(w dt)^2/4 <= E/E0 - 1 <= 0, so the total within [-(w_max dt)^2/4, 0] with w_max = 2.
    assert ok["status"] == "ok"
    final = ok["energy"]["final_rel_error"]
    assert abs(ok["observables"]["final_rel_error_minus_predicted"]) < 1e-10
    if integrator == "verlet":
        assert -(2 * below) ** 2 / 4 <= final <= 1e-12
    else:
        assert ok["observables"]["predicted_final_rel_error"] < 0 and final < 0
    assert bad["status"] == "unstable" and bad["steps_completed"] < 5000
    assert "step" in bad["message"] and "dt" in bad["message"]


def collision(*sets):
    return load_scene("collision", list(sets))


def test_two_lucy_particles_at_zero_separation(tmp_path):
    # Reference: F/r is finite at r = 0 (12 C/h^4), and F = 0 there by symmetry; the pair sits at phi(0).
    s = run_scene(collision("separation=0", "speed=0", "steps=200"), tmp_path / "ref", "reference", progress=False)
    th = read_thermo(tmp_path / "ref")
    assert s["status"] == "ok" and th["pe"][0] == pytest.approx(5 / (9 * math.pi), rel=1e-14)  # phi(0), h = 3
    assert s["energy"]["max_abs_rel_error"] < 1e-14
    # With relative motion they fly apart, phi(0) turned into kinetic energy of relative motion:
    # (1/4) v^2 = (1/4) v0^2 + phi(0) (reduced mass 1/2), once they are out of range (r > h = 3 at t = 10).
    s = run_scene(collision("separation=0", "speed=0.5", "time=10"), tmp_path / "pass", "reference", progress=False)
    assert 3.0 < s["observables"]["final_separation"] < 10.0
    # (velocity Verlet at dt = 0.01 holds the energy to ~1e-6 here)
    assert s["observables"]["final_relative_speed"] == pytest.approx(math.sqrt(0.25 + 4 * 5 / (9 * math.pi)),
                                                                     rel=1e-5)
    # LAMMPS's lepton divides by r: r = 0 is non-finite there, and the run says so instead of writing NaN silently.
    s = run_scene(collision("separation=0", "steps=200"), tmp_path / "lep", "lammps", progress=False)
    assert s["status"] == "unstable" and "zero separation" in s["message"]
    # A table stops below its inner cutoff: unstable, naming the cutoff and the exact expression.
    s = run_scene(collision("separation=0", "steps=200", "lammps.potential=table"), tmp_path / "tab", "lammps",
                  progress=False)
    assert s["status"] == "unstable" and "inner cutoff" in s["message"] and "exact" in s["message"]


def test_two_poly8_particles_overlapping(tmp_path):
    # phi(0) = (2)^8 - 2 (2)^4 = 224, finite: at exactly r = 0 the pair is in (unstable) equilibrium.
    s = run_scene(collision("potential=poly8", "separation=0", "speed=0", "steps=100"), tmp_path / "eq", "reference",
                  progress=False)
    assert read_thermo(tmp_path / "eq")["pe"][0] == 224.0 and s["energy"]["max_abs_rel_error"] == 0.0
    # Slightly apart, they are thrown out of the core: all of phi(r0) - phi(far) becomes kinetic energy,
    # so the relative speed v satisfies (1/2)(1/2) v^2 = phi(r0) (reduced mass 1/2, phi = 0 beyond sqrt 2).
    from twoview.physics.potentials import Poly8

    r0 = 1e-3
    sets = ["potential=poly8", f"separation={r0}", "speed=0", "dt=0.0005", "time=0.2"]  # r(0.2) ~ 6 < box/2
    ref = run_scene(collision(*sets), tmp_path / "ref", "reference", progress=False)
    lmp = run_scene(collision(*sets), tmp_path / "lmp", "lammps", progress=False)
    v_exact = math.sqrt(4.0 * float(Poly8().energy(r0)))
    for s in (ref, lmp):
        assert s["status"] == "ok"
        assert s["observables"]["final_relative_speed"] == pytest.approx(v_exact, rel=1e-5)
        # Mid-collision the core is stiff (forces ~700): Verlet's bounded error at dt = 5e-4 peaks ~1e-4.
        assert s["energy"]["max_abs_rel_error"] < 5e-4
        assert s["observables"]["momentum_change"] < 1e-12
    assert compare_runs(tmp_path / "ref", tmp_path / "lmp")[0]["max_position_difference"] < 1e-9


def test_particle_much_faster_than_sound(tmp_path):
    # Relative speed 100 against c = 2: each step moves the pair by 1, more than half the neighbour skin
    # (0.45), so both engines must rebuild their lists every step and still feel the encounter.
    sets = ["speed=100", "separation=8", "dt=0.01", "time=0.2"]
    ref = run_scene(collision(*sets), tmp_path / "ref", "reference", progress=False)
    lmp = run_scene(collision(*sets), tmp_path / "lmp", "lammps", progress=False)
    th = read_thermo(tmp_path / "ref")
    assert th["pe"].max() > 0.1  # the pair interacted (phi(0) = 0.177) although it crossed in ~6 steps
    for s in (ref, lmp):
        assert s["status"] == "ok" and s["observables"]["final_relative_speed"] == pytest.approx(100.0, rel=1e-9)
    assert compare_runs(tmp_path / "ref", tmp_path / "lmp")[0]["max_position_difference"] < 1e-11


@pytest.mark.parametrize("engine", ["reference", "lammps"])
def test_one_particle(tmp_path, engine):
    # A lone particle: no pair, no force; it moves uniformly and the energy is exactly its kinetic energy.
    s = run_scene(collision("n=1", "speed=2.5", "time=5"), tmp_path / "one", engine, progress=False)
    th = read_thermo(tmp_path / "one")
    assert s["status"] == "ok" and np.all(th["pe"] == 0) and np.all(th["ke"] == 0.5 * 2.5**2)


@pytest.mark.slow
def test_huge_n_free_expansion_starts_at_e_over_n_two(tmp_path):
    # 262144 particles (512^2): the builder, both engines' neighbour searches and memory stay sane.
    scene = load_scene("free-expansion", ["n=262144", "integrator=verlet", "steps=2", "dump_every=2"])
    for engine in ("lammps", "reference"):
        s = run_scene(scene, tmp_path / engine, engine, progress=False)
        assert s["status"] == "ok" and s["energy"]["initial"] / 262144 == pytest.approx(2.0, abs=1e-9)
