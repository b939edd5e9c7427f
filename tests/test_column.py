"""The md-column scene (paper section V, Fig. 9): physics, decks, both engines, validation."""

import math

import numpy as np
import pytest

from twoview.compare import compare_runs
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
    assert h["bottom_pressure"] == 50.0 and h["height"] < h["uncompressed_height"]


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
        assert s["status"] == "ok" and s["observables"]["lattice_sound_speed"] == pytest.approx(9.798, abs=1e-3)
    rec, _ = compare_runs(tmp_path / "ref", tmp_path / "lmp")
    assert rec["series"]["position_difference"][5] < 1e-11  # step for step at the start (step 100)


def test_quick_validation_passes(tmp_path):
    from twoview.workflows.validate import validate

    r = validate("md-column", tmp_path / "v", quick=True, progress=False)
    assert r["passed"], [c["name"] for c in r["checks"] if not c["passed"]]
