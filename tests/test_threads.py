"""OpenMP threads on the LAMMPS engine (--threads N, lammps.threads): the deck asks for them, every scene kind
gives the one-thread answer to roundoff, and the run records the thread count."""

from __future__ import annotations

import json

import pytest

from twoview.cli import main
from twoview.comparison import compare_runs
from twoview.engines.lammps.deck import write_deck
from twoview.scenes import load_scene
from twoview.workflows.run import run_scene

# Short runs of each kind of deck: lepton pair potential (free expansion, md-column with gravity, wall and
# thermostat), bonds only (the chain: pair_style zero lets the suffix switch its bond style), the SPH package
# (sph-gas: no /omp variants, so only the neighbour build is threaded) and eam/alloy (spam-column).
CASES = {
    "chain": (["steps=400"], "bond_style harmonic/omp"),
    "free-expansion": (["n=1024", "steps=100", "integrator=verlet"], "pair_style lepton/omp"),
    "md-column": (["n=200", "width=10", "equilibration=2", "collapse=1", "dump_every=20", "integrator=verlet"],
                  "pair_style lepton/omp"),
    "sph-gas": (["n=256", "steps=100"], "No /omp style for force computation"),
    "spam-column": (["equilibration=1", "collapse=1"], "pair_style eam/alloy/omp"),
}
# Threads split each force sum into per-thread partial sums, so one step differs from the serial step by a few
# ulps of the force; over these short runs chaos amplifies that at most by exp(lambda t) with lambda t of a few
# (Lyapunov rates 0.1-0.3 per unit time, free-expansion validation).  1e-9 of unit lengths is far above that
# rounding and far below any real difference (a wrong bond style gives O(1) energy errors from step 1).
TOLERANCE = 1e-9


def test_deck_asks_for_the_threads_right_after_units():
    deck = write_deck(load_scene("chain", ["lammps.threads=3", "integrator=verlet"]))
    k = next(i for i, ln in enumerate(deck.setup) if ln.startswith("units "))
    assert deck.setup[k + 1].startswith("package omp 3") and deck.setup[k + 2] == "suffix omp"
    assert not any(ln.startswith(("package", "suffix")) for ln in write_deck(load_scene("chain", ["integrator=verlet"])).setup)


@pytest.mark.parametrize("name", CASES)
def test_two_threads_give_the_serial_answer(name, tmp_path):
    sets, style = CASES[name]
    for t in (1, 2):
        s = run_scene(load_scene(name, [*sets, f"lammps.threads={t}"]), tmp_path / f"t{t}", "lammps",
                      progress=False, analyses=False)
        assert s["status"] == "ok" and s["threads"] == t
    assert style in (tmp_path / "t2" / "log.lammps").read_text()
    rec, _ = compare_runs(tmp_path / "t1", tmp_path / "t2")
    assert rec["max_position_difference"] < TOLERANCE
    e1 = json.loads((tmp_path / "t1" / "summary.json").read_text())["energy"]["final"]
    e2 = json.loads((tmp_path / "t2" / "summary.json").read_text())["energy"]["final"]
    assert abs(e1 - e2) <= TOLERANCE * abs(e1)


def test_threads_option_of_run_and_its_limits(tmp_path, capsys):
    assert main(["run", "chain", "--engine", "lammps", "--steps", "50", "--threads", "2", "-q",
                 "-o", str(tmp_path / "r")]) == 0
    assert json.loads((tmp_path / "r" / "summary.json").read_text())["threads"] == 2
    assert "package omp 2" in (tmp_path / "r" / "in.lmp").read_text()
    assert main(["run", "chain", "--engine", "reference", "--threads", "2", "-o", str(tmp_path / "x")]) == 2
    assert "--threads applies to the lammps engine only" in capsys.readouterr().err
    assert main(["run", "chain", "--engine", "lammps", "--threads", "1000", "-o", str(tmp_path / "y")]) == 2
    assert "add --oversubscribe" in capsys.readouterr().err
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


def test_deck_command_writes_the_threads(tmp_path):
    assert main(["deck", "free-expansion", "--set", "n=1024", "--threads", "2", "-q", "-o", str(tmp_path / "d")]) == 0
    text = (tmp_path / "d" / "in.lmp").read_text()
    assert "package omp 2" in text and "suffix omp" in text
