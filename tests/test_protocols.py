"""The engine and scene protocols: registries, capability checks in one place, the integrator policy, hook defaults."""

import dataclasses

import numpy as np
import pytest

from twoview.engines import ENGINES, get_engine
from twoview.engines.lammps.deck import write_deck
from twoview.errors import EngineUnavailable, InputError
from twoview.scene.builder import SceneBuilder
from twoview.scene.loader import builtin_scenes, read_scene_file, scene_to_toml
from twoview.scene.model import Box, Gravity, Particles, RunControl, Scene, SmoothParticles
from twoview.scenes import BUILDERS, get_builder, load_scene
from twoview.workflows.run import prepare, run_scene


def test_registries_name_every_engine_and_builder():
    assert set(ENGINES) == {"lammps", "reference"}
    assert all(e.name == k for k, e in ENGINES.items())
    with pytest.raises(InputError, match="unknown engine 'gromacs'"):
        get_engine("gromacs")
    for name, builder in BUILDERS.items():
        assert isinstance(builder, SceneBuilder) and builder.name == name and builder.description
    for path in builtin_scenes().values():  # every built-in scene file names a registered builder
        assert read_scene_file(str(path))[1]["scene"] in BUILDERS


def test_the_base_builder_has_a_default_for_every_hook_but_build():
    b = SceneBuilder()
    assert b.controls({}, 0.1) == () and b.default_time({}) is None and b.observables(None, None, {}) == {}
    assert b.analyses() == () and b.suggested_horizon({}) is None and b.stability_theory({}, "rk4") is None
    assert b.validation_report(None).figures == [] and b.stability_steps == 1000
    with pytest.raises(NotImplementedError):
        b.build({})


@pytest.mark.parametrize("name", sorted(builtin_scenes()))
def test_every_observable_a_scene_reports_is_documented(tmp_path, name):
    # Two steps of every built-in scene at its own size: each observable it reports (pure ones and those of its
    # run-directory analyses) must be documented in its observables_doc.
    s = run_scene(load_scene(name, ["steps=2", "dump_every=1"]), tmp_path / "r", "reference", progress=False)
    assert s["status"] == "ok" and s["observables"]
    assert set(s["observables"]) <= set(get_builder(read_scene_file(name)[1]["scene"]).observables_doc)


def test_lammps_runs_an_rk4_scene_with_verlet_unless_rk4_was_asked_for(tmp_path):
    scene = load_scene("chain", ["steps=10"])
    assert scene.run.integrator == "rk4"
    prepared, notes = prepare(scene, "lammps")
    assert prepared.run.integrator == "verlet" and "uses verlet" in notes[0]
    assert prepare(scene, "lammps", fixed=("integrator",)) == (scene, [])  # rk4 asked for: the RK4 driver runs it
    with pytest.raises(EngineUnavailable, match="velocity Verlet"):  # ... but a deck for bare lmp cannot
        write_deck(scene)
    s = run_scene(scene, tmp_path / "l", "lammps", progress=False)
    assert s["integrator"] == "verlet" and s["notes"] == notes and s["lammps_options"]["potential"] == "exact"
    assert prepare(scene, "reference") == (scene, [])  # the reference engine runs RK4 itself


def test_capabilities_name_every_reason(tmp_path):
    lammps, reference = get_engine("lammps"), get_engine("reference")
    assert lammps.unsupported(load_scene("chain", ["integrator=verlet"])) == []
    xsph = load_scene("spam-free-expansion", ["n=256", "xsph=1"])
    reasons = lammps.unsupported(xsph)
    assert any("XSPH" in r for r in reasons) and any("equation of state" in r for r in reasons)
    assert any("summation density" in r for r in reasons) and any("fix sph" in r for r in reasons)
    assert reference.unsupported(xsph) == []
    assert any("rk4" in r for r in reference.unsupported(dataclasses.replace(
        xsph, run=dataclasses.replace(xsph.run, integrator="verlet"))))
    # Smooth particles with gravity: the reference combines the two terms; LAMMPS's SPH route does not have it.
    gas = load_scene("sph-gas", ["n=256"])
    heavy = dataclasses.replace(gas, fields=(Gravity(0.5),))
    assert reference.unsupported(heavy) == []
    assert any("gravity" in r for r in lammps.unsupported(heavy))
    # ... but not with a pair potential: that is refused by name, before anything is written
    paired = dataclasses.replace(gas, interactions=(*gas.interactions, load_scene("free-expansion", ["n=256"])
                                                    .interactions[0]))
    assert any("not combined with: pair" in r for r in reference.unsupported(paired))
    with pytest.raises(EngineUnavailable, match="pair"):
        run_scene(paired, tmp_path / "h", "reference", progress=False)
    assert not (tmp_path / "h").exists()


def test_one_dimensional_smooth_particles_are_refused_by_lammps_and_by_the_quartic_kernel():
    n = 16
    sph = SmoothParticles(kernel="lucy", h=2.5, eos="ideal-gas", density="continuity", density_kernel="quartic")
    scene = Scene(name="line", title="line", builder="sph-gas", dimension=1, box=Box((0.0,), (16.0,), (True,)),
                  particles=Particles.create(np.arange(n)[:, None] + 0.5, np.zeros((n, 1)), 1.0, density=1.0,
                                             energy=1.0),
                  run=RunControl("verlet", 0.01, 10), outputs=None, parameters={}, interactions=(sph,))
    assert any("1D" in r for r in get_engine("lammps").unsupported(scene))
    assert any("quartic kernel" in r and "1D" in r for r in get_engine("reference").unsupported(scene))


def test_lammps_options_are_apart_from_the_physics_and_set_reaches_both():
    fe = load_scene("free-expansion", ["n=256", "potential=table", "lammps.table_points=500"])
    assert fe.lammps.potential == "table" and fe.lammps.table_points == 500 and "potential" not in fe.parameters
    # In the collision scene `potential` is physics (the pair law) and the representation is lammps.potential.
    col = load_scene("collision", ["potential=poly8", "lammps.potential=table"])
    assert col.parameters["potential"] == "poly8" and col.lammps.potential == "table"
    with pytest.raises(InputError, match="lammps.table_points must be an integer at least 10"):
        load_scene("free-expansion", ["n=256", "lammps.table_points=5"])
    with pytest.raises(InputError, match="unknown key 'lammps.colour'"):
        load_scene("free-expansion", ["lammps.colour=red"])
    assert "[lammps]\npotential = \"table\"\ntable_points = 500" in scene_to_toml(fe)
