"""The md-column scene (paper section V, Fig. 9): physics, decks, both engines, validation."""

import math

import numpy as np
import pytest

from twoview.comparison import compare_runs
from twoview.workflows.run import run_scene
from twoview.engines.lammps.deck import write_deck
from twoview.errors import InputError
from twoview.physics.column import RHO_STRESS_FREE, hydrostatic_height, lattice_pressure, lattice_sound_speed
from twoview.rundir import read_thermo
from twoview.scenes import load_scene

SMALL = ["n=200", "width=10", "equilibration=2", "collapse=1", "dump_every=20"]


def test_cold_lattice_equation_of_state():
    # phi'(1) = 0: the triangular lattice of spacing 1 (density sqrt(4/3)) is stress free.
    assert lattice_pressure(RHO_STRESS_FREE) == pytest.approx(0.0, abs=1e-12)
    # c^2 = dP/drho at sqrt(4/3); analytically P = -(3/2) rho a phi'(a), phi''(1) = 128 gives c^2 = 96
    # (a = sqrt(2/(sqrt3 rho)): dP/drho = (3/2) rho a phi''(1) (a/(2 rho)) at a = 1).  The paper rounds to "c ~ 9".
    assert lattice_sound_speed() == pytest.approx(math.sqrt(96.0), rel=1e-6)
    h = hydrostatic_height(100.0, 0.5)
    assert h["bottom_pressure"] == 50.0 and h["uncompressed_height"] == pytest.approx(100.0 / RHO_STRESS_FREE)
    # The same column integrated in the mass coordinate instead of the density: a layer of mass dm at depth m
    # carries P = g m and is dm / rho(P) thick, so H = int_0^M dm / rho(g m), rho(P) by inverting P(rho).
    from scipy.integrate import quad
    from scipy.optimize import brentq

    rho = lambda p: brentq(lambda r: lattice_pressure(r) - p, RHO_STRESS_FREE - 1e-9, 3.0)  # noqa: E731
    height = quad(lambda m: 1.0 / rho(0.5 * m), 0.0, 100.0, epsabs=1e-10)[0]
    assert h["height"] == pytest.approx(height, rel=1e-6)
    assert h["bottom_density"] == pytest.approx(rho(50.0), rel=1e-9)


def test_deck_has_gravity_mirror_control_and_release():
    text = write_deck(load_scene("md-column", SMALL + ["integrator=verlet"])).text
    assert "fix twv_gravity all gravity 0.5 vector 0 -1 0" in text
    assert 'wall/lepton ylo -5.0 "50.0*(5.0-r)^4" 5.0 units box' in text
    assert "fix twv_kin all temp/rescale 1 0.5 0.5 0.0 1.0" in text and "extra/dof 0" in text
    assert text.index("run 200") < text.index("unfix twv_kin") < text.index("change_box all boundary s s p")
    relax = write_deck(load_scene("md-column", SMALL + ["integrator=verlet", "control=relax"])).text
    assert "fix twv_kin all temp/berendsen 0.5 0.5 10.0" in relax
    with pytest.raises(InputError, match="multiple of width"):
        load_scene("md-column", ["n=205", "width=10"])


def test_engines_agree_and_control_holds_the_kinetic_energy(tmp_path):
    scene = load_scene("md-column", SMALL + ["integrator=verlet"])
    ref = run_scene(scene, tmp_path / "ref", "reference", progress=False)
    lmp = run_scene(scene, tmp_path / "lmp", "lammps", progress=False)
    for d, s in ((tmp_path / "ref", ref), (tmp_path / "lmp", lmp)):
        th = read_thermo(d)
        eq = th["step"] <= 200
        assert np.allclose(th["ke"][eq][1:], 200 * 0.5, rtol=1e-12)  # K = N kT at the end of every step
        assert list(th["step"]) == sorted(set(th["step"]))  # no repeated rows at the phase boundary
        # The sound speed observable is the cold lattice's sqrt(96) (derived in test_cold_lattice_equation_of_state).
        assert s["status"] == "ok" and s["observables"]["lattice_sound_speed"] == pytest.approx(math.sqrt(96), rel=1e-6)
    rec, _ = compare_runs(tmp_path / "ref", tmp_path / "lmp")
    assert rec["series"]["position_difference"][5] < 1e-11  # step for step at the start (step 100)


def test_quick_validation_passes(tmp_path):
    from twoview.workflows.validate import validate

    r = validate("md-column", tmp_path / "v", quick=True, progress=False)
    assert r["passed"], [c["name"] for c in r["checks"] if not c["passed"]]


def test_kinetic_controls_follow_their_formulas():
    # rescale: K -> N kT at once; relax (Berendsen, as LAMMPS fix temp/berendsen): lambda^2 = 1 + (dt/tau)(N kT/K - 1),
    # so K -> K + (dt/tau)(N kT - K), a relaxation towards N kT with time constant tau.
    from twoview.engines.reference.engine import control_kinetic
    from twoview.scene.model import KineticControl

    v = np.full((10, 2), 2.0)  # K = 10 * (1/2) * 8 = 40
    for mode, expected in (("rescale", 10 * 0.5), ("relax", 40.0 + (0.01 / 10.0) * (10 * 0.5 - 40.0))):
        v1, k1 = control_kinetic(v, 40.0, KineticControl(kT=0.5, mode=mode, tau=10.0, until_step=5), 10, 0.01)
        assert k1 == pytest.approx(expected, rel=1e-14)
        assert 0.5 * np.sum(v1 * v1) == pytest.approx(expected, rel=1e-14)  # the velocities carry it


def test_berendsen_relaxation_agrees_with_lammps_step_for_step(tmp_path):
    # The reference's Berendsen control against LAMMPS's own fix temp/berendsen: independent implementations of one
    # formula, applied at the end of every step, with gravity and the mirror; rounding only at the start.
    scene = load_scene("md-column", SMALL + ["integrator=verlet", "control=relax", "tau=0.5"])
    run_scene(scene, tmp_path / "ref", "reference", progress=False)
    run_scene(scene, tmp_path / "lmp", "lammps", progress=False)
    rec, series = compare_runs(tmp_path / "ref", tmp_path / "lmp")
    assert series["position_difference"][5] < 1e-11  # step 100
    # Over the whole t = 3 the column's Lyapunov growth (~1.9 per unit time, validate md-column) amplifies the
    # 1e-14 rounding by ~e^6: the runs stay within 1e-9.
    assert rec["max_position_difference"] < 1e-9


def test_column_command_reports_the_run(tmp_path):
    import json
    import subprocess
    import sys

    scene = load_scene("md-column", SMALL + ["integrator=verlet"])
    s = run_scene(scene, tmp_path / "run", "lammps", progress=False)
    r = subprocess.run([sys.executable, "-m", "twoview", "column", str(tmp_path / "run"), "-o", str(tmp_path / "c")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    rec = json.loads((tmp_path / "c" / "column.json").read_text())
    assert (tmp_path / "c" / "fig9.png").is_file()
    # The command's measures are the run's own observables (the same analysis of the same trajectory) ...
    assert rec["equilibrated_height"] == s["observables"]["equilibrated_height"]
    assert rec["front_speed"] == pytest.approx(s["observables"]["front_speed"], rel=1e-12)
    # ... beside the cold-lattice hydrostatics of 20 particles per unit width in g = 0.5 and c = sqrt(96).
    assert rec["hydrostatic_estimate"]["height"] == pytest.approx(hydrostatic_height(20.0, 0.5)["height"], rel=1e-12)
    assert rec["front_speed_over_sound_speed"] == pytest.approx(rec["front_speed"] / math.sqrt(96), rel=1e-6)
    assert f"equilibrated height {rec['equilibrated_height']:g}" in r.stdout
    # No collapse, no front: the speed is missing, never 0 (a missing front must not pass a subsonic check).
    quiet = run_scene(load_scene("md-column", SMALL[:3] + ["collapse=0", "dump_every=20", "integrator=verlet"]),
                      tmp_path / "still", "lammps", progress=False)
    assert quiet["observables"]["front_speed"] is None
    r = subprocess.run([sys.executable, "-m", "twoview", "column", str(tmp_path / "still"), "-o", str(tmp_path / "c2")],
                       capture_output=True, text=True)
    assert r.returncode == 0 and "front speed none" in r.stdout, r.stderr
    assert json.loads((tmp_path / "c2" / "column.json").read_text())["front_speed_over_sound_speed"] is None


def test_lammps_force_error_is_measured_in_the_box_lammps_holds(tmp_path):
    # After the lateral release LAMMPS's box is open in x: the exact forces must be those of the open box, or the
    # pairs across the old periodic boundary would count. The lepton expression is exact: rounding only (~1e-14).
    scene = load_scene("md-column", ["n=200", "width=10", "equilibration=2", "collapse=2"])
    s = run_scene(scene, tmp_path / "r", "lammps", progress=False)
    errors = s["potential"]["force_error"]
    assert s["status"] == "ok" and [e["step"] for e in errors] == [200, 400]  # before and after the release
    assert all(e["force_max_rel_error"] < 1e-12 and abs(e["energy_rel_error"]) < 1e-12 for e in errors)
