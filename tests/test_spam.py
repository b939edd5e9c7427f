"""Smooth particles (paper section IV): physics, the reference engine, LAMMPS's SPH package, validation."""


import numpy as np
import pytest

from twoview.comparison import compare_runs
from twoview.workflows.run import run_scene
from twoview.engines.lammps.deck import write_deck
from twoview.errors import EngineUnavailable, InputError
from twoview.physics.kernels import kernel_w, kernel_wfd
from twoview.physics.spam import pressure
from twoview.physics.kernels import lucy_fscalar, lucy_weight
from twoview.scenes import load_scene
from twoview.trajio import iter_frames


def test_kernels_match_the_physics_and_lammps():
    r = np.linspace(0.0, 2.9, 30)
    assert np.allclose(kernel_w("lucy", r * r, 3.0, 2), lucy_weight(r, 3.0), rtol=1e-14, atol=0)
    # (1/r) dw/dr = -fscalar of the Lucy potential; LAMMPS's 2D constant 60/pi (pair_sph_idealgas.cpp).
    assert np.allclose(kernel_wfd("lucy", r * r, 3.0, 2), -lucy_fscalar(r, 3.0), rtol=1e-14, atol=0)
    # LAMMPS's sph/rhosum kernel: 5/(pi h^2) (1 - r^2/h^2)^4, normalised in 2D.
    from scipy.integrate import quad

    assert quad(lambda s: kernel_w("quartic", np.array([s * s]), 2.0, 2)[0] * 2 * np.pi * s, 0, 2)[0] == \
        pytest.approx(1.0, abs=1e-12)


def test_equations_of_state_and_their_ranges():
    rho, e = np.array([0.5, 1.0, 2.0]), np.array([1.0, 1.0, 1.0])
    assert np.allclose(pressure("hoover-ideal", rho, e, {}), rho**2 / 2)
    assert np.allclose(pressure("cubic", rho, e, {}), rho**3 - rho**2)
    assert np.allclose(pressure("ideal-gas", rho, e, {}), 0.4 * rho * e)
    with pytest.raises(InputError, match="density must be positive"):
        pressure("ideal-gas", np.array([1.0, 0.0]), e[:2], {})
    with pytest.raises(InputError, match="internal energy must be >= 0"):
        pressure("ideal-gas", rho, -e, {})


def test_isomorphism_with_lucy_md(tmp_path):
    # Paper IV.B: P = rho^2/2 makes the SPAM motion equation Lucy-potential MD, trajectory for trajectory.
    sets = ["n=256", "steps=100", "dump_every=10"]
    run_scene(load_scene("spam-free-expansion", sets + ["start=md"]), tmp_path / "spam", "reference", progress=False)
    run_scene(load_scene("free-expansion", sets), tmp_path / "md", "reference", progress=False)
    rec, _ = compare_runs(tmp_path / "spam", tmp_path / "md", same_scene=False)
    assert rec["max_position_difference"] < 1e-11 and rec["n_frames_compared"] == 11


def test_monaghans_trick_reduces_interpenetration_and_conserves(tmp_path):
    out = {}
    for xs in (0, 1):
        out[xs] = run_scene(load_scene("spam-free-expansion", ["n=256", f"xsph={xs}"]), tmp_path / f"x{xs}",
                            "reference", progress=False)
    # Paper IV.C / Fig. 8: the trick keeps the labelled quadrants apart (measured 0.42 of the conventional at n = 1024).
    assert out[1]["observables"]["interpenetration_final"] < 0.8 * out[0]["observables"]["interpenetration_final"]
    for s in out.values():
        assert s["observables"]["momentum_change"] < 1e-11  # pair form: momentum exact
        assert s["energy"]["max_abs_rel_error"] < 1e-5  # K + sum m e to RK4's error
    frames = list(iter_frames(tmp_path / "x1" / "traj.dump"))
    assert {"rho", "e"} <= set(frames[-1].columns)
    # The command: I(t) of both runs and Fig. 8, its final values those of the runs' observables.
    import json
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "twoview", "interpenetration", str(tmp_path / "x0"), str(tmp_path / "x1"),
                        "-o", str(tmp_path / "fig8")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    rec = json.loads((tmp_path / "fig8" / "interpenetration.json").read_text())["runs"]
    assert (tmp_path / "fig8" / "fig8.png").is_file()
    finals = {label.split(":")[0]: v["final"] for label, v in rec.items()}
    assert finals["x0"] == pytest.approx(out[0]["observables"]["interpenetration_final"], rel=1e-12)
    assert finals["x1"] == pytest.approx(out[1]["observables"]["interpenetration_final"], rel=1e-12)
    # At t = 0 both runs start from the same labelled lattice: I(0) by hand, on 5 x 5 cells of 3.2 (round(16 / 3)),
    # as the mass-weighted mixing entropy H(f) / ln 2 of each cell's label-2 fraction f.
    first = frames[0]
    cell = np.floor(first.x[:, :2] / 3.2).astype(int)
    total = weight = 0.0
    for c in {tuple(k) for k in cell}:
        inside = np.all(cell == c, axis=1)
        f = np.mean(first.types[inside] == 2)
        h = 0.0 if f in (0.0, 1.0) else -(f * np.log(f) + (1 - f) * np.log(1 - f)) / np.log(2)
        total += inside.sum() * h
        weight += inside.sum()
    for v in rec.values():
        assert v["interpenetration"][0] == pytest.approx(total / weight, rel=1e-12)


def test_lammps_sph_matches_the_reference_step_for_step(tmp_path):
    scene = load_scene("sph-gas", ["n=256", "steps=100", "dump_every=10", "conductivity=0.5"])
    run_scene(scene, tmp_path / "ref", "reference", progress=False)
    run_scene(scene, tmp_path / "lmp", "lammps", progress=False)
    rec, _ = compare_runs(tmp_path / "ref", tmp_path / "lmp")
    # Same equations, same fix sph update order: rounding only (deck's run 0 fills the ghosts' vest).
    assert rec["max_position_difference"] < 1e-12 and rec["max_velocity_difference"] < 1e-12
    for fa, fb in zip(iter_frames(tmp_path / "ref" / "traj.dump"), iter_frames(tmp_path / "lmp" / "traj.dump")):
        assert np.max(np.abs(fa.columns["rho"] - fb.columns["rho"])) < 1e-12
        assert np.max(np.abs(fa.columns["e"] - fb.columns["e"])) < 1e-12


def test_lammps_refuses_what_its_sph_package_lacks():
    with pytest.raises(EngineUnavailable, match="XSPH"):
        write_deck(load_scene("spam-free-expansion", ["n=256", "xsph=1", "integrator=verlet"]))
    with pytest.raises(EngineUnavailable, match="summation density"):
        write_deck(load_scene("spam-free-expansion", ["n=256"]))  # rk4 and Lucy summation density
    with pytest.raises(EngineUnavailable, match="fix sph"):
        write_deck(load_scene("sph-gas", ["integrator=rk4"]))
    d = write_deck(load_scene("sph-gas", ["n=256"]))
    assert "atom_style sph" in d.text and "fix twv_sph all sph" in d.text and "run 0 post no" in d.text
    assert d.text.index("run 0 post no") < d.text.index("fix twv_thermo")  # outputs start with the real run


def test_bad_smooth_particle_states(tmp_path):
    # A particle with no neighbour in the initial state is refused with its number.
    with pytest.raises(InputError, match="no neighbour"):
        run_scene(load_scene("sph-gas", ["n=256", "h=0.5", "jitter=0"]), tmp_path / "lonely", "reference",
                  progress=False)
    # Negative internal energy is outside the ideal gas's range: the run stops as unstable, saying why.
    from twoview.engines.reference.system import System
    from twoview.engines.reference.terms import SpamStateError, State

    scene = load_scene("sph-gas", ["n=256"])
    system = System(scene)
    p = scene.particles
    with pytest.raises(SpamStateError, match="internal energy must be >= 0"):
        system.rates(State(p.positions, p.velocities, p.density, -p.energy))
    with pytest.raises(SpamStateError, match="densities must be positive"):
        system.rates(State(p.positions, p.velocities, np.zeros(p.n), p.energy))


def test_spam_validations_pass(tmp_path):
    from twoview.workflows.validate import validate

    r = validate("sph-gas", tmp_path / "g", progress=False)
    assert r["passed"], [c["name"] for c in r["checks"] if not c["passed"]]


@pytest.mark.parametrize("eos,route,tolerance", [("hoover-ideal", "pair_style lepton", 1e-12),
                                                 ("cubic", "pair_style eam/alloy", 1e-7)])
def test_exact_md_routes_for_inviscid_spam(tmp_path, eos, route, tolerance):
    # P = rho^2/2 is Lucy-potential MD; P = rho^3 - rho^2 with summation density is an embedded-atom
    # potential (lammps-facts: eam/alloy reproduced a SPAM force to ~4e-9 with a 20001 x 6001 setfl table).
    scene = load_scene("spam-free-expansion", ["n=256", "integrator=verlet", "steps=60", "dump_every=10", f"eos={eos}"])
    assert route in write_deck(scene).text
    ref = run_scene(scene, tmp_path / "ref", "reference", progress=False)
    lmp = run_scene(scene, tmp_path / "lmp", "lammps", progress=False)
    assert lmp["energy"]["initial"] == pytest.approx(ref["energy"]["initial"], rel=1e-12)  # pe = sum m e at t = 0
    rec, _ = compare_runs(tmp_path / "ref", tmp_path / "lmp")
    assert rec["max_position_difference"] < tolerance


def test_tait_water_matches_lammps_taitwater(tmp_path):
    scene = load_scene("sph-gas", ["n=256", "eos=tait", "c0=5", "steps=100", "dump_every=20", "velocity_noise=0.05"])
    assert "pair_style sph/taitwater" in write_deck(scene).text
    run_scene(scene, tmp_path / "ref", "reference", progress=False)
    run_scene(scene, tmp_path / "lmp", "lammps", progress=False)
    rec, _ = compare_runs(tmp_path / "ref", tmp_path / "lmp")
    assert rec["max_position_difference"] < 1e-12 and rec["max_velocity_difference"] < 1e-11
