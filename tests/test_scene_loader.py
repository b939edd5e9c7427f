"""Scene loading, --set, typed validation, and the resolved-scene round trip."""

import numpy as np
import pytest

from twoview.errors import InputError
from twoview.safe_text import check_name, check_title
from twoview.scene.loader import builtin_scenes, scene_to_toml
from twoview.scenes import load_scene


def test_builtin_scenes_include_chain():
    assert "chain" in builtin_scenes()


@pytest.mark.parametrize("sets,match", [
    (["nn=3"], "did you mean 'n'"),
    (["n=3.5"], "n must be an integer"),
    (["dt=0"], "greater than 0"),
    (["dt=abc"], "dt must be a number"),
    (["integrator=euler"], "one of rk4, verlet"),
    (["mass=-1"], "mass must be"),
    (["steps=0"], "steps must be"),
    (["novalue"], "key=value"),
    (["run.n=8"], "unknown key"),
])
def test_bad_set_values_name_the_key(sets, match):
    with pytest.raises(InputError, match=match):
        load_scene("chain", sets)


def test_set_and_overrides_apply():
    s = load_scene("chain", ["n=12", "parameters.mode=2", "run.dt=0.02", "steps=7"], {"integrator": "verlet"})
    assert (s.particles.n, s.parameters["mode"], s.run.dt, s.run.steps, s.run.integrator) == (12, "2", 0.02, 7, "verlet")
    assert load_scene("chain", ["steps=7", "time=1.0"]).run.steps == 100  # the later of time/steps wins


def test_resolved_toml_round_trip(tmp_path):
    s = load_scene("chain", ["mode=all", "dt=0.03", "title=round trip (test)"])
    path = tmp_path / "resolved.toml"
    path.write_text(scene_to_toml(s))
    t = load_scene(str(path))
    assert t.run == s.run and t.outputs == s.outputs and t.parameters == s.parameters and t.title == s.title
    assert np.array_equal(t.particles.positions, s.particles.positions)


def test_user_scene_file_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('scene = "chain"\n[parameters]\nn = 8\n')
    with pytest.raises(InputError, match="lacks parameters"):
        load_scene(str(bad))
    bad.write_text('scene = "nosuch"\n')
    with pytest.raises(InputError, match="unknown scene builder"):
        load_scene(str(bad))
    bad.write_text('scene = "chain"\ncolour = 1\n')
    with pytest.raises(InputError, match="unknown key 'colour'"):
        load_scene(str(bad))
    bad.write_text('scene = "chain"\nname = "../evil"\n')
    with pytest.raises(InputError, match="name"):
        load_scene(str(bad))
    bad.write_text("scene = [")
    with pytest.raises(InputError, match="not valid TOML"):
        load_scene(str(bad))
    with pytest.raises(InputError, match="does not exist"):
        load_scene(str(tmp_path / "missing.toml"))


@pytest.mark.parametrize("title", ["a\nshell touch /tmp/x", "x & ", "use $x", "quote \"", "# hash", "back\\slash",
                                   "tab\there", "x" * 201, "\u0000"])
def test_unsafe_titles_are_refused(title):
    with pytest.raises(InputError):
        check_title(title)


def test_plain_titles_pass():
    assert check_title("Chain: dt = 0.01, (2 - r^2)^8 [test] 50% ok!") is not None


@pytest.mark.parametrize("name", ["../x", "a/b", "", ".hidden", "x y", "a" * 65])
def test_unsafe_names_are_refused(name):
    with pytest.raises(InputError):
        check_name(name, "name")
