"""Smooth-particle fields (Hoover 2007, section III): grid, particle and cell averages, and fields_workflow."""

import json
import warnings

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import j0

from twoview.analysis.fields import cell_fields, grid_fields, particle_fields
from twoview.errors import InputError
from twoview.physics.kernels import lucy_weight
from twoview.trajio import iter_frames, write_frame
from twoview.workflows.analysis import fields_workflow

H = 3.0


def square_lattice(a, m, origin=(0.0, 0.0)):
    """m x m points of spacing a at origin + (k + 1/2) a: (m^2, 2)."""
    i, j = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
    return np.column_stack([origin[0] + (i.ravel() + 0.5) * a, origin[1] + (j.ravel() + 0.5) * a])


def lucy_fourier(k, h=H):
    """2D Fourier transform of Lucy's weight, w^(k) = int w(r) J0(k r) 2 pi r dr (w^(0) = 1)."""
    return quad(lambda r: lucy_weight(r, h, 2) * j0(k * r) * 2 * np.pi * r, 0, h, limit=400)[0]


def brute_grid(x, v, m, lo, L, g, h):
    """O(N G^2) reference: every grid point against every particle, minimum image."""
    xg = lo[0] + (np.arange(g) + 0.5) * L / g
    yg = lo[1] + (np.arange(g) + 0.5) * L / g
    p = np.stack(np.meshgrid(xg, yg, indexing="ij"), -1).reshape(-1, 2)
    d = x[None] - p[:, None]
    d -= L * np.round(d / L)
    w = lucy_weight(np.hypot(d[..., 0], d[..., 1]), h)
    sw, rho = w.sum(1), w @ m
    u = (w * m) @ v / rho[:, None]
    ke = w @ (0.5 * m * np.sum(v * v, 1)) / rho
    temp = np.sum(w * m * np.sum((v[None] - u[:, None]) ** 2, -1), 1) / (2 * sw)
    return {"rho": rho, "vx": u[:, 0], "vy": u[:, 1], "ke": ke, "temperature": temp}


def test_grid_matches_brute_force_with_unequal_masses():
    rng = np.random.default_rng(11)
    lo, L, g = np.array([-3.0, 2.0]), 10.0, 13
    x = rng.uniform(lo, lo + L, (70, 2))
    x[:5] += L  # some particles outside the box: wrapped
    v, m = rng.normal(size=(70, 2)), rng.uniform(0.5, 2.0, 70)
    got = grid_fields(x, v, m, lo, lo + L, g, H)
    ref = brute_grid(x, v, m, lo, L, g, H)
    for key, val in ref.items():
        assert got[key].shape == (g, g)
        # Same sums in a different order: rounding only.
        assert np.max(np.abs(got[key].ravel() - val)) < 1e-12, key
    assert np.allclose(got["xg"], lo[0] + (np.arange(g) + 0.5) * L / g)


def test_particle_fields_match_brute_force():
    rng = np.random.default_rng(12)
    L = 11.0
    x, v, m = rng.uniform(0, L, (80, 2)), rng.normal(size=(80, 2)), rng.uniform(0.5, 2.0, 80)
    f = particle_fields(x, v, m, [0, 0], [L, L], H)
    d = x[:, None] - x[None]
    d -= L * np.round(d / L)
    w = lucy_weight(np.hypot(d[..., 0], d[..., 1]), H)  # self term w(0) on the diagonal
    rho = w @ m
    u = (w * m) @ v / rho[:, None]
    temp = np.sum(w * m * np.sum((v[None] - u[:, None]) ** 2, -1), 1) / (2 * w.sum(1))
    ttot = w @ (0.5 * m * np.sum(v * v, 1)) / w.sum(1)
    assert np.max(np.abs(f["rho"] - rho)) < 1e-12
    assert np.max(np.abs(f["v"] - u)) < 1e-12
    assert np.max(np.abs(f["temperature"] - temp)) < 1e-12
    assert np.max(np.abs(f["temperature_total"] - ttot)) < 1e-12
    assert np.all(f["temperature_total"] >= f["temperature"])  # T_total - T = <m>|u|^2/2 >= 0


@pytest.mark.parametrize("a", [0.5, 1.0])
def test_lattice_density_equals_rho0_up_to_aliasing(a):
    # Poisson summation: a lattice sum of w is rho0 * sum_G w^(G) exp(i G r) over the reciprocal
    # lattice G = 2 pi (p, q) / a, so |rho / rho0 - 1| <= sum_{G != 0} |w^(G)| (truncated at |p|,|q| <= 8;
    # w^ decays as k^-5).  Measured: 9.0e-5 at a = 0.5 (rho0 = 4), 2.9e-3 at a = 1 (rho0 = 1).
    L = 48.0
    x = square_lattice(a, int(round(L / a)))
    rho0 = 1.0 / a**2
    bound = sum(abs(lucy_fourier(2 * np.pi / a * np.hypot(p, q)))
                for p in range(-8, 9) for q in range(-8, 9) if (p, q) != (0, 0))
    g = grid_fields(x, np.zeros_like(x), 1.0, [0, 0], [L, L], 37, H)  # 37: grid incommensurate with lattice
    f = particle_fields(x, np.zeros_like(x), 1.0, [0, 0], [L, L], H)
    err_grid = np.max(np.abs(g["rho"] / rho0 - 1))
    err_part = np.max(np.abs(f["rho"] / rho0 - 1))
    assert err_grid <= 1.05 * bound and err_part <= 1.05 * bound
    assert err_grid > 0.5 * bound  # the aliasing is real and of the predicted size
    assert bound < (1e-4 if a == 0.5 else 3.1e-3)


def test_uniform_flow_with_maxwellian_velocities():
    # Lattice at rho0 = 4, velocities v0 + Maxwellian at T0, shifted/rescaled so the SAMPLE has mean v0 and
    # temperature T0 exactly.  Expected (independent samples with weights w_j):
    #   <v> = v0; per-point scatter of <v>_x: sqrt(T0 sum w^2 / (sum w)^2) = sqrt(T0 int w^2 / rho0);
    #   E[T] = T0 (1 - sum w^2 / (sum w)^2) = T0 (1 - int w^2 / rho0)   (weighted-variance bias, 2.3 %).
    a, L, T0, v0 = 0.5, 48.0, 0.7, np.array([1.5, -0.5])
    x = square_lattice(a, int(L / a))
    rng = np.random.default_rng(5)
    th = rng.normal(size=x.shape)
    th -= th.mean(0)
    th *= np.sqrt(T0 / (0.5 * np.mean(np.sum(th * th, 1))))
    v = v0 + th
    w2 = quad(lambda r: lucy_weight(r, H) ** 2 * 2 * np.pi * r, 0, H)[0]  # int w^2 = 0.0926 for h = 3
    inv_neff = w2 * a**2
    g = grid_fields(x, v, 1.0, [0, 0], [L, L], 48, H)
    p = particle_fields(x, v, 1.0, [0, 0], [L, L], H)
    # The grid mean of <v> is the sample mean (equal weights up to aliasing 1e-4): v0.
    assert np.allclose([g["vx"].mean(), g["vy"].mean()], v0, atol=1e-3)
    assert np.allclose(p["v"].mean(0), v0, atol=1e-3)
    # Scatter of <v>_x across the ~ (L / h)^2 / pi ~ 80 independent regions: ~ 8 % relative error; allow 25 %.
    assert g["vx"].std() == pytest.approx(np.sqrt(T0 * inv_neff), rel=0.25)
    # Mean T: the bias T0/N_eff fluctuates by ~ sqrt(2/80) of itself (~ 0.004 T0): allow 0.006 T0.
    expect = T0 * (1 - inv_neff)
    assert g["temperature"].mean() == pytest.approx(expect, abs=0.006 * T0)
    assert p["temperature"].mean() == pytest.approx(expect, abs=0.006 * T0)
    # Without the bias correction the check would fail: the bias is 2.3 % of T0.
    assert abs(g["temperature"].mean() - T0) > 0.01 * T0
    # The total-kinetic-energy "temperature" counts the flow: <m v^2>/2 = T0 + |v0|^2/2 on average.
    assert p["temperature_total"].mean() == pytest.approx(T0 + 0.5 * v0 @ v0, rel=1e-3)


def test_empty_regions_are_nan_without_warnings():
    rng = np.random.default_rng(6)
    x = rng.uniform(2.0, 4.0, (30, 2))  # a small patch in a 20 x 20 box
    v = rng.normal(size=(30, 2))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        g = grid_fields(x, v, 1.0, [0, 0], [20, 20], 20, H)
        c = cell_fields(x, v, 1.0, [0, 0], [20, 20], 10)
    far = g["weight"] == 0
    assert far.sum() > 200  # most of the box is farther than h from the patch
    assert np.all(g["rho"][far] == 0)
    for key in ("vx", "vy", "ke", "temperature"):
        assert np.all(np.isnan(g[key][far])) and np.all(np.isfinite(g[key][~far]))
    assert np.all(np.isnan(c["temperature"][c["count"] < 2]))
    assert np.all(np.isfinite(c["temperature"][c["count"] >= 2]))
    assert c["count"].sum() == 30 and c["count"][1, 1] == 30  # the patch lies in cell [1, 1] (2 <= x < 4)


def test_periodic_wrap_contributes_on_both_sides():
    L, g = 20.0, 40
    x = np.array([[0.1, 10.0]])  # just inside the lower x edge
    f = grid_fields(x, np.zeros((1, 2)), 1.0, [0, 0], [L, L], g, H)
    yg = f["yg"]
    iy = int(np.argmin(np.abs(yg - 10.0)))
    # Grid point at x = L - 0.25: distance 0.35 through the periodic image, not 19.65.
    assert f["rho"][-1, iy] == pytest.approx(float(lucy_weight(np.hypot(0.35, yg[iy] - 10.0), H)), rel=1e-12)
    assert f["rho"][0, iy] == pytest.approx(float(lucy_weight(np.hypot(0.15, yg[iy] - 10.0), H)), rel=1e-12)
    # The mass on the grid is 1 (normalised weight) up to the quadrature (aliasing) error of a grid of
    # spacing 0.5: at most sum_{G != 0} |w^(G)| = 9.6e-5 (see the lattice test); measured 5.8e-5.
    assert f["rho"].sum() * (L / g) ** 2 == pytest.approx(1.0, abs=1e-4)
    p = particle_fields(np.array([[0.1, 10.0], [L - 0.1, 10.0]]), np.zeros((2, 2)), 1.0, [0, 0], [L, L], H)
    assert p["neighbours"].tolist() == [2, 2]
    assert p["rho"][0] == pytest.approx(float(lucy_weight(0.0, H) + lucy_weight(0.2, H)), rel=1e-12)


def test_cell_fields_plain_averages():
    x = np.array([[0.5, 0.5], [1.5, 0.5], [0.5, 1.5], [3.5, 3.5]])
    v = np.array([[1.0, 0.0], [3.0, 0.0], [2.0, 3.0], [5.0, 5.0]])
    c = cell_fields(x, v, 2.0, [0, 0], [4, 4], 2)  # cells 2 x 2 wide: three particles in [0, 0]
    assert c["count"].tolist() == [[3, 0], [0, 1]]
    assert c["rho"][0, 0] == pytest.approx(3 * 2.0 / 4.0)
    assert c["vx"][0, 0] == pytest.approx(2.0) and c["vy"][0, 0] == pytest.approx(1.0)
    # T = m (mean v^2 - |mean v|^2) / 2 = 2 * ((1 + 9 + 13) / 3 - 5) / 2 = 8/3
    assert c["temperature"][0, 0] == pytest.approx(8.0 / 3.0)
    assert np.isnan(c["temperature"][1, 1])


def test_bad_inputs_are_input_errors():
    x = np.zeros((3, 2))
    with pytest.raises(InputError, match="half the box"):
        grid_fields(x, x, 1.0, [0, 0], [5, 5], 8, H)
    with pytest.raises(InputError, match="shape"):
        grid_fields(np.zeros((3, 3)), np.zeros((3, 3)), 1.0, [0, 0], [10, 10], 8, H)
    with pytest.raises(InputError, match="masses"):
        particle_fields(x, x, [1.0, 2.0], [0, 0], [10, 10], H)


def write_run(run, frames, lo, hi, dt=0.1):
    """A minimal run directory: traj.dump from (step, x, v) frames, thermo.csv, summary.json; no scene.toml."""
    run.mkdir()
    n = len(frames[0][1])
    ids = np.arange(1, n + 1)[::-1]  # written in reverse id order: readers must sort
    with open(run / "traj.dump", "w") as fh:
        for step, x, v in frames:
            write_frame(fh, step, lo, hi, (True, True, True), ids, np.ones(n, int), x[::-1], v[::-1])
    rows = [f"{s},{s * dt!r},{1.0 * n},{0.5 * n},{1.5 * n}\n" for s, _, _ in frames]
    (run / "thermo.csv").write_text("step,time,ke,pe,etotal\n" + "".join(rows))
    (run / "summary.json").write_text(json.dumps({"dt": dt, "n_particles": n, "scene": "synthetic",
                                                  "engine": "test"}))


def test_fields_workflow_writes_files_and_refuses_existing(tmp_path):
    rng = np.random.default_rng(8)
    lo, hi = [-10.0, -8.0, -0.5], [10.0, 12.0, 0.5]  # box not at 0: MDAnalysis shifts it, we shift back
    frames = [(s, rng.uniform(lo[:2], hi[:2], (300, 2)), rng.normal(size=(300, 2))) for s in (0, 10, 20, 30)]
    write_run(tmp_path / "run", frames, lo, hi)
    rec = fields_workflow(tmp_path / "run", tmp_path / "out", grid=16, times=[0.0, 1.9, 2.6])
    out = tmp_path / "out"
    assert rec["times_used"] == pytest.approx([0.0, 2.0, 3.0])  # nearest frames (time = step * dt)
    for name in ("fields.npz", "fields.json", "fig6.png", "fields_t0.png", "fields_t2.png", "fields_t3.png"):
        assert (out / name).is_file(), name
    z = np.load(out / "fields.npz")
    assert z["rho"].shape == z["temperature"].shape == (3, 16, 16) and z["times"].tolist() == pytest.approx(
        [0.0, 2.0, 3.0])
    # Same as grid_fields on the float64 frame, up to MDAnalysis' float32 positions and velocities.
    fr = list(iter_frames(tmp_path / "run" / "traj.dump"))[2]
    ref = grid_fields(fr.x[:, :2], fr.v[:, :2], 1.0, lo, hi, 16, 3.0)
    assert np.allclose(z["rho"][1], ref["rho"], rtol=0, atol=1e-5)
    assert np.allclose(z["temperature"][1], ref["temperature"], rtol=0, atol=1e-5, equal_nan=True)
    assert np.allclose(z["xg"], ref["xg"]) and np.allclose(z["yg"], ref["yg"])
    js = json.loads((out / "fields.json").read_text())
    pf = js["per_frame"][0]
    assert pf["mean_density_grid"] == pytest.approx(300 / 400, rel=0.05)  # N / area, up to grid quadrature
    assert pf["ke_per_particle_grid"] == pytest.approx(pf["ke_per_particle"], rel=0.05)
    with pytest.raises(InputError, match="already holds"):
        fields_workflow(tmp_path / "run", tmp_path / "out", grid=16)
    rec = fields_workflow(tmp_path / "run", tmp_path / "out2", grid=8)
    assert rec["frames"] == [0, 1, 2, 3]  # default: 5 evenly spread, only 4 frames exist
