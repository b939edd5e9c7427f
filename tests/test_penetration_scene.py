"""The penetration scene (Hoover 2007, section VII, Fig. 11) and its verification scene solid-block: geometry,
bad input, the contact law, the LAMMPS deck (pair smd/tlsph + lepton), particles LAMMPS deletes, both engines
step for step, ``twoview penetration``, and the elastic limit under uniaxial strain.

Every expected number comes from the scene docstrings' definitions, from theory or from exact arithmetic (the
source is named next to it); the engines are compared with each other, never with a stored output."""

from __future__ import annotations

import dataclasses
import json
import math
import re

import numpy as np
import pytest

from twoview.cli import main
from twoview.engines.lammps.deck import write_deck
from twoview.engines.lammps.smd_deck import deleted_particles
from twoview.engines.reference.solid import build_system
from twoview.engines.reference.tlsph import SolidStateError
from twoview.physics.solid_contact import contact_energy, contact_force, contact_lepton, contact_potential
from twoview.scene.model import BallContact, Particles
from twoview.scenes import load_scene
from twoview.scenes.penetration import BUILDER
from twoview.trajio import iter_frames
from twoview.workflows.run import run_scene

# a small plate: 20 x 2 particles of spacing 1, a ball of radius 2 starting 0.05 above it
SMALL = ["half_width=10", "thickness=2", "spacing=1", "ball_radius=2", "gap=0.05"]
# 100 steps of dt = 0.01 s = 0.01 (t = 1).  Contact starts when the nearest particles (+-0.5, -0.5) reach
# rc = R + s/2 = 2.5 from the ball's centre (0, 2.05 - 2t): 2.05 - 2t + 0.5 = sqrt(2.5^2 - 0.5^2) = sqrt(6), t = 0.05
STEPS = 100
E, NU, RHO = 25.0, 0.3, 1.0  # the material of inputs/penetration.toml


def run_cli(argv, capsys):
    try:
        rc = main(argv)
    except SystemExit as e:  # argparse
        rc = e.code
    return rc, capsys.readouterr()


def refused(argv, capsys, out):
    rc, cap = run_cli(argv, capsys)
    lines = cap.err.strip().splitlines()
    assert rc == 2, f"exit {rc}: {cap.err}"
    assert len(lines) == 1 and lines[0].startswith("twoview: error: "), cap.err
    assert "Traceback" not in cap.err
    assert not out.exists(), "the output was written"
    return lines[0]


def frames(run_dir):
    return list(iter_frames(run_dir / "traj.dump"))


def thermo(run_dir):
    return np.loadtxt(run_dir / "thermo.csv", delimiter=",", skiprows=1)  # step,time,ke,pe,etotal


@pytest.fixture(scope="module")
def small_runs(tmp_path_factory):
    """The small impact on both engines, every step in thermo.csv and traj.dump."""
    root = tmp_path_factory.mktemp("small")
    over = {"steps": STEPS, "dump_every": 1, "thermo_every": 1}
    scene = load_scene("penetration", SMALL, over)
    out = {"scene": scene}
    for eng in ("reference", "lammps"):
        out[eng] = run_scene(scene, root / eng, eng, progress=False)
        out[eng + "_dir"] = root / eng
    return out


# ------------------------------------------------------------------------------------------ scene geometry

def test_default_scene_geometry_masses_material_and_contact():
    scene = load_scene("penetration")
    p = scene.parameters
    s, r, gap = 0.5, 10.0, 0.25  # inputs/penetration.toml
    assert (p["spacing"], p["ball_radius"], p["gap"]) == (s, r, gap)
    n_plate = round(120 / s) * round(10 / s)  # 240 x 20
    assert n_plate == 4800 and scene.particles.n == n_plate + 1
    x, v, m, t, ids = (scene.particles.positions, scene.particles.velocities, scene.particles.masses,
                       scene.particles.types, scene.particles.ids)
    plate = t == 1
    assert plate.sum() == 4800 and (t == 2).sum() == 1
    # cell centres of the s x s cells tiling [-60, 60] x [-10, 0]: multiples of 1/4, exact in binary
    xs, ys = np.unique(x[plate, 0]), np.unique(x[plate, 1])
    assert np.array_equal(xs, -59.75 + 0.5 * np.arange(240)) and np.array_equal(ys, -9.75 + 0.5 * np.arange(20))
    assert (xs[0], xs[-1], ys[0], ys[-1]) == (-59.75, 59.75, -9.75, -0.25)
    assert np.all(v[plate] == 0.0)
    # the ball: the highest id, type 2, at (0, R + gap) (its lowest point gap above the top surface y = 0),
    # moving at (0, -ball_speed), mass pi R^2 ball_density
    k = int(np.argmax(ids))
    assert t[k] == 2 and ids[k] == 4801
    assert x[k].tolist() == [0.0, r + gap] and v[k].tolist() == [0.0, -2.0]
    assert m[k] == pytest.approx(math.pi * r * r, rel=1e-15)
    assert np.all(m[plate] == RHO * s * s)  # rho s^2 = 0.25 exactly
    solid = next(o for o in scene.interactions if o.kind == "tlsph")
    ball = next(o for o in scene.interactions if o.kind == "ball_contact")
    assert (solid.density, solid.youngs, solid.poisson, solid.yield_stress) == (RHO, E, NU, 0.5)
    assert solid.volume == s * s and solid.radius == pytest.approx(2.01 * s / 2, rel=1e-15)  # area s^2, h/2
    assert ball.radius == r and ball.cutoff == r + s / 2  # rc = R + s/2 = 10.25
    assert ball.stiffness == pytest.approx(10 * E / math.sqrt(s), rel=1e-15)  # k = 10 E / sqrt(s) = 353.55
    # dt = 0.01 s, time 20 (the docstring)
    assert scene.run.dt == pytest.approx(0.005, rel=1e-15) and scene.run.steps == 4000
    # no contact in the initial configuration: the nearest plate particle (0.25, -0.25) is
    # sqrt(0.25^2 + 10.5^2) = 10.503 > rc = 10.25 from the ball's centre
    assert contact_energy(scene) == 0.0


def test_derived_parameters_are_the_wave_speeds_of_the_material():
    d = BUILDER.derived_parameters(load_scene("penetration").parameters)
    # lambda = E nu / ((1 + nu)(1 - 2 nu)) = 7.5 / 0.52 = 14.4231, G = E / (2 (1 + nu)) = 25 / 2.6 = 9.6154:
    # c_p = sqrt((lambda + 2G) / rho) = sqrt(E (1 - nu) / ((1 + nu)(1 - 2 nu))) = sqrt(17.5 / 0.52)
    #     = sqrt(33.6538) = 5.8012;  c_s = sqrt(G / rho) = sqrt(9.6154) = 3.1009
    assert d["p_wave_speed"] == pytest.approx(math.sqrt(17.5 / 0.52), rel=1e-14)
    assert d["p_wave_speed"] == pytest.approx(5.8012, abs=5e-5)
    assert d["shear_wave_speed"] == pytest.approx(math.sqrt(25 / 2.6), rel=1e-14)
    assert d["shear_wave_speed"] == pytest.approx(3.1009, abs=5e-5)
    assert d["plate_particles"] == 4800
    assert d["ball_mass"] == pytest.approx(100 * math.pi, rel=1e-15)
    assert d["contact_stiffness"] == pytest.approx(250 / math.sqrt(0.5), rel=1e-15)


# --------------------------------------------------------------------------------------------- bad input

BAD_SETS = [
    ("penetration", "spacing=0.7", "spacing"),  # 120 / 0.7 is not whole
    ("penetration", "poisson=0.6", "poisson"),
    ("penetration", "ball_radius=-1", "ball_radius"),
    ("solid-block", "case=foo", "case"),
]


@pytest.mark.parametrize("scene,setting,key", BAD_SETS)
def test_bad_parameters_exit_2_naming_the_key(scene, setting, key, tmp_path, capsys):
    out = tmp_path / "out"
    line = refused(["run", scene, "--engine", "reference", "--set", setting, "-q", "-o", str(out)], capsys, out)
    assert key in line


def test_rk4_is_refused_for_the_solid_on_lammps(tmp_path, capsys):
    # LAMMPS integrates the solid with fix smd/integrate_tlsph only (the reference engine offers rk4 as well)
    out = tmp_path / "out"
    line = refused(["run", "penetration", "--engine", "lammps", "--integrator", "rk4", "-q", "-o", str(out)],
                   capsys, out)
    assert "rk4" in line and "fix smd/integrate_tlsph" in line


def test_penetration_command_refuses_run_dirs_with_set_and_runs_of_other_scenes(tmp_path, capsys):
    out = tmp_path / "out"
    line = refused(["penetration", str(tmp_path / "a"), "--set", "spacing=1", "-o", str(out)], capsys, out)
    assert "--set" in line
    # a run of another scene (solid-block: no ball)
    other = tmp_path / "block"
    s = run_scene(load_scene("solid-block", ["case=uniaxial", "size=24", "width=3"], {"steps": 1}), other,
                  "reference", progress=False)
    assert s["status"] == "ok"
    line = refused(["penetration", str(other), "-o", str(out)], capsys, out)
    assert "not a run of the penetration scene" in line


# ------------------------------------------------------------------------------------------ contact law

K, RC = 353.5533905932738, 10.25  # the default scene's k = 10 E / sqrt(0.5) and rc


@pytest.mark.parametrize("d", [0.01, 0.05, 0.2, 0.7, 3.0])
def test_contact_force_is_minus_the_derivative_of_the_potential(d):
    r, h = RC - d, 1e-5
    fd = -(contact_potential(r + h, K, RC) - contact_potential(r - h, K, RC)) / (2 * h)
    # central differences: truncation (h^2 / 6) |phi'''| with phi''' = -(3/4) k d^-1/2, plus roundoff
    # ~ 2 eps |phi| / h (phi = (k / 2.5) d^2.5)
    bound = 2 * (h * h / 6 * 0.75 * K / math.sqrt(d - h) + 4 * 2.2e-16 * (K / 2.5) * (d + h) ** 2.5 / h)
    assert abs(fd - contact_force(r, K, RC)) <= bound
    assert contact_force(r, K, RC) == pytest.approx(K * d ** 1.5, rel=1e-13)  # k (rc - r)^1.5


def test_contact_law_vanishes_at_and_beyond_the_cutoff():
    r = np.array([RC, RC + 1e-12, RC + 0.5, 2 * RC, 1e6])
    assert np.all(contact_potential(r, K, RC) == 0.0) and np.all(contact_force(r, K, RC) == 0.0)


def test_lepton_expression_is_the_potential():
    ball = BallContact(stiffness=K * 1.0000000000000002, cutoff=2.718281828459045, radius=2.2)
    expr = contact_lepton(ball)
    assert "r" in expr and "^" in expr
    for r in (0.0, 0.5, 1.0, 2.0, 2.5, 2.7):
        got = eval(expr.replace("^", "**"), {"__builtins__": {}}, {"r": float(r)})
        want = float(contact_potential(r, ball.stiffness, ball.cutoff))
        assert want > 0 and abs(got - want) <= 1e-15 * want


def test_contact_energy_by_hand():
    # the ball moved down to (0, 1.5) on the small plate (rc = 2 + 1/2): only the two top-row particles
    # (+-0.5, -0.5) are inside rc, at r = sqrt(0.25 + 4) = sqrt(4.25); the next, (+-1.5, -0.5), are at
    # sqrt(2.25 + 4) = 2.5 = rc exactly (no contribution)
    scene = load_scene("penetration", SMALL)
    p = scene.particles
    x = p.positions.copy()
    x[-1] = [0.0, 1.5]
    moved = dataclasses.replace(scene, particles=Particles.create(x, p.velocities, p.masses, types=p.types))
    k = 10 * E / 1.0
    assert contact_energy(moved) == pytest.approx(2 * (k / 2.5) * (2.5 - math.sqrt(4.25)) ** 2.5, rel=1e-14)


# ------------------------------------------------------------------------------------------------- deck

ODD = SMALL[:3] + ["ball_radius=2.718281828459045", "gap=0.1234567890123", "youngs=25.123456789012345",
                   "poisson=0.3141592653589793", "density=1.1000000000000001", "yield_stress=0.4999999999999999",
                   "hardening=0.0123456789", "q1=0.0612345678901", "q2=0.0011", "hourglass=9.87654321",
                   "ball_density=0.7777777777777777", "ball_speed=1.2345678901234567"]


def test_deck_commands_material_card_and_contact(tmp_path):
    scene = load_scene("penetration", ODD, {"steps": 37})
    deck = write_deck(scene)
    deck.write(tmp_path)
    lines = (tmp_path / "in.lmp").read_text().splitlines()
    cmd = [ln.split("#")[0].strip() for ln in lines if ln.split("#")[0].strip()]
    solid = next(o for o in scene.interactions if o.kind == "tlsph")
    ball = next(o for o in scene.interactions if o.kind == "ball_contact")
    assert "newton off" in cmd and "atom_style smd" in cmd and "group tlsph type 1" in cmd
    assert [c for c in cmd if re.match(r"run\s", c)] == ["run 37"]  # one run: smd/tlsph's setup advances stress
    card = next(c for c in cmd if c.startswith("pair_coeff 1 1 "))
    tok = card.split()
    assert tok[:5] == ["pair_coeff", "1", "1", "smd/tlsph", "*COMMON"]
    # LAMMPS's *COMMON order: rho0 E nu q1 q2 hg cp; then *STRENGTH_LINEAR_PLASTIC Y H, *EOS_LINEAR, *END
    assert [float(v) for v in tok[5:12]] == [1.1000000000000001, 25.123456789012345, 0.3141592653589793,
                                              0.0612345678901, 0.0011, 9.87654321, solid.heat_capacity]
    assert tok[12] == "*STRENGTH_LINEAR_PLASTIC"
    assert [float(v) for v in tok[13:15]] == [0.4999999999999999, 0.0123456789]
    assert tok[15:] == ["*EOS_LINEAR", "*END"]
    style = next(c for c in cmd if c.startswith("pair_style "))
    assert style.split()[1:4] == ["hybrid/overlay", "smd/tlsph", "lepton"] and float(style.split()[4]) == ball.cutoff
    m = re.fullmatch(r'pair_coeff 1 2 lepton "([^"]+)" (\S+)', next(c for c in cmd if c.startswith("pair_coeff 1 2")))
    assert m and m.group(1) == contact_lepton(ball) and float(m.group(2)) == ball.cutoff
    # rc = R + s/2 and k = 10 E / sqrt(s) at s = 1, written at full precision
    assert ball.cutoff == 2.718281828459045 + 0.5 and ball.stiffness == 10 * 25.123456789012345
    assert f"{ball.stiffness / 2.5!r}*" in m.group(1)


def test_data_file_atom_lines_at_full_precision():
    scene = load_scene("penetration", ODD, {"steps": 37})
    data = write_deck(scene).data.splitlines()
    atoms = data[data.index("Atoms # smd") + 2:]
    atoms = atoms[:atoms.index("")]
    assert len(atoms) == 41
    p = scene.particles
    rho, r, s = 1.1000000000000001, 2.718281828459045, 1.0
    # id type mol volume mass radius contact_radius x0 y0 z0 x y z
    first = atoms[0].split()
    assert first[:3] == ["1", "1", "1"]
    assert [float(v) for v in first[3:]] == [s * s, rho * s * s, 2.01 * s / 2, s / 2, *p.positions[0], 0.0,
                                             *p.positions[0], 0.0]
    assert p.positions[0].tolist() == [-9.5, -1.5]  # the first cell centre of [-10, 10] x [-2, 0]
    ball = atoms[-1].split()
    assert ball[:3] == ["41", "2", "42"]  # its own molecule (1 + id)
    yb = r + 0.1234567890123  # R + gap
    assert [float(v) for v in ball[3:]] == [math.pi * r * r, math.pi * r * r * 0.7777777777777777, r, r,
                                            0.0, yb, 0.0, 0.0, yb, 0.0]
    vel = data[data.index("Velocities") + 2:]
    assert vel[0].split() == ["1", "0.0", "0.0", "0.0"]
    assert vel[40].split()[0] == "41" and [float(v) for v in vel[40].split()[1:]] == [0.0, -1.2345678901234567, 0.0]


# ------------------------------------------------------------------------------------ deleted particles

def test_deleted_particles_reads_lammps_messages(tmp_path):
    assert deleted_particles(tmp_path) is None  # no log.lammps
    (tmp_path / "log.lammps").write_text("LAMMPS (22 Jul 2025)\nStep Time KinEng\n0 0 25.1\n100 1 25.1\n"
                                         "Loop time of 0.2 on 1 procs for 100 steps with 41 atoms\n")
    assert deleted_particles(tmp_path) is None
    (tmp_path / "log.lammps").write_text(
        "Step Time KinEng\n0 0 25.1\n"
        "deleting particle [296] because det(F)=2.0001463 is outside stable range 0.2 -- 2\n"
        "deleting particle [297] because det(F)=0.1 is outside stable range 0.2 -- 2\n100 1 25.1\n")
    msg = deleted_particles(tmp_path)
    assert msg is not None and "\n" not in msg
    assert "particle 296" in msg and "det F = 2.0001463" in msg and "297" not in msg


def test_deleted_particles_message_drops_lammps_stray_f(tmp_path):
    # the line exactly as this LAMMPS writes it (a run with ball_speed = 20 on the small plate)
    (tmp_path / "log.lammps").write_text("deleting particle [30] because det(F)=0.07127541989153233f is outside "
                                         "stable range 0.2 -- 2 \n")
    msg = deleted_particles(tmp_path)
    assert "particle 30" in msg
    assert re.search(r"det F = 0\.07127541989153233(?![0-9f])", msg)


# ---------------------------------------------------------------------------------- both engines, small

def test_both_engines_agree_step_for_step(small_runs):
    ref, lmp = small_runs["reference_dir"], small_runs["lammps_dir"]
    assert small_runs["reference"]["status"] == "ok" and small_runs["lammps"]["status"] == "ok"
    fa, fb = frames(ref), frames(lmp)
    assert [f.step for f in fa] == [f.step for f in fb] == list(range(STEPS + 1))
    for a, b in zip(fa, fb):
        assert np.array_equal(a.ids, b.ids)
        assert np.max(np.abs(a.x - b.x)) < 1e-12
        for c in ("vx", "vy"):
            assert np.max(np.abs(a.columns[c] - b.columns[c])) < 1e-12
    # the contact did act: the ball slowed below its initial 2
    assert fa[-1].columns["vy"][-1] > -1.9
    # the two thermo.csv agree as well (pe = contact energy + internal energy sum, on both)
    ta, tb = thermo(ref), thermo(lmp)
    assert np.max(np.abs(ta[:, 2:] - tb[:, 2:])) < 1e-12 * ta[0, 4]


def test_momentum_is_conserved_to_roundoff(small_runs):
    # no external force on plate + ball, and every pair term is antisymmetric: P is constant to roundoff
    m = small_runs["scene"].particles.masses
    p0 = np.array([0.0, -2.0 * math.pi * 2.0 ** 2])  # the ball: mass pi R^2 at (0, -2)
    for eng in ("reference", "lammps"):
        for f in frames(small_runs[eng + "_dir"])[::10]:
            p = np.array([np.sum(m * f.columns["vx"]), np.sum(m * f.columns["vy"])])
            assert np.linalg.norm(p - p0) < 1e-12 * np.linalg.norm(p0)


def _energy_error_and_power(run_dir, scene):
    """(E_n - E_0, P_n): the internal energy sum's rate P_n = (U_n - U_{n-1}) / dt, U = pe - contact energy."""
    ball = next(o for o in scene.interactions if o.kind == "ball_contact")
    th = thermo(run_dir)
    contact = []
    for f in frames(run_dir):
        x = f.x[:, :2]
        c = x[f.types == 2][0]
        contact.append(float(np.sum(contact_potential(np.linalg.norm(x[f.types == 1] - c, axis=1), ball.stiffness,
                                                      ball.cutoff))))
    u = th[:, 3] - np.array(contact)
    return th[:, 4] - th[0, 4], np.r_[0.0, np.diff(u) / scene.run.dt]


def test_energy_error_is_the_euler_step_of_the_internal_energy(small_runs, tmp_path):
    # The velocity-Verlet work is the trapezoid rule of the stress power P, while esph is advanced by an explicit
    # Euler step with the rate at the step's end (twoview.engines.reference.tlsph): the right-point sum exceeds the
    # trapezoid by (dt/2)(P_n - P_0), so E_n - E_0 = (dt/2) P_n + O(dt^2) (P_0 = 0: no contact, no strain).  So
    # max |E - E0| halves with dt (first order), and what is left after removing (dt/2) P is second order.
    scene = small_runs["scene"]
    dt = scene.run.dt
    err, power = _energy_error_and_power(small_runs["reference_dir"], scene)
    lerr, lpower = _energy_error_and_power(small_runs["lammps_dir"], scene)
    assert np.max(np.abs(lerr - err)) < 1e-11 and np.max(np.abs(lerr - 0.5 * dt * lpower)) == pytest.approx(
        np.max(np.abs(err - 0.5 * dt * power)), rel=1e-6)
    half = load_scene("penetration", SMALL, {"dt": dt / 2, "steps": 2 * STEPS, "dump_every": 1, "thermo_every": 1})
    assert run_scene(half, tmp_path / "half", "reference", progress=False)["status"] == "ok"
    herr, hpower = _energy_error_and_power(tmp_path / "half", half)
    first, first_half = np.max(np.abs(err)), np.max(np.abs(herr))
    rest, rest_half = np.max(np.abs(err - 0.5 * dt * power)), np.max(np.abs(herr - 0.25 * dt * hpower))
    assert first / first_half == pytest.approx(2.0, abs=0.2)  # O(dt)
    assert rest < 0.25 * first and 3.5 < rest / rest_half < 5.0  # O(dt^2)


def test_penetration_command_compares_the_two_runs(small_runs, tmp_path, capsys):
    out = tmp_path / "fig"
    rc, cap = run_cli(["penetration", str(small_runs["reference_dir"]), str(small_runs["lammps_dir"]), "-o",
                       str(out)], capsys)
    assert rc == 0, cap.err
    assert {p.name for p in out.iterdir()} >= {"fig11.png", "history.png", "penetration.json"}
    for name in ("fig11.png", "history.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rec = json.loads((out / "penetration.json").read_text())
    (c,) = rec["comparisons"]
    assert {c["a"], c["b"]} == {"reference", "lammps"}
    assert c["max_vy_difference"] < 1e-12 and c["n_times"] == STEPS + 1


# ------------------------------------------------------------------------- a particle LAMMPS deletes

FAST = SMALL + ["ball_speed=20"]  # ten times the scene's speed: the top row is crushed within 0.15 time


def test_reference_raises_where_lammps_would_delete():
    system = build_system(load_scene("penetration", FAST, {"steps": STEPS}))
    system.setup()
    with pytest.raises(SolidStateError) as err:
        for _ in range(STEPS):
            system.step()
    e = err.value
    # det F outside LAMMPS's [0.2, 2]; the particle right under the ball: a top-row particle (ids 21..40,
    # x = -9.5 + (id - 21)), one of the two at x = +-0.5 next to the ball's axis x = 0
    assert not 0.2 <= e.det_f <= 2.0
    assert e.particle in (30, 31)


def test_deleted_particle_makes_both_engines_unstable(tmp_path, capsys):
    msgs, summaries = {}, {}
    for eng in ("reference", "lammps"):
        out = tmp_path / eng
        sets = [a for s in FAST for a in ("--set", s)]
        argv = ["run", "penetration", *sets, "--engine", eng, "--steps", str(STEPS), "-q", "-o", str(out)]
        rc, cap = run_cli(argv, capsys)
        summaries[eng] = json.loads((out / "summary.json").read_text())
        assert rc == 3, cap.err  # exit 3: the run became unstable
        assert summaries[eng]["status"] == "unstable", summaries[eng]["message"]
        msgs[eng] = summaries[eng]["message"]
        assert "particle" in msgs[eng] and "det F" in msgs[eng]
    # LAMMPS went on without the particle: all its steps ran, and still the run is not ok
    assert summaries["lammps"]["steps_completed"] == STEPS and "LAMMPS deleted particle" in msgs["lammps"]
    assert summaries["reference"]["steps_completed"] < STEPS
    first = {eng: int(re.search(r"particle (\d+)", m).group(1)) for eng, m in msgs.items()}
    assert first["reference"] == first["lammps"]
    dets = {eng: float(re.search(r"det F = ([0-9.eE+-]+)", m).group(1)) for eng, m in msgs.items()}
    assert dets["reference"] == pytest.approx(dets["lammps"], rel=1e-12)  # same step, same particle, roundoff
    # an unstable run is no input for twoview penetration
    fig = tmp_path / "fig"
    line = refused(["penetration", str(tmp_path / "lammps"), "-o", str(fig)], capsys, fig)
    assert "unstable" in line


# ------------------------------------------------------------------------------- solid-block, uniaxial

def test_uniaxial_strain_elastic_limit(tmp_path):
    # a 24 x 24 block compressed at rate -0.02 to t = 2 (yield at t = 1.3; the release from the free edges
    # x = +-12 reaches the centre region |x| < 2 at (12 - 2) / c_p = 1.7, after the fit of the modulus)
    scene = load_scene("solid-block", ["case=uniaxial", "size=24", "width=3", "spacing=1"], {"time": 2.0})
    s = run_scene(scene, tmp_path / "u", "reference", progress=False)
    assert s["status"] == "ok"
    o = s["observables"]
    # radial return puts the deviator exactly on the von Mises surface: sqrt(3/2) |s| = Y
    assert o["yield_equivalent_stress"] == pytest.approx(0.5, abs=1e-9)
    # uniaxial strain: sigma_xx = (K + 4G/3) eps = (lambda + 2G) eps, lambda + 2G = E (1 - nu) / ((1 + nu)(1 - 2 nu))
    # = 25 * 0.7 / (1.3 * 0.4) = 33.6538
    m = E * (1 - NU) / ((1 + NU) * (1 - 2 * NU))
    assert o["uniaxial_modulus"] == pytest.approx(m, rel=1e-3)
    # yield where 2G |eps| = Y: |eps| = Y (1 + nu) / E = 0.026, seen within one frame (dump every 10 steps = 0.1
    # time: |d eps| = 0.02 * 0.1 / (1 - 0.02 t) < 2.1e-3)
    y_strain = 0.5 * (1 + NU) / E
    assert y_strain <= o["yield_onset_strain"] < y_strain + 2.1e-3


def test_convergence_differences_of_successive_spacings():
    # exact arithmetic on made-up measures: |a - b| per key, coarsest spacing first, None where one is missing
    from twoview.scenes.penetration import convergence
    obs = {0.25: {"depth_t20": 27.5, "ball_vy_t20": -1.35}, 1.0: {"depth_t20": 26.75, "ball_vy_t20": -1.25},
           0.5: {"depth_t20": 27.25, "ball_vy_t20": -1.375, "plastic_area_t20": 3.0}}
    out = convergence(obs)
    assert [c["spacings"] for c in out] == [[1.0, 0.5], [0.5, 0.25]]
    assert out[0]["differences"]["depth_t20"] == 0.5 and out[1]["differences"]["depth_t20"] == 0.25
    assert out[0]["differences"]["ball_vy_t20"] == 0.125
    assert out[0]["differences"]["plastic_area_t20"] is None and out[1]["differences"]["bottom_deflection_t20"] is None
    assert convergence({1.0: {}}) == []
