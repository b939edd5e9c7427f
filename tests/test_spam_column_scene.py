"""The spam-column scene (Hoover 2007, section VI): lattice, hydrostatic start, scaling with resolution, both engines."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from twoview.comparison import compare_runs
from twoview.errors import InputError
from twoview.scenes import load_scene
from twoview.scenes.spam_column import column_width, geometry, lattice, lattice_factor
from twoview.workflows.run import run_scene

G, M = 0.03125, 640.0


def _rho(s, g=G):
    # the exact hydrostatic density at depth s for P = rho^3 - rho^2 with rho = 1 at the free surface: from
    # (3 rho - 2) d rho = g ds (dP = rho g ds)
    return (2.0 + np.sqrt(1.0 + 6.0 * g * s)) / 3.0


def _mass_above(depth, g=G, points=200001):
    s = np.linspace(0.0, depth, points)
    return np.trapezoid(_rho(s, g), s)  # quadrature, independent of the closed form in physics.spam_column


def test_lattice_factor_accepts_640_k_squared_only():
    assert [lattice_factor(n) for n in (640, 2560, 5760, 10240)] == [1, 2, 3, 4]
    for bad in (1280, 6400, 641, 3200):
        with pytest.raises(InputError, match="640 k"):
            lattice_factor(bad)


def test_width_makes_the_equilibrated_column_square():
    w = column_width(M, G)
    # W times the mass per width of a hydrostatic column W deep is the column's mass
    assert w * _mass_above(w) == pytest.approx(M, rel=1e-9)
    # g W ~ 0.71: bottom density 1.44, mean compression M / W^2 = 1.24 (the scene docstring's numbers)
    assert _rho(w) == pytest.approx(1.44, abs=0.01) and M / w**2 == pytest.approx(1.25, abs=0.02)


@pytest.mark.parametrize("n", [640, 2560])
def test_rows_start_at_the_depths_that_carry_their_mass(n):
    params = dict(n=n, column_mass=M, g=G, h_over_spacing=3.0, surface_tension=0.1)
    geo = geometry(params)
    x = lattice(params)
    k = n // 640 if n == 640 else 2
    assert len(x) == n and geo["per_row"] == 20 * k and geo["rows"] == 32 * k
    w = geo["width"]
    assert np.all((x[:, 0] >= 0) & (x[:, 0] < w))
    ys = np.unique(np.round(x[:, 1], 12))[::-1]  # row heights from the top
    assert len(ys) == geo["rows"]
    row_mass = geo["per_row"] * geo["mass"] / w
    for r in (0, 1, geo["rows"] // 2, geo["rows"] - 1):
        depth = w - ys[r]
        assert _mass_above(depth) == pytest.approx((r + 0.5) * row_mass, rel=1e-8)
    # centred rectangular: each row is 20 k equally spaced, odd rows shifted by half a spacing
    top = np.sort(x[np.isclose(x[:, 1], ys[0]), 0])
    nxt = np.sort(x[np.isclose(x[:, 1], ys[1]), 0])
    dx = w / geo["per_row"]
    assert np.allclose(np.diff(top), dx) and np.allclose(np.mod(nxt - top + 1e-12, dx), 0.5 * dx, atol=1e-9)


def test_resolution_scales_mass_h_kappa_floor_and_dt():
    for n in (640, 2560, 10240):
        s = load_scene("spam-column", [f"n={n}"])
        m = M / n
        sph = s.interactions[0]
        assert s.particles.masses[0] == m and sph.h == pytest.approx(3.0 * math.sqrt(m), rel=1e-15)
        # Hoover's kappa sum |grad rho|^2 in particle units (lengths sqrt(m), energies m): kappa m^2
        assert sph.surface_tension == pytest.approx(0.1 * m * m, rel=1e-15)
        assert s.walls[0].coefficient == pytest.approx(50.0 / m, rel=1e-15)
        assert s.run.dt == pytest.approx(0.05 * math.sqrt(m), rel=1e-15)
        assert s.run.time == pytest.approx(90.0, rel=1e-12)
        kin, rel = s.control("kinetic_control"), s.control("lateral_release")
        assert kin.kT == 0.0 and kin.mode == "relax" and kin.tau == 5.0
        assert kin.until_step == rel.at_step == round(60.0 / s.run.dt)
        assert s.box.periodic == (True, False)


def test_no_equilibration_releases_at_once_and_nothing_to_run_is_refused():
    s = load_scene("spam-column", ["equilibration=0"])
    assert s.box.periodic == (False, False) and s.controls == ()
    with pytest.raises(InputError, match="nothing to run"):
        load_scene("spam-column", ["equilibration=0", "collapse=0"])
    r = subprocess.run([sys.executable, "-m", "twoview", "run", "spam-column", "--set", "n=1000", "--engine",
                        "reference", "-o", "/nonexistent/x"], capture_output=True, text=True)
    assert r.returncode == 2 and "640 k" in r.stderr and "Traceback" not in r.stderr


def test_both_engines_agree_step_for_step_through_damping_and_release(tmp_path):
    # 20 damped periodic steps, the release, 20 free steps: gravity, floor, surface energy, the velocity damping
    # (fix temp/berendsen to T = 0 against the reference's end-of-step scaling) and change_box
    sets = ["equilibration=1", "collapse=1"]
    over = {"integrator": "verlet", "dump_every": 5, "thermo_every": 5}
    for eng in ("reference", "lammps"):
        s = run_scene(load_scene("spam-column", sets, over), tmp_path / eng, eng, progress=False)
        assert s["status"] == "ok" and s["steps_completed"] == 40
    rec, _ = compare_runs(tmp_path / "reference", tmp_path / "lammps")
    # velocity Verlet on both sides; LAMMPS's tables (setfl, spline) differ from the exact functions by ~1e-10 of
    # the force: positions agree far below the lattice spacing's 1e-9
    assert rec["max_position_difference"] < 1e-9
    assert rec["max_velocity_difference"] < 1e-9


def test_geometry_of_reads_rows_mass_and_width_off_the_scene():
    from twoview.analysis.spam_column import geometry_of
    s = load_scene("spam-column", ["n=2560"])
    g = geometry_of(s)
    assert g["rows"] == 64 and g["per_row"] == 40 and g["mass"] == 0.25
    assert g["width"] == pytest.approx(column_width(M, G), rel=1e-14)
    y = s.particles.positions[:, 1]
    assert np.all(y[g["row"] == 0] == y.max()) and np.all(y[g["row"] == 63] == y.min())
    assert np.bincount(g["row"]).tolist() == [40] * 64


def test_a_periodic_frame_has_no_material_beyond_its_cell():
    from types import SimpleNamespace

    from twoview.analysis.spam_column import _clip_to_cell, pressure_grid
    x = np.column_stack([np.tile(np.arange(10) + 0.5, 10), np.repeat(np.arange(10) + 0.5, 10)])
    rho = np.ones(100)
    lo, hi = np.array([0.0, 0.0, -0.5]), np.array([10.0, 30.0, 0.5])
    grid = pressure_grid(x, rho, 1.0, 2.0, (-10, 20, 0, 12), (60, 24), lo=lo, hi=hi, periodic=(True, False))
    assert grid["inside"][:, grid["xc"] < 0].any()  # the periodic images fill the window beyond the cell
    _clip_to_cell(grid, SimpleNamespace(periodic=(True, False, False), lo=lo, hi=hi))
    outside = (grid["xc"] < 0) | (grid["xc"] >= 10)
    assert not grid["inside"][:, outside].any() and grid["inside"][:, ~outside].any()


def test_column_command_on_a_short_run(tmp_path):
    # 2 time units damped, then 21 of collapse: the release and both Fig. 10 stages lie inside the run
    scene = load_scene("spam-column", ["equilibration=2", "collapse=21"], {"integrator": "verlet", "dump_every": 20})
    s = run_scene(scene, tmp_path / "run", "reference", progress=False)
    assert s["status"] == "ok"
    obs = s["observables"]
    # two time units of damping leave the column far from equilibrium, but the measure is defined
    assert obs["hydrostatic_max_deviation"] > 0 and obs["residual_kinetic_energy"] > 0
    # at the release nothing is in tension yet: the column is compressed everywhere but its skin
    assert 0 <= obs["tensile_fraction_0"] < obs["tensile_fraction_10"] <= 1
    r = subprocess.run([sys.executable, "-m", "twoview", "column", str(tmp_path / "run"), "-o", str(tmp_path / "c")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "tensile area fraction" in r.stdout
    for f in ("fig10.png", "hydrostatic.png"):
        assert (tmp_path / "c" / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and (tmp_path / "c" / f).stat().st_size > 10000
    import json
    rec = json.loads((tmp_path / "c" / "column.json").read_text())
    assert rec["runs"]["640"]["tensile_fraction"] == [obs[f"tensile_fraction_{d}"] for d in (0, 10, 20)]
    # the same run twice is one size twice: refused
    r = subprocess.run([sys.executable, "-m", "twoview", "column", str(tmp_path / "run"), str(tmp_path / "run"),
                        "-o", str(tmp_path / "c2")], capture_output=True, text=True)
    assert r.returncode == 2 and "one run per size" in r.stderr and not (tmp_path / "c2").exists()


def test_both_lammps_routes_of_the_surface_energy_and_the_bare_deck(tmp_path):
    from twoview.engines.lammps.loader import executable
    from twoview.trajio import iter_frames
    sets = ["equilibration=1", "collapse=1.5"]  # 20 damped steps, the release, 30 free
    over = {"integrator": "verlet", "dump_every": 10, "thermo_every": 10}
    runs = {"reference": ("reference", []), "external": ("lammps", ["lammps.surface_route=external"]),
            "spline": ("lammps", ["lammps.surface_route=meam-spline"])}
    summaries = {}
    for name, (eng, extra) in runs.items():
        summaries[name] = run_scene(load_scene("spam-column", sets + extra, over), tmp_path / name, eng,
                                    progress=False)
        assert summaries[name]["status"] == "ok"
    assert summaries["external"]["surface_energy"]["route"] == "external"
    assert summaries["spline"]["surface_energy"]["route"] == "meam-spline"
    # both routes are the same equations as the reference engine's: the spline route interpolates phi = 2 kappa
    # m^2 w'^2 on 5001 knots, the callback evaluates it exactly; setfl tables alike in both
    for a, b in (("reference", "external"), ("reference", "spline"), ("external", "spline")):
        assert compare_runs(tmp_path / a, tmp_path / b)[0]["max_position_difference"] < 1e-9, (a, b)
    # the surface energy is in pe on both routes: the total energies agree to the tables' error
    ea, eb = (summaries[k]["energy"]["final"] for k in ("external", "spline"))
    assert ea == pytest.approx(eb, rel=1e-9)
    # in.lmp is the meam/spline deck on either route, and bare lmp runs it to the in-process spline result
    deck = (tmp_path / "external" / "in.lmp").read_text()
    assert "meam/spline" in deck and "fix external" not in deck
    subprocess.run([executable("lmp"), "-in", "in.lmp"], cwd=tmp_path / "external", check=True, capture_output=True)
    bare = list(iter_frames(tmp_path / "external" / "traj.dump"))[-1]
    inproc = list(iter_frames(tmp_path / "spline" / "traj.dump"))[-1]
    assert np.array_equal(bare.x, inproc.x)


def test_the_external_route_is_refused_on_several_ranks(tmp_path):
    r = subprocess.run([sys.executable, "-m", "twoview", "run", "spam-column", "--set", "equilibration=1",
                        "--set", "collapse=0", "--set", "lammps.surface_route=external", "--engine", "lammps",
                        "--np", "2", "-o", str(tmp_path / "x")], capture_output=True, text=True)
    assert r.returncode == 2 and "one rank" in r.stderr and not (tmp_path / "x").exists()


def test_surface_route_choice():
    from twoview.engines.lammps.engine import surface_route
    base = load_scene("spam-column", ["equilibration=1", "collapse=0"], {"integrator": "verlet"})
    assert surface_route(base, 1)[0] == "external" and surface_route(base, 2)[0] == "meam-spline"
    assert surface_route(base, 1, fresh_process=True)[0] == "meam-spline"
    eam = surface_route(base, 1)[1]
    assert eam.surface_tension == pytest.approx(0.1) and eam.h == 3.0 and eam.mass == 1.0
    spline = load_scene("spam-column", ["equilibration=1", "collapse=0", "lammps.surface_route=meam-spline"],
                        {"integrator": "verlet"})
    assert surface_route(spline, 1)[0] == "meam-spline"
    external = load_scene("spam-column", ["equilibration=1", "collapse=0", "lammps.surface_route=external"],
                          {"integrator": "verlet"})
    assert surface_route(external, 1)[0] == "external"
    with pytest.raises(InputError, match="one rank"):
        surface_route(external, 2)
    # no surface energy, no route: the deck is eam/alloy alone
    plain = load_scene("spam-column", ["equilibration=1", "collapse=0", "surface_tension=0"], {"integrator": "verlet"})
    assert surface_route(plain, 1) == (None, None)


def test_a_failing_surface_callback_makes_the_run_an_error_not_ok(tmp_path, monkeypatch):
    # ctypes prints and ignores an exception raised inside a LAMMPS callback: LAMMPS would go on without the
    # surface forces.  The run must not say ok.
    import twoview.engines.lammps.surface_external as ext
    real, calls = ext.surface_energy_and_forces, []

    def failing(*args, **kw):
        calls.append(1)
        if len(calls) > 5:
            raise MemoryError("no room for the pair arrays")
        return real(*args, **kw)

    from twoview.errors import EngineError
    monkeypatch.setattr(ext, "surface_energy_and_forces", failing)
    with pytest.raises(EngineError, match="surface-energy callback .* failed at step 5: MemoryError"):
        run_scene(load_scene("spam-column", ["equilibration=1", "collapse=0"], {"integrator": "verlet"}),
                  tmp_path / "r", "lammps", progress=False)
    assert not (tmp_path / "r" / "summary.json").exists() or \
        '"status": "ok"' not in (tmp_path / "r" / "summary.json").read_text()
