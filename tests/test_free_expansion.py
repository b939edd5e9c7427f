"""The free-expansion scene (paper section III): builder, Lucy physics, both engines, tables."""

import math

import numpy as np
import pytest

from twoview.comparison import compare_runs
from twoview.workflows.run import run_scene
from twoview.engines.lammps.deck import write_deck
from twoview.engines.lammps.tables import table_text
from twoview.engines.reference.system import System
from twoview.engines.reference.terms import State
from twoview.errors import InputError
from twoview.physics.kernels import lucy_dwdr, lucy_fscalar, lucy_weight
from twoview.physics.lucy_fluid import lucy_fourier, mean_field_partition, rpa_partition
from twoview.physics.potentials import Lucy
from twoview.scenes import load_scene


@pytest.mark.parametrize("dim,measure", [(1, lambda r: 2.0), (2, lambda r: 2 * np.pi * r), (3, lambda r: 4 * np.pi * r * r)])
def test_lucy_weight_is_normalised(dim, measure):
    # Hoover 2007 section III: int phi 2 pi r dr = 1 (2D); the same normalisation in 1D and 3D.
    from scipy.integrate import quad

    assert quad(lambda r: lucy_weight(r, 3.0, dim) * measure(r), 0, 3.0)[0] == pytest.approx(1.0, abs=1e-12)


def test_lucy_derivatives():
    r = np.linspace(0.05, 2.95, 30)
    num = (lucy_weight(r + 1e-6, 3.0) - lucy_weight(r - 1e-6, 3.0)) / 2e-6
    assert np.allclose(lucy_dwdr(r, 3.0), num, atol=1e-9)
    assert np.allclose(lucy_fscalar(r, 3.0), -lucy_dwdr(r, 3.0) / r, rtol=1e-13)
    assert lucy_fscalar(0.0, 3.0) == pytest.approx(12 * 5 / math.pi / 81)  # finite at r = 0: 12 C/h^4
    assert lucy_weight(3.0, 3.0) == 0 and lucy_dwdr(3.0, 3.0) == 0
    assert lucy_weight(0.0, 3.0) == pytest.approx(5 / (9 * math.pi))


def test_lepton_expression_is_the_same_formula():
    pot = Lucy(3.0)
    expr = pot.lepton().replace("^", "**")
    for r in (0.0, 0.7, 1.9, 2.99):
        assert eval(expr, {"r": r}) == pytest.approx(float(pot.energy(r)), rel=1e-14, abs=1e-16)
    fs, e = pot.evaluate_rsq(np.array([0.0, 1.0, 4.0, 9.0, 10.0]))
    r = np.sqrt([0.0, 1.0, 4.0, 9.0, 10.0])
    assert np.allclose(fs, pot.fscalar(r), rtol=1e-14, atol=0) and e == pytest.approx(pot.energy(r).sum(), rel=1e-14)


def test_rpa_limits():
    # phi^(0) = 1 (normalisation); at low density the RPA correction tends to the first-order
    # weak-coupling term -(rho/2T) int phi^2 d^2r (expand 1/(1 + rho phi^/T)).
    from scipy.integrate import quad

    assert lucy_fourier([0.0], 3.0)[0] == pytest.approx(1.0, abs=1e-12)
    from twoview.physics.lucy_fluid import rpa_potential_energy

    rho, t = 1e-3, 1.0
    i2 = quad(lambda r: lucy_weight(r, 3.0) ** 2 * 2 * np.pi * r, 0, 3)[0]
    corr = rpa_potential_energy(rho, t, 3.0) - rho / 2
    assert corr == pytest.approx(-rho / (2 * t) * i2, rel=2e-3)
    part = rpa_partition(1.0, 2.0, 3.0)
    assert part["ke_per_particle"] + part["pe_per_particle"] == pytest.approx(2.0, abs=1e-10)
    assert mean_field_partition(1.0, 2.0) == {"ke_per_particle": 1.5, "pe_per_particle": 0.5}


def brute_force_lattice_energy(scene) -> float:
    """Sum over all pairs of Lucy's phi(r) = 5/(pi h^2) (1 + 3r/h)(1 - r/h)^3 (h = 3), minimum image by hand."""
    x, side, h = scene.particles.positions, scene.box.hi[0], 3.0
    d = x[:, None, :] - x[None, :, :]
    d -= side * np.round(d / side)
    r = np.sqrt((d**2).sum(-1))[np.triu_indices(len(x), 1)]
    s = r[r < h] / h
    return float(np.sum(5.0 / (math.pi * h * h) * (1 + 3 * s) * (1 - s) ** 3))


def test_initial_state_has_e_over_n_two_exactly():
    s = load_scene("free-expansion", ["n=1024"])
    x, v = s.particles.positions, s.particles.velocities
    e = 0.5 * np.sum(v * v) + brute_force_lattice_energy(s)
    assert e / 1024 == pytest.approx(2.0, abs=1e-13)  # the paper's E = 2N, for the lattice actually built
    assert np.allclose(v.sum(axis=0), 0.0, atol=1e-12)  # quiescent: no net flow
    assert s.box.hi == (32.0, 32.0) and np.all(x < 16.0)  # one square of the 2 x 2 cell
    assert s.run.time == pytest.approx(32.0)  # two sound-traversal times, 2 L / c with c = 2


@pytest.mark.parametrize("n, h, rho0", [(1024, 3.0, 4.0), (256, 1.3, 2.5), (64, 1.0, 4.0), (400, 2.0, 9.0)])
def test_lattice_sum_equals_the_pair_sum(n, h, rho0):
    # The builder's sum over lattice displacements against every pair by minimum image (brute force, O(N^2)).
    from twoview.physics.potentials import Lucy
    from twoview.scenes.free_expansion import geometry, lattice_energy
    m, a, side = geometry({"n": n, "rho0": rho0})
    i, j = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
    x = np.column_stack([(i.ravel() + 0.5) * a, (j.ravel() + 0.5) * a])
    d = x[:, None, :] - x[None, :, :]
    d -= side * np.round(d / side)
    r = np.sqrt((d**2).sum(-1))[np.triu_indices(n, 1)]
    lucy = Lucy(h=h, dim=2)
    brute = float(np.sum(lucy.energy(r[r < h])))
    assert lattice_energy(m, a, lucy) == pytest.approx(brute, rel=1e-13)  # the same sum in another order


def test_builder_refuses_bad_n():
    with pytest.raises(InputError, match="perfect square"):
        load_scene("free-expansion", ["n=1000"])
    with pytest.raises(InputError, match="4 h"):
        load_scene("free-expansion", ["n=16"])


def test_pair_term_matches_brute_force_through_rebuilds():
    s = load_scene("free-expansion", ["n=256"])
    system = System(s)
    rng = np.random.default_rng(5)
    x = s.particles.positions.copy()
    for _ in range(4):
        x = x + rng.normal(scale=0.4, size=x.shape)  # beyond skin/2: forces a rebuild
        r = system.rates(State(x, np.zeros_like(x)))
        f, pe = r.force, r.pe
        d = x[:, None, :] - x[None, :, :]
        d -= 16.0 * np.round(d / 16.0)
        r = np.sqrt((d**2).sum(-1))
        np.fill_diagonal(r, 10.0)
        fb = (lucy_fscalar(r, 3.0)[:, :, None] * d).sum(axis=1)
        assert np.max(np.abs(f - fb)) < 1e-14
        assert pe == pytest.approx(0.5 * lucy_weight(r, 3.0).sum(), rel=1e-13)
    assert system.terms[0].list.builds >= 4


def test_table_file_from_the_physics():
    text = table_text(Lucy(3.0), "LUCY", 5, 1e-6, "rsq", "test")
    lines = text.splitlines()
    assert lines[1] == "LUCY" and lines[2] == "N 5 RSQ 1e-06 3.0"
    last = lines[-1].split()
    assert float(last[1]) == 3.0 and float(last[2]) == 0.0 and float(last[3]) == 0.0
    r, e, f = (float(t) for t in lines[5].split()[1:])
    assert e == pytest.approx(float(lucy_weight(r, 3.0))) and f == pytest.approx(float(lucy_fscalar(r, 3.0)) * r)


def test_deck_uses_lepton_or_table():
    d = write_deck(load_scene("free-expansion", ["n=1024", "integrator=verlet"]))
    assert "pair_style lepton 3.0" in d.text and "(1+3*r/3.0)*(1-r/3.0)^3" in d.text and not d.files
    d = write_deck(load_scene("free-expansion", ["n=1024", "integrator=verlet", "potential=table",
                                                  "table_points=500", "table_style=linear"]))
    assert "pair_style table linear 500" in d.text and "pair_coeff * * lucy.table LUCY 3.0" in d.text
    assert "lucy.table" in d.files
    assert "bond" not in d.text and "comm_modify" not in d.text


@pytest.fixture(scope="module")
def short_runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("fe")
    sets = ["n=256", "integrator=verlet", "steps=60", "dump_every=1"]
    out = {}
    for name, engine, extra in (("ref", "reference", []), ("exact", "lammps", []),
                                ("t1000", "lammps", ["lammps.potential=table", "lammps.table_points=1000"]),
                                ("t8000", "lammps", ["lammps.potential=table", "lammps.table_points=8000"])):
        out[name] = run_scene(load_scene("free-expansion", sets + extra), base / name, engine, progress=False)
    return base, out


def test_reference_and_lammps_exact_agree_step_for_step(short_runs):
    base, s = short_runs
    rec, _ = compare_runs(base / "ref", base / "exact")
    assert rec["max_position_difference"] < 1e-11  # one algorithm (fix nve order), rounding only
    for m in s["exact"]["potential"]["force_error"]:
        assert m["force_max_rel_error"] < 1e-12  # lepton evaluates Lucy's formula exactly


def test_tabulation_error_is_measured_and_falls_with_points(short_runs):
    base, s = short_runs
    exact = s["exact"]["potential"]["force_error"]
    for k, (m1, m8) in enumerate(zip(s["t1000"]["potential"]["force_error"], s["t8000"]["potential"]["force_error"])):
        e1, e8 = m1["force_max_rel_error"], m8["force_max_rel_error"]
        # A table's error is interpolation error, far above the lepton expression's rounding (< 1e-12 above) ...
        assert e1 > 1e3 * exact[k]["force_max_rel_error"] and e8 > 1e3 * exact[k]["force_max_rel_error"]
        # ... small for a working table (a wrongly written one is off by O(1)) ...
        assert e1 < 1e-2
        # ... and it falls at least as fast as 1/points: Lucy's F/r = 12 C/h^4 (1 - sqrt(u)/h)^2 is smooth in u = r^2
        # except at u = 0, where its sqrt(u) term limits a spline in u to first order for close pairs (facts file);
        # 8 times the points must divide the error by at least 4 (1/8 with a factor 2 of slack).
        assert e8 < e1 / 4
    rec1, _ = compare_runs(base / "ref", base / "t1000")
    rec0, _ = compare_runs(base / "ref", base / "exact")
    assert rec1["max_position_difference"] > 1e3 * rec0["max_position_difference"]


def test_observables_recorded(short_runs):
    obs = short_runs[1]["ref"]["observables"]
    assert set(obs) >= {"compensating_ke_per_particle", "ke_per_particle_plateau", "pe_per_particle_plateau"}
    # Independent of the engine: Phi/N of the n = 256 lattice by brute force, and K/N = 2 - Phi/N (E/N = 2 built).
    phi = brute_force_lattice_energy(load_scene("free-expansion", ["n=256"])) / 256
    assert obs["initial_pe_per_particle"] == pytest.approx(phi, rel=1e-12)
    assert obs["compensating_ke_per_particle"] == pytest.approx(2.0 - phi, rel=1e-12)


def test_quick_validation_passes(tmp_path):
    from twoview.workflows.validate import validate

    r = validate("free-expansion", tmp_path / "v", quick=True, progress=False)
    assert r["passed"], [c["name"] for c in r["checks"] if not c["passed"]]
    assert r["quick"] and r["lyapunov"]["exact"]["rate"] > 0
    assert (tmp_path / "v" / "report.html").read_text().count("data:image/png;base64,") == 6
    # The cross-code difference in its parts.  Particle by particle reference RK4 - LAMMPS table = (reference RK4 -
    # LAMMPS RK4) + (LAMMPS RK4 - LAMMPS Verlet) + (LAMMPS Verlet exact - table), so by the triangle inequality
    # the total differs from the integrator part by at most the code and tabulation parts, at both times.
    parts = {row["part"]: row for row in r["error_split"]["rows"]}
    for t in ("short", "long"):
        total, integ = parts["total"][t], parts["integrator"][t]
        assert abs(total - integ) <= parts["code (roundoff)"][t] + parts["tabulation"][t] + 1e-12
    assert parts["code (roundoff)"]["short"] <= 1e-11 < parts["tabulation"]["short"]  # roundoff; a 1e-4 force error
    split = next(t for t in r["tables"] if t["caption"].startswith("The cross-code difference"))
    assert split["rows"][-1][0] == "chaos"
    sizes = next(t for t in r["tables"] if t["caption"].startswith("The final entropy increase"))
    assert [row[1] for row in sizes["rows"]] == [1024, 1024]  # the quick case: lammps-exact and reference-rk4
