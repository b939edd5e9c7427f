"""The LAMMPS deck as text (no LAMMPS needed)."""

import re

import pytest

from twoview.engines.lammps.deck import write_deck
from twoview.errors import EngineUnavailable
from twoview.scenes import load_scene


def deck_for(*sets):
    return write_deck(load_scene("chain", ["integrator=verlet", *sets]))


def test_chain_deck_is_a_bonded_chain_with_lammps_factor_of_two():
    d = deck_for()
    text = d.text
    # phi = (k/2)(r - r0)^2 with k = 1 is LAMMPS's E = K (r - r0)^2 with K = 0.5.
    assert re.search(r"^bond_coeff 1 0\.5 1\.0", text, re.M)
    assert "bond_style harmonic" in text and "atom_style bond" in text
    assert "fix twv_nve all nve" in text and "dimension 2" in text
    assert "run 10240" in text
    assert "8 bonds" in d.data and "8 1 8 1" in d.data  # the periodic closing bond 8-1


def test_deck_emits_only_what_the_scene_holds():
    text = deck_for().text
    for absent in ("gravity", "wall", "temp/rescale", "shell", "lepton", "pair_style table"):
        assert absent not in text
    # the only pair style of a bond-only deck is zero (so that `lmp -sf omp` switches the bond style)
    assert [ln.split("#")[0].split()[:2] for ln in text.splitlines() if ln.startswith("pair_")] == \
        [["pair_style", "zero"], ["pair_coeff", "*"]]


def test_numbers_are_written_in_full_precision():
    d = deck_for("dt=0.1", "spacing=1.1")
    assert "timestep 0.1\n" in d.text and "bond_coeff 1 0.5 1.1 " in d.text
    assert "np.float64" not in d.text + d.data
    assert "1.1000000000000001" not in d.text  # repr, not %.17g, in the deck


def test_title_goes_into_one_comment_line():
    d = deck_for("title=x; shell touch /tmp/never")
    lines = [ln for ln in d.text.splitlines() if "shell" in ln]
    assert lines == ["# Title: x; shell touch /tmp/never"]


def test_final_output_added_when_steps_not_a_multiple():
    d = deck_for("steps=25", "thermo_every=3", "dump_every=10")
    assert any(ln.startswith("print ") and "append thermo.csv" in ln for ln in d.after)
    assert any(ln.startswith("write_dump ") for ln in d.after)
    assert deck_for("steps=30", "thermo_every=3", "dump_every=10").after == []


def test_rk4_is_refused_by_name():
    with pytest.raises(EngineUnavailable, match="velocity Verlet"):
        write_deck(load_scene("chain"))
