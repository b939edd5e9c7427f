"""The command line as a user meets it: help, bad input (exit 2, one line, nothing written), exit codes."""

import json
import math
import subprocess
import sys

import pytest


def twoview(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "twoview", *args], capture_output=True, text=True, cwd=cwd,
                          stdin=subprocess.DEVNULL)


@pytest.mark.parametrize("cmd", [[], ["run"], ["study"], ["study", "timestep"], ["show"], ["deck"], ["compare"],
                                 ["validate"], ["scenes"], ["collect"]])
def test_help_everywhere(cmd):
    r = twoview(*cmd, "--help")
    assert r.returncode == 0 and "usage: twoview" in r.stdout


BAD = [
    (["run", "nosuch", "--engine", "reference"], "unknown scene 'nosuch'"),
    (["run", "chain", "--engine", "reference", "--set", "nn=3"], "unknown key 'nn'"),
    (["run", "chain", "--engine", "reference", "--set", "n=abc"], "n must be an integer"),
    (["run", "chain", "--engine", "reference", "--dt", "0"], "greater than 0"),
    (["run", "chain", "--engine", "reference", "--dt", "-0.1"], "greater than 0"),
    (["run", "chain", "--engine", "reference", "--set", "dt=-1"], "greater than 0"),
    (["run", "chain", "--engine", "gromacs"], "invalid choice"),
    (["deck", "chain", "--integrator", "rk4"], "velocity Verlet"),  # bare lmp cannot run RK4
    (["run", "chain", "--engine", "reference", "--np", "2"], "--np applies to the lammps engine"),
    (["run", "chain", "--engine", "reference", "--set", "title=a\nshell touch /tmp/twoview-pwned"], "single line"),
    (["deck", "chain", "--set", "title=$(shell)"], "not accepted"),
    (["study", "timestep", "chain", "--dt", "0.1,-2"], "greater than 0"),
    (["validate", "nosuch"], "unknown scene"),
]


@pytest.mark.parametrize("args,message", BAD)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, args, message):
    r = twoview(*args, "-o", "out", cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_output_directory_holding_a_run_is_refused_and_kept(tmp_path):
    assert twoview("run", "chain", "--engine", "reference", "--steps", "10", "-q", "-o", "r", cwd=tmp_path).returncode == 0
    before = (tmp_path / "r" / "summary.json").read_text()
    r = twoview("run", "chain", "--engine", "lammps", "--steps", "10", "-q", "-o", "r", cwd=tmp_path)
    assert r.returncode == 2 and "already holds another run" in r.stderr
    assert (tmp_path / "r" / "summary.json").read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]  # no staging folder left behind


def test_run_show_scenes_and_unstable_exit_code(tmp_path):
    r = twoview("scenes")
    assert r.returncode == 0 and r.stdout.startswith("chain")
    r = twoview("show", "chain", "--set", "mode=all", "--dt", "0.5")
    assert r.returncode == 0 and 'mode = "all"' in r.stdout and "dt = 0.5" in r.stdout
    r = twoview("run", "chain", "--engine", "reference", "--set", "mode=all", "--set", "amplitude=0.3",
                "--dt", "1.6", "--steps", "500", "-q", "-o", "u", cwd=tmp_path)
    assert r.returncode == 3 and "unstable" in r.stderr
    assert json.loads((tmp_path / "u" / "summary.json").read_text())["status"] == "unstable"


def test_lammps_run_from_rk4_scene_says_it_uses_verlet(tmp_path):
    r = twoview("run", "chain", "--engine", "lammps", "--steps", "20", "-o", "l", cwd=tmp_path)
    assert r.returncode == 0 and "uses verlet" in r.stderr
    assert json.loads((tmp_path / "l" / "summary.json").read_text())["integrator"] == "verlet"


def test_analysis_commands_on_a_small_free_expansion(tmp_path):
    r = twoview("run", "free-expansion", "--engine", "lammps", "--set", "n=256", "--dump-every", "40", "-q",
                "-o", "fe", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    r = twoview("fields", "fe", "--grid", "32", "--times", "0,8", "-o", "fields", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    import numpy as np

    f = np.load(tmp_path / "fields" / "fields.npz")
    assert f["rho"].shape == (2, 32, 32)
    # Mass is conserved by the averaging: the grid integral of rho is N m (Lucy's weight is normalised).
    cell = (16.0 / 32) ** 2
    assert f["rho"][1].sum() * cell == pytest.approx(256.0, rel=1e-3)
    assert (tmp_path / "fields" / "fig6.png").is_file()
    r = twoview("entropy", "fe", "-o", "ent", cwd=tmp_path)
    assert r.returncode == 0 and "particle" in r.stdout
    ent = json.loads((tmp_path / "ent" / "entropy.json").read_text())
    # Fourfold volume at a temperature that rises (K/N grows from the lattice's ~0.5 towards the RPA 1.52 as
    # Phi/N falls): S/Nk = ln(V T) grows by more than ln 4.
    assert ent["final_delta"]["particle"] > math.log(4)
    assert f"particle {ent['final_delta']['particle']:.4f}" in r.stdout
    r = twoview("partition", "fe", "-o", "part", cwd=tmp_path)
    assert r.returncode == 0 and "K/N" in r.stdout
    part = json.loads((tmp_path / "part" / "partition.json").read_text())["plateau"]
    summary = json.loads((tmp_path / "fe" / "summary.json").read_text())
    # E/N = 2 at t = 0 (built exactly); every later row lies within the run's max energy error of it, so the
    # plateau mean does too; K/N + Phi/N is E/N row by row.
    assert abs(part["e_per_particle"]["mean"] - 2.0) <= summary["energy"]["max_abs_rel_error"] * 2.0
    assert part["ke_per_particle"]["mean"] + part["pe_per_particle"]["mean"] == pytest.approx(
        part["e_per_particle"]["mean"], rel=1e-12)
    assert f"K/N {part['ke_per_particle']['mean']:.5f}" in r.stdout
    r = twoview("fields", "nothere", "-o", "x", cwd=tmp_path)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


def test_size_study_command(tmp_path):
    r = twoview("study", "sizes", "free-expansion", "--n", "256,576", "-q", "-o", "sizes", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "sizes" / "study.json").read_text())
    assert [row["n"] for row in s["rows"]] == [256, 576]
    assert (tmp_path / "sizes" / "fig7.png").is_file()
    r = twoview("study", "sizes", "free-expansion", "--n", "300", "-o", "bad", cwd=tmp_path)
    assert r.returncode == 2 and "perfect square" in r.stderr
