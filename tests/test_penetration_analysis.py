"""Penetration measures (Hoover 2007, section VII, Fig. 11) and the solid's exact solutions, on synthetic run
directories whose answers are known by construction."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from twoview.analysis.penetration import (ball_history, bottom_surface, compare_histories, history, plate_measures,
                                          pulse_position, run_measures, time_key, uniaxial_history, wave_front)
from twoview.errors import ReadError
from twoview.physics.solid_theory import elastic_constants, uniaxial_strain_stress, wave_speeds, yield_point
from twoview.plotting_penetration import fig11_figure, history_figure, uniaxial_figure, wave_figure
from twoview.trajio import iter_frames, write_frame

SOLID = ("ep", "sxx", "syy", "szz", "sxy", "seq")


def write_run(path, frames, dt, parameters):
    """A run directory: summary.json (dt, parameters) and traj.dump, frames = [(step, ids, types, x, v, extra)]."""
    path.mkdir(parents=True, exist_ok=True)
    (path / "summary.json").write_text(json.dumps({"dt": dt, "parameters": parameters}))
    with (path / "traj.dump").open("w") as fh:
        for step, ids, types, x, v, extra in frames:
            lo, hi = x.min(axis=0) - 5.0, x.max(axis=0) + 5.0
            write_frame(fh, step, [lo[0], lo[1], -0.5], [hi[0], hi[1], 0.5], (False, False, True), ids, types,
                        x, v, {k: extra.get(k, np.zeros(len(ids))) for k in SOLID})
    return path


def plate_lattice(half_width, thickness, s):
    """Square lattice -half_width <= x <= half_width, -thickness <= y <= 0 (spacing s), top row at y = 0."""
    nx, ny = int(round(2 * half_width / s)) + 1, int(round(thickness / s)) + 1
    gx, gy = np.meshgrid(-half_width + s * np.arange(nx), -s * np.arange(ny))
    return np.column_stack([gx.ravel(), gy.ravel()])


def penetration_run(path, vy=-0.5, y_ball=4.0, radius=1.5, s=0.5, dt=0.01, every=10, nframes=41,
                    displacement=None, ep=None):
    """A plate (type 1) and a ball (type 2, highest id) at x = 0 moving at constant vy from y_ball.
    ``displacement(x0, y0, t)`` -> uy and ``ep(x0, y0, t)`` prescribe the plate's field."""
    plate = plate_lattice(5.0, 2.0, s)
    n = len(plate)
    ids, types = np.arange(1, n + 2), np.r_[np.ones(n, int), 2]
    frames = []
    for k in range(nframes):
        step = k * every
        t = step * dt
        xp = plate.copy()
        if displacement is not None:
            xp[:, 1] += displacement(plate[:, 0], plate[:, 1], t)
        x = np.vstack([xp, [0.0, y_ball + vy * t]])
        v = np.zeros((n + 1, 2))
        v[-1] = [0.0, vy]
        extra = {}
        if ep is not None:
            e = ep(plate[:, 0], plate[:, 1], t)
            extra = {"ep": np.r_[e, 0.0], "seq": np.r_[100.0 * e, 0.0]}
        frames.append((step, ids, types, x, v, extra))
    params = {"half_width": 5.0, "thickness": 2.0, "spacing": s, "ball_radius": radius, "ball_speed": -vy}
    return write_run(path, frames, dt, params)


def png_ok(path):
    data = path.read_bytes()
    return data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


# Ball history --------------------------------------------------------------------------------------------------

def test_ball_at_constant_velocity_gives_depth_linear_in_time(tmp_path):
    # y_ball(t) = 4 - 0.5 t, R = 1.5, plate top y = 0: depth = 0 - (y_ball - R) = R - 4 + 0.5 t, i.e. offset -2.5
    # and slope 0.5 = -vy (by the definition depth = y_top - (y_ball - R)).
    run = penetration_run(tmp_path / "run")
    b = ball_history(run)
    t = np.arange(41) * 10 * 0.01
    assert np.allclose(b["time"], t, rtol=0, atol=1e-15)
    assert np.allclose(b["depth"], -2.5 + 0.5 * t, rtol=0, atol=1e-12)
    slope, offset = np.polyfit(b["time"], b["depth"], 1)
    assert slope == pytest.approx(0.5, abs=1e-12) and offset == pytest.approx(-2.5, abs=1e-12)
    assert np.all(b["vy"] == -0.5) and np.all(b["vx"] == 0.0) and b["top"] == 0.0 and b["radius"] == 1.5


def test_history_and_run_measures_at_nearest_frames(tmp_path):
    # Frames every 0.1 in time; 1.23 -> the frame at 1.2, 2.5 exactly, 9.0 (past the end, 4.0) -> the last.
    run = penetration_run(tmp_path / "run")
    h = history(run, (1.23, 2.5, 9.0))
    assert np.allclose(h["time"], [1.2, 2.5, 4.0], rtol=0, atol=1e-12)
    assert np.allclose(h["depth"], -2.5 + 0.5 * h["time"], rtol=0, atol=1e-12)
    assert np.all(h["deflection"] == 0.0) and np.all(h["plastic_area"] == 0.0)
    m = run_measures(run, times=(1.0, 2.5))
    assert m["time_t1"] == pytest.approx(1.0) and m["depth_t2p5"] == pytest.approx(-2.5 + 1.25)
    assert m["ball_vy_final"] == -0.5 and m["depth_final"] == pytest.approx(-0.5)
    assert m["depth_max"] == pytest.approx(-0.5) and m["time_depth_max"] == pytest.approx(4.0)
    assert all(isinstance(v, float) for v in m.values())
    assert time_key(4.0) == "t4" and time_key(2.5) == "t2p5" and time_key(12) == "t12"


def test_ball_must_be_the_highest_id_of_type_2(tmp_path):
    x = np.array([[0.0, 0.0], [1.0, 0.0]])
    run = write_run(tmp_path / "bad", [(0, np.array([1, 2]), np.array([2, 1]), x, np.zeros((2, 2)), {})], 0.1,
                    {"ball_radius": 1.0, "spacing": 1.0})
    with pytest.raises(ReadError, match="type 2"):
        ball_history(run)


def test_compare_histories_interpolates_onto_common_times():
    # a: vy = -1 + 0.1 t on t = 0, 0.1, ..., 5; b on the coarser t = 0, 0.5, ..., 4 is vy_a + 0.01 t, depth_a - 0.02 t.
    # b is linear, so linear interpolation is exact: the common times are a's within [0, 4], the differences
    # 0.01 t and 0.02 t are largest at t = 4: 0.04 and 0.08.
    ta, tb = np.linspace(0, 5, 51), np.linspace(0, 4, 9)
    a = {"time": ta, "vy": -1 + 0.1 * ta, "depth": 0.3 * ta - 1}
    b = {"time": tb, "vy": -1 + 0.1 * tb + 0.01 * tb, "depth": 0.3 * tb - 1 - 0.02 * tb}
    d = compare_histories(a, b)
    assert d["interpolated"] and d["n_times"] == 41 and d["t_end"] == pytest.approx(4.0)
    assert d["max_vy_difference"] == pytest.approx(0.04, abs=1e-12)
    assert d["max_depth_difference"] == pytest.approx(0.08, abs=1e-12)
    assert d["time_max_vy_difference"] == pytest.approx(4.0) and d["time_max_depth_difference"] == pytest.approx(4.0)
    same = compare_histories(a, a)
    assert not same["interpolated"] and same["max_vy_difference"] == 0.0 and same["n_times"] == 51


# Plate measures ------------------------------------------------------------------------------------------------

D0, A_W, S, T = 0.3, 2.0, 0.5, 2.0


def bowl(x0, y0, t):
    """uy = -D0 t exp(-(x0/a)^2)(1 + y0/(2T)): largest at x0 = 0 on the top (y0 = 0): D0 t; on the bottom
    (y0 = -T) half that."""
    return -D0 * t * np.exp(-(x0 / A_W) ** 2) * (1.0 + y0 / (2.0 * T))


def plastic_patch(x0, y0, t):
    """ep = 0.01 t on |x0| <= 2 s, y0 >= -s (5 columns x 2 rows = 10 particles); 5e-4 (below the 1e-3 threshold)
    on the row y0 = -2 s under it."""
    core = (np.abs(x0) <= 2 * S + 1e-9) & (y0 >= -S - 1e-9)
    weak = (np.abs(x0) <= 2 * S + 1e-9) & (np.abs(y0 + 2 * S) < 1e-9)
    return t * (0.01 * core + 5e-4 * weak)


def test_plate_measures_of_a_prescribed_field(tmp_path):
    run = penetration_run(tmp_path / "run", s=S, displacement=bowl, ep=plastic_patch, nframes=21)
    frames = list(iter_frames(run / "traj.dump"))
    first, last = frames[0], frames[-1]
    t = last.step * 0.01  # 2.0
    m = plate_measures(first, last, S)
    assert m["deflection"] == pytest.approx(D0 * t, abs=1e-12) and m["deflection_x"] == 0.0
    assert m["bottom_deflection"] == pytest.approx(0.5 * D0 * t, abs=1e-12) and m["bottom_deflection_x"] == 0.0
    assert m["plastic_count"] == 10 and m["plastic_area"] == pytest.approx(10 * S**2)
    assert m["plastic_xmin"] == pytest.approx(-2 * S) and m["plastic_xmax"] == pytest.approx(2 * S)
    # deepest plastic particle: x0 = 0, y0 = -s, now at -s + bowl(0, -s, t); top y_top = 0
    assert m["plastic_depth"] == pytest.approx(S - bowl(0.0, -S, t), abs=1e-12)
    assert m["max_ep"] == pytest.approx(0.01 * t) and m["max_seq"] == pytest.approx(100 * 0.01 * t)
    # a higher threshold than 0.01 t = 0.02 leaves no plastic zone; extents NaN
    none = plate_measures(first, last, S, threshold=0.05)
    assert none["plastic_count"] == 0 and math.isnan(none["plastic_depth"])
    # the first frame against itself: no displacement
    assert plate_measures(first, first, S)["deflection"] == 0.0


def test_bottom_surface_is_the_lowest_particle_of_each_column():
    x = plate_lattice(1.0, 1.0, 0.5)  # 5 columns x 3 rows, bottom row y = -1
    b = bottom_surface(x[:, 0], x[:, 1], 0.5)
    assert b.sum() == 5 and np.all(x[b, 1] == -1.0)


# Wave front ----------------------------------------------------------------------------------------------------

def wave_run(path, component, c=1.7, x1=0.3, w=3.0, amp=1e-3, dt=0.25, nframes=81):
    """A block, lattice spacing 1, x = -40..40, y = -5..5; v_component = (amp/2)[g(x - p) + g(x + p)],
    g(u) = exp(-(u/w)^2), p = x1 + c t: two Gaussian pulses whose peaks are at +-(x1 + c t) exactly."""
    gx, gy = np.meshgrid(np.arange(-40.0, 41.0), np.arange(-5.0, 6.0))
    x = np.column_stack([gx.ravel(), gy.ravel()])
    n = len(x)
    ids, types = np.arange(1, n + 1), np.ones(n, int)
    frames = []
    for k in range(nframes):
        p = x1 + c * k * dt
        v = np.zeros((n, 2))
        bumps = np.exp(-((x[:, 0] - p) / w) ** 2) + np.exp(-((x[:, 0] + p) / w) ** 2)
        v[:, "xy".index(component)] = 0.5 * amp * bumps
        frames.append((k, ids, types, x, v, {}))
    return write_run(path, frames, dt, {})


@pytest.mark.parametrize("component", ["x", "y"])
def test_wave_front_recovers_the_pulse_speed(tmp_path, component):
    c, x1, w = 1.7, 0.3, 3.0
    run = wave_run(tmp_path / component, component, c=c, x1=x1, w=w)
    f = wave_front(run, component, c_p=c)
    # Gaussian samples at the columns: the log-parabola vertex is exact, the mirror pulse (4 w or more away
    # once x_peak > 2 w) moves the first points by ~3e-6 spacings, the fit's slope by less than 1e-6.
    assert f["c"] == pytest.approx(c, abs=1e-6) and f["x0"] == pytest.approx(x1, abs=1e-5)
    assert np.all(np.abs(f["x_peak"][f["used"]] - (x1 + c * f["t"][f["used"]])) < 1e-5)
    # default width from the first frame: <x^2> of a Gaussian about 0.3 is w^2/2 + x1^2, so sqrt(w^2 + 2 x1^2)
    assert f["width"] == pytest.approx(math.sqrt(w**2 + 2 * x1**2), rel=1e-6)
    # L/2 = 40 + s/2; window: first x_peak > 2 w' to before x_peak >= 0.8 L/2 (binding before (L/2 - 2)/c_p = 22.6)
    assert f["half_length"] == 40.5 and f["band"] == 2.0
    t = f["t"]
    assert f["window"][0] == pytest.approx(t[np.argmax(x1 + c * t > 2 * f["width"])])
    assert f["window"][1] == pytest.approx(t[np.argmax(x1 + c * t >= 0.8 * 40.5)])
    assert f["n_used"] == int(np.sum((t >= f["window"][0]) & (t < f["window"][1])))
    # the lateral-release limit binds when c_p is large: (40.5 - 2) / 4 = 9.625
    g = wave_front(run, component, c_p=4.0)
    assert g["window"][1] == pytest.approx(9.625) and g["c"] == pytest.approx(c, abs=1e-6)
    # an explicit window
    h = wave_front(run, component, window=(5.0, 10.0))
    assert h["window"] == [5.0, 10.0] and h["n_used"] == 21  # t = 5, 5.25, ..., 10
    assert h["c"] == pytest.approx(c, abs=1e-6)


def test_pulse_position_log_parabola_is_exact_for_a_gaussian():
    # Samples of exp(-((x - 7.37)/2.5)^2) at the integers: the parabola through the logs peaks at 7.37.
    x = np.arange(0.0, 20.0)
    assert pulse_position(x, np.exp(-((x - 7.37) / 2.5) ** 2), 1.0) == pytest.approx(7.37, abs=1e-12)


# Uniaxial strain: exact solution --------------------------------------------------------------------------------

E, NU, Y = 1.0, 0.25, 0.01
# E = 1, nu = 1/4: G = E/(2(1+nu)) = 0.4, K = E/(3(1-2nu)) = 2/3, lambda = E nu/((1+nu)(1-2nu)) = 0.4, M = 1.2
G, K, M = 0.4, 2.0 / 3.0, 1.2


def test_elastic_constants_and_wave_speeds():
    c = elastic_constants(E, NU)
    assert c["shear"] == pytest.approx(G) and c["bulk"] == pytest.approx(K)
    assert c["lame_lambda"] == pytest.approx(0.4) and c["m_modulus"] == pytest.approx(M)
    cp, cs = wave_speeds(E, NU, 2.0)  # sqrt(1.2/2), sqrt(0.4/2)
    assert cp == pytest.approx(math.sqrt(0.6)) and cs == pytest.approx(math.sqrt(0.2))
    with pytest.raises(ValueError):
        elastic_constants(1.0, 0.5)


@pytest.mark.parametrize("rate", [-0.01, 0.01])
def test_yield_point_by_hand(rate):
    # eps_y = Y/(2G) = 0.0125 (log strain), reached when 1 + rate t = exp(sign(rate) 0.0125);
    # sxx there = M sign(rate) eps_y: -(K + 4G/3) Y/(2G) = -0.015 in compression, +0.015 in tension.
    sign = math.copysign(1.0, rate)
    yp = yield_point(rate, E, NU, Y)
    assert yp["strain"] == pytest.approx(sign * 0.0125)
    assert yp["time"] == pytest.approx((math.exp(sign * 0.0125) - 1.0) / rate, rel=1e-14)
    assert yp["sxx"] == pytest.approx(sign * 0.015, rel=1e-14)
    assert yp["syy"] == pytest.approx(sign * 0.4 * 0.0125, rel=1e-14)  # lambda eps_y
    s = uniaxial_strain_stress(np.array([yp["time"]]), rate, E, NU, Y)
    assert s["sxx"][0] == pytest.approx(yp["sxx"], rel=1e-12) and s["seq"][0] == pytest.approx(Y, rel=1e-12)
    assert s["ep"][0] == pytest.approx(0.0, abs=1e-15)


def test_uniaxial_strain_stress_by_hand():
    rate = -0.01
    # elastic slope at t = 0: d sxx/dt = M d eps/dt = M rate (d eps/dt = rate/(1 + rate t) = rate at t = 0)
    h = 1e-6
    s = uniaxial_strain_stress(np.array([0.0, h]), rate, E, NU, Y)
    assert (s["sxx"][1] - s["sxx"][0]) / h == pytest.approx(M * rate, rel=1e-5)
    assert (s["syy"][1] - s["syy"][0]) / h == pytest.approx((K - 2 * G / 3) * rate, rel=1e-5)
    # plastic, at eps = -0.03 (1 + rate t = exp(-0.03)): sxx = K eps - (2/3) Y = -0.02 - 0.0066667,
    # syy = szz = K eps + Y/3 = -0.02 + 0.0033333, seq = Y, ep = (2/3)(0.03 - 0.0125) = 0.0116667
    t = np.expm1(-0.03) / rate
    p = uniaxial_strain_stress(t, rate, E, NU, Y)
    assert p["strain"] == pytest.approx(-0.03, rel=1e-12)
    assert p["sxx"] == pytest.approx(-0.02 - 0.02 / 3, rel=1e-12)
    assert p["syy"] == pytest.approx(-0.02 + 0.01 / 3, rel=1e-12) and p["szz"] == p["syy"]
    assert p["seq"] == pytest.approx(Y, rel=1e-12) and p["ep"] == pytest.approx(2 / 3 * 0.0175, rel=1e-12)
    with pytest.raises(ValueError):
        uniaxial_strain_stress(200.0, rate, E, NU, Y)  # 1 + rate t < 0


def test_plastic_strain_matches_a_radial_return_integration():
    # LAMMPS smd's LinearPlasticStrength, integrated step by step for D = diag(d, 0, 0), d = rate/(1 + rate t):
    # trial deviator s + 2 G dt dev(D), J2 = sqrt(3/2)|s_trial|, if J2 > Y: dep = (J2 - Y)/(3G), s *= Y/J2;
    # pressure part: -p += K tr(D) dt.  It must approach ep = (2/3)(|eps| - eps_y) and the stresses.
    rate, dt, nsteps = -0.01, 0.002, 2000
    s, mean, ep = np.zeros(3), 0.0, 0.0
    for k in range(nsteps):
        t = (k + 0.5) * dt
        d = rate / (1.0 + rate * t)
        dev = d * np.array([2.0, -1.0, -1.0]) / 3.0
        trial = s + 2.0 * G * dt * dev
        j2 = math.sqrt(1.5) * float(np.linalg.norm(trial))
        if j2 > Y:
            ep += (j2 - Y) / (3.0 * G)
            trial *= Y / j2
        s, mean = trial, mean + K * d * dt
    exact = uniaxial_strain_stress(nsteps * dt, rate, E, NU, Y)
    assert ep == pytest.approx(float(exact["ep"]), rel=1e-3)
    assert mean + s[0] == pytest.approx(float(exact["sxx"]), rel=1e-6)
    assert mean + s[1] == pytest.approx(float(exact["syy"]), rel=1e-6)


def uniaxial_run(path, rate=-0.01, dt=0.1, nframes=41):
    """A block X, Y in -5..5 (spacing 1) stretched homogeneously, x = (1 + rate t) X, v_x = rate X (the Lagrangian
    field), carrying the exact stresses and ep."""
    gx, gy = np.meshgrid(np.arange(-5.0, 6.0), np.arange(-5.0, 6.0))
    X = np.column_stack([gx.ravel(), gy.ravel()])
    n = len(X)
    ids, types = np.arange(1, n + 1), np.ones(n, int)
    frames = []
    for k in range(nframes):
        t = k * dt
        ex = uniaxial_strain_stress(t, rate, E, NU, Y)
        x = X * [1.0 + rate * t, 1.0]
        v = np.column_stack([rate * X[:, 0], np.zeros(n)])
        extra = {c: np.full(n, float(ex[c])) for c in ("sxx", "syy", "szz", "seq", "ep")}
        frames.append((k, ids, types, x, v, extra))
    return write_run(path, frames, dt, {})


def test_uniaxial_history_reads_the_central_means(tmp_path):
    rate, dt = -0.01, 0.1
    run = uniaxial_run(tmp_path / "uni", rate, dt)
    u = uniaxial_history(run)
    t = np.arange(41) * dt
    ex = uniaxial_strain_stress(t, rate, E, NU, Y)
    for c in ("sxx", "syy", "szz", "seq", "ep"):
        assert np.allclose(u[c], ex[c], rtol=0, atol=1e-15)
    assert np.allclose(u["strain"], np.log1p(rate * t), rtol=0, atol=1e-13)  # homogeneous stretch
    assert u["rate"] == pytest.approx(rate) and u["region"] == 2.0 and u["n_region"] == 9  # |X|, |Y| in {0, 1}
    # exact yield at t_y = expm1(-0.0125)/rate = 1.2422; the first frame after it is t = 1.3
    yp = yield_point(rate, E, NU, Y)
    assert u["yield_time"] == pytest.approx(1.3) and u["yield_time_before"] == pytest.approx(1.2)
    assert yp["time"] == pytest.approx(1.2422, abs=1e-4)
    assert u["yield_sxx"] == pytest.approx(float(ex["sxx"][13]))


# Figures -------------------------------------------------------------------------------------------------------

def test_figures_are_written(tmp_path):
    runs = {"reference": penetration_run(tmp_path / "a", s=S, displacement=bowl, ep=plastic_patch, nframes=21),
            "lammps": penetration_run(tmp_path / "b", s=S, vy=-0.45, displacement=bowl, ep=plastic_patch,
                                      nframes=21)}
    fig11_figure(runs, tmp_path / "fig11.png", times=(0.5, 1.0, 2.0), xlim=(-6, 6))
    history_figure(runs, tmp_path / "history.png")
    fronts = {"x": wave_front(wave_run(tmp_path / "wx", "x", dt=0.5, nframes=41), "x", c_p=1.7),
              "y": wave_front(wave_run(tmp_path / "wy", "y", c=1.0, dt=0.5, nframes=41), "y", c_p=1.7)}
    wave_figure(fronts, tmp_path / "wave.png", exact={"x": 1.7, "y": 1.0})
    uniaxial_figure(uniaxial_history(uniaxial_run(tmp_path / "uni")), tmp_path / "uni.png", -0.01, E, NU, Y)
    for name in ("fig11", "history", "wave", "uni"):
        assert png_ok(tmp_path / f"{name}.png")
