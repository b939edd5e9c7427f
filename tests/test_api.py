"""The Python API (twoview.api, ``import twoview as tv``): the same scenes, runs and errors as the CLI."""

import json

import numpy as np
import pytest

import twoview as tv
from twoview.errors import InputError, ReadError
from twoview.scene.loader import scene_to_toml
from twoview.scenes import load_scene


def test_scene_keywords_are_the_cli_settings():
    # the same scene as `twoview show free-expansion --set n=256 --set lammps.potential=table --dt 0.025`
    api = tv.scene("free-expansion", n=256, dt=0.025, lammps={"potential": "table"})
    cli = load_scene("free-expansion", ["n=256", "lammps.potential=table"], {"dt": 0.025})
    assert scene_to_toml(api) == scene_to_toml(cli)
    assert api.particles.n == 256 and api.run.dt == 0.025 and api.lammps.potential == "table"


def test_scene_numbers_go_through_unchanged():
    s = tv.scene("chain", dt=0.1 + 0.2, spring=np.float64(1.5), n=np.int64(12))  # repr keeps every bit
    assert s.run.dt == 0.1 + 0.2 and s.parameters["spring"] == 1.5 and s.particles.n == 12
    with pytest.raises(InputError, match="finite"):
        tv.scene("chain", spring=float("nan"))


@pytest.mark.parametrize("kwargs, match", [({"n": 255}, "perfect square"), ({"nonsense": 1}, "nonsense"),
                                           ({"n": [1]}, "n must be an integer"),
                                           ({"lammps": {"potential": "spline"}}, "potential")])
def test_scene_errors_are_the_typed_input_errors(kwargs, match):
    with pytest.raises(InputError, match=match):
        tv.scene("free-expansion", **kwargs)


def test_run_open_compare(tmp_path):
    scene = tv.scene("chain", steps=60, dump_every=20, thermo_every=5)
    run = tv.run(scene, engine="reference", out=tmp_path / "a")
    assert isinstance(run, tv.Run) and run.ok and run.status == "ok"
    assert run.summary == json.loads((tmp_path / "a" / "summary.json").read_text())
    # thermo.csv parsed independently: the structured array holds the same numbers, steps 0, 5, ..., 60
    raw = np.genfromtxt(tmp_path / "a" / "thermo.csv", delimiter=",", names=True)
    th = run.thermo
    assert th.dtype.names[:5] == ("step", "time", "ke", "pe", "etotal") and th["step"].dtype == np.int64
    assert np.array_equal(th["step"], np.arange(0, 61, 5))
    for k in ("time", "ke", "pe", "etotal"):
        assert np.array_equal(th[k], raw[k])
    frames = list(run.frames())
    assert [f.step for f in frames] == [0, 20, 40, 60] and run.last_frame().step == 60
    assert run.universe().atoms.n_atoms == scene.particles.n
    # the same run again: deterministic, so every difference is exactly zero
    again = tv.open_run(tv.run(scene, engine="reference", out=tmp_path / "b").path)
    rec = tv.compare(run, again)
    assert rec["max_position_difference"] == 0.0 and rec["max_energy_difference"] == 0.0
    out = tv.compare(run, tmp_path / "b", out=tmp_path / "cmp")
    assert out["n_frames_compared"] == 4 and (tmp_path / "cmp" / "comparison.png").is_file()


def test_thermo_frame_is_a_dataframe_when_pandas_is_there(tmp_path):
    pd = pytest.importorskip("pandas")
    run = tv.run(tv.scene("chain", steps=10), engine="reference", out=tmp_path / "a")
    df = run.thermo_frame()
    assert isinstance(df, pd.DataFrame) and list(df["step"]) == list(range(11))


def test_run_errors(tmp_path):
    with pytest.raises(ReadError, match="not a run directory"):
        tv.open_run(tmp_path)
    with pytest.raises(InputError, match="lammps engine only"):
        tv.run(tv.scene("chain", steps=10), engine="reference", out=tmp_path / "x", threads=2)
    with pytest.raises(InputError, match="needs a scene"):
        tv.run("chain", engine="reference", out=tmp_path / "y")
    with pytest.raises(InputError, match="unknown key 'nonsense'"):
        tv.validate("chain", out=tmp_path / "v", sets=["nonsense=1"])
    assert not any((tmp_path / d).exists() for d in ("x", "y", "v"))
