"""Entropy estimators of the free expansion (Hoover 2007, section III, Fig. 7), the streaming series and workflow."""

import json
import math

import numpy as np
import pytest
from scipy.special import digamma, polygamma

from twoview.analysis.entropy import (cell_entropy, cells_per_side, entropy_series, frame_entropies,
                                      particle_entropy, total_ke_entropy)
from twoview.errors import InputError, ReadError
from twoview.physics.kernels import lucy_weight
from twoview.trajio import iter_frames, write_frame
from twoview.workflows.analysis import entropy_workflow

H = 3.0
T0 = 0.7


def square_lattice(a, m):
    i, j = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
    return np.column_stack([(i.ravel() + 0.5) * a, (j.ravel() + 0.5) * a])


def lattice_neff(a, h=H):
    """(sum w)^2 / sum w^2 over a square lattice of spacing a around one of its sites (self included)."""
    k = np.arange(-int(h / a) - 1, int(h / a) + 2) * a
    w = lucy_weight(np.hypot(*np.meshgrid(k, k)), h)
    return w.sum() ** 2 / np.sum(w * w)


@pytest.fixture(scope="module")
def uniform_state():
    """Lattice at rho = 4 (a = 0.5) in a 48 x 48 box, Maxwellian velocities at T0, zero mean; N = 9216."""
    x = square_lattice(0.5, 96)
    v = np.random.default_rng(0).normal(size=x.shape) * math.sqrt(T0)
    v -= v.mean(0)
    return x, v, 48.0


def test_cell_entropy_rises_by_ln4_exactly_at_fixed_binning(uniform_state):
    # Same particles and velocities spread over 4x the area with the same 16 x 16 cells: every cell keeps its
    # particles, so T_c is unchanged and rho_c drops fourfold: Delta S = ln 4 to rounding.
    x, v, L = uniform_state
    s1 = cell_entropy(x, v, 1.0, [0, 0], [L, L], H, cells=16)
    s2 = cell_entropy(2 * x, v, 1.0, [0, 0], [2 * L, 2 * L], H, cells=16)
    assert s2 - s1 == pytest.approx(math.log(4), abs=1e-12)


def test_cell_entropy_with_cells_h_wide(uniform_state):
    # Default cells about h wide: 36 particles per cell before, 9 after.  For a Maxwellian in 2D,
    # T_c = T chi2_{2(n-1)} / (2n), so E ln T_c = ln T + psi(n - 1) - ln n, Var = psi'(n - 1) per cell.
    # Expected Delta S = ln 4 + [psi(8) - ln 9] - [psi(35) - ln 36] = 1.2472 (not ln 4 = 1.3863).
    x, v, L = uniform_state
    assert cells_per_side([0, 0], [L, L], H) == (16, 16)
    s1 = cell_entropy(x, v, 1.0, [0, 0], [L, L], H)
    s2 = cell_entropy(2 * x, v, 1.0, [0, 0], [2 * L, 2 * L], H)
    e1 = math.log(T0 / 4) + digamma(35) - math.log(36)
    e2 = math.log(T0 / 1) + digamma(8) - math.log(9)
    n = len(x)
    sig1 = math.sqrt(256 * 36**2 * polygamma(1, 35)) / n  # 0.011
    sig2 = math.sqrt(1024 * 9**2 * polygamma(1, 8)) / n  # 0.011
    assert s1 == pytest.approx(e1, abs=3 * sig1)
    assert s2 == pytest.approx(e2, abs=3 * sig2)
    assert s2 - s1 == pytest.approx(e2 - e1, abs=3 * math.hypot(sig1, sig2))
    assert abs((s2 - s1) - math.log(4)) > 0.09  # the finite-cell bias is visible


def test_particle_entropy_rises_by_ln4_less_finite_size_bias(uniform_state):
    # rho_i = 4 -> 1 exactly up to lattice aliasing (9e-5, 3e-3: test_fields).  T_i is a weighted variance
    # over N_eff = (sum w)^2 / sum w^2 = 43.2 -> 10.8 neighbours; treating it as an unweighted one with
    # n = N_eff gives E ln T_i = ln T + psi(N_eff - 1) - ln N_eff, so Delta S = ln 4 - 0.114 = 1.2722.
    # Noise: ~1/sqrt(N) = 0.01 on each value (shared velocities: it mostly cancels in the difference;
    # seeds 0-3 gave |Delta S - 1.2722| <= 0.0016).
    x, v, L = uniform_state
    n1, n2 = lattice_neff(0.5), lattice_neff(1.0)
    assert n1 == pytest.approx(43.18, abs=0.01) and n2 == pytest.approx(10.77, abs=0.01)
    s1 = particle_entropy(x, v, 1.0, [0, 0], [L, L], H)
    s2 = particle_entropy(2 * x, v, 1.0, [0, 0], [2 * L, 2 * L], H)
    e1 = math.log(T0 / 4) + digamma(n1 - 1) - math.log(n1)
    e2 = math.log(T0 / 1) + digamma(n2 - 1) - math.log(n2)
    tol = 1 / math.sqrt(len(x))
    assert s1 == pytest.approx(e1, abs=tol) and s2 == pytest.approx(e2, abs=tol)
    assert s2 - s1 == pytest.approx(e2 - e1, abs=tol)
    assert s2 - s1 == pytest.approx(math.log(4), abs=0.13)


def test_mean_flow_raises_only_the_total_ke_variant(uniform_state):
    # The fluctuation is Galilean invariant; the total-KE variant counts |v0|^2/2 as heat:
    # S_total - S ~ ln((T + |v0|^2/2) / T) = ln(1 + 1.25 / 0.7) = 1.025, plus the finite-N_eff terms:
    # E ln T_i = ln T + psi(N_eff - 1) - ln N_eff (+0.035 here), while <m v^2>/2 is unbiased with relative
    # variance (T^2 + |v0|^2 T) / (N_eff T_total^2), i.e. E ln T_total ~ ln T_total - 0.0068: expected 1.053.
    x, v, L = uniform_state
    neff = lattice_neff(0.5)
    v0 = np.array([1.5, -0.5])
    s = particle_entropy(x, v, 1.0, [0, 0], [L, L], H)
    s_flow = particle_entropy(x, v + v0, 1.0, [0, 0], [L, L], H)
    tot = total_ke_entropy(x, v + v0, 1.0, [0, 0], [L, L], H)
    tot_still = total_ke_entropy(x, v, 1.0, [0, 0], [L, L], H)
    assert s_flow == pytest.approx(s, abs=1e-10)
    assert tot > s_flow and tot_still > s
    t_total = T0 + 0.5 * v0 @ v0
    expect = (math.log(t_total) - 0.5 * (T0**2 + v0 @ v0 * T0) / (neff * t_total**2)
              - math.log(T0) - digamma(neff - 1) + math.log(neff))
    assert expect == pytest.approx(1.053, abs=1e-3)
    assert tot - s_flow == pytest.approx(expect, abs=0.015)  # noise ~ 1/sqrt(N) = 0.01 (measured 1.0583)
    both = frame_entropies(x, v + v0, 1.0, [0, 0], [L, L], H)
    assert both["particle"] == pytest.approx(s_flow, abs=1e-14)
    assert both["total_ke"] == pytest.approx(tot, abs=1e-14)


def write_run(run, frames, lo, hi, dt=0.05):
    """Minimal run directory (no scene.toml): traj.dump, thermo.csv, summary.json."""
    run.mkdir()
    n = len(frames[0][1])
    ids = np.arange(1, n + 1)
    with open(run / "traj.dump", "w") as fh:
        for step, x, v in frames:
            write_frame(fh, step, lo, hi, (True, True, True), ids, np.ones(n, int), x, v)
    rows = "".join(f"{s},{s * dt!r},{n * 1.0},{n * 1.0},{n * 2.0}\n" for s, _, _ in frames)
    (run / "thermo.csv").write_text("step,time,ke,pe,etotal\n" + rows)
    (run / "summary.json").write_text(json.dumps({"dt": dt, "n_particles": n, "scene": "synthetic",
                                                  "engine": "test"}))


@pytest.fixture(scope="module")
def expanding_run(tmp_path_factory):
    """Five frames of a gas spreading from one quarter of a 24 x 24 box (lo = -12) to all of it."""
    rng = np.random.default_rng(3)
    n, L, lo = 576, 24.0, -12.0
    base = rng.uniform(0, L / 2, (n, 2))
    frames = []
    for k, s in enumerate([1.0, 1.25, 1.5, 1.75, 2.0]):
        frames.append((10 * k, lo + s * base, rng.normal(size=(n, 2)) * 0.6 + 0.3 * k))
    run = tmp_path_factory.mktemp("exp") / "run"
    write_run(run, frames, [lo, lo, -0.5], [lo + L, lo + L, 0.5])
    return run, frames, lo, L


def test_entropy_series_streams_mdanalysis_frames(expanding_run):
    run, frames, lo, L = expanding_run
    s = entropy_series(run, H)
    assert s["time"] == pytest.approx([0.0, 0.5, 1.0, 1.5, 2.0])  # step * dt
    for k, fr in enumerate(iter_frames(run / "traj.dump")):
        ref = frame_entropies(fr.x[:, :2], fr.v[:, :2], 1.0, [lo, lo], [lo + L, lo + L], H)
        for key in ("particle", "cell", "total_ke"):
            assert s[key][k] == pytest.approx(ref[key], abs=1e-5)  # float32 positions/velocities
    assert s["particle"][-1] - s["particle"][0] > 1.0  # fourfold area: entropy rises (ln 4 less bias)
    two = entropy_series(run, H, every=2, masses=np.ones(len(frames[0][1])))
    assert two["time"] == pytest.approx([0.0, 1.0, 2.0])
    assert two["cell"] == pytest.approx(s["cell"][::2])
    # Masses enter T linearly (T = m * fluctuation) and rho linearly: S(m = 2) = S(1) + ln 2 - ln 2 = S(1).
    heavy = entropy_series(run, H, every=4, masses=2.0)
    assert heavy["particle"] == pytest.approx(s["particle"][::4], abs=1e-12)


def test_masses_come_from_the_summary_and_a_bad_record_is_an_error(expanding_run, tmp_path):
    # A run directory records masses per type in summary.json (masses_by_type); analysis reads them there.
    run, frames, lo, L = expanding_run
    import shutil

    heavy = tmp_path / "heavy"
    shutil.copytree(run, heavy)
    summary = json.loads((heavy / "summary.json").read_text())
    (heavy / "summary.json").write_text(json.dumps({**summary, "masses_by_type": {"1": 2.0}}))
    assert entropy_series(heavy, H, every=4)["particle"] == pytest.approx(
        entropy_series(run, H, every=4, masses=2.0)["particle"], abs=1e-14)
    (heavy / "summary.json").write_text(json.dumps({**summary, "masses_by_type": {"7": 2.0}}))
    with pytest.raises(ReadError, match="masses_by_type"):
        entropy_series(heavy, H)
    with pytest.raises(InputError, match="masses"):
        entropy_series(run, H, masses=np.ones(5))
    with pytest.raises(InputError, match="half the box"):
        entropy_series(run, 13.0)


def test_entropy_workflow_writes_files_and_refuses_existing(expanding_run, tmp_path):
    run = expanding_run[0]
    rec = entropy_workflow(run, tmp_path / "ent", h=H, every=2)
    data = json.loads((tmp_path / "ent" / "entropy.json").read_text())
    assert (tmp_path / "ent" / "entropy.png").is_file()
    assert data["time"] == pytest.approx([0.0, 1.0, 2.0])
    assert data["ideal_gas_reference"]["delta_s"] == pytest.approx(math.log(4))
    # The reported increase is S(last frame) - S(first frame), here computed directly on the float64 frames
    # (every=2 reads frames 0, 2, 4; the workflow reads float32 positions through MDAnalysis: 1e-5).
    run_, frames, lo, L = expanding_run
    first, last = (frame_entropies(x, v, 1.0, [lo, lo], [lo + L, lo + L], H) for _, x, v in (frames[0], frames[4]))
    for key in ("particle", "cell", "total_ke"):
        assert data["delta"][key][0] == 0.0
        assert data["final_delta"][key] == pytest.approx(last[key] - first[key], abs=1e-5)
    assert rec["final_delta"] == data["final_delta"]
    with pytest.raises(InputError, match="already holds"):
        entropy_workflow(run, tmp_path / "ent")


def test_lone_particle_is_left_out_of_the_particle_estimators():
    # A particle farther than h from all others has T_i = 0 (its only sample is itself): ln 0 would make
    # the mean -inf, so it is left out (as cells with < 2 particles are); the others are unaffected.
    x = square_lattice(0.5, 24)  # a 12 x 12 patch at density 4
    v = np.random.default_rng(9).normal(size=x.shape)
    lone_x, lone_v = np.vstack([x, [[30.0, 30.0]]]), np.vstack([v, [[1.0, 2.0]]])
    a = frame_entropies(x, v, 1.0, [0, 0], [40, 40], H)
    b = frame_entropies(lone_x, lone_v, 1.0, [0, 0], [40, 40], H)
    assert b["isolated"] == 1 and a["isolated"] == 0
    assert b["particle"] == pytest.approx(a["particle"], abs=1e-14)
    assert b["total_ke"] == pytest.approx(a["total_ke"], abs=1e-14)
    assert np.isfinite(b["cell"])


def test_lucy_square_integral_by_quadrature():
    from scipy.integrate import quad

    from twoview.analysis.entropy import lucy_square_integral
    from twoview.physics.kernels import lucy_weight
    for h in (1.0, 3.0):
        num = quad(lambda r: 2 * np.pi * r * lucy_weight(np.array([r]), h, 2)[0] ** 2, 0, h, epsabs=1e-14)[0]
        assert lucy_square_integral(h) == pytest.approx(num, rel=1e-10)


def test_expected_entropy_increase_parts():
    from twoview.analysis.entropy import expected_entropy_increase
    # isothermal fourfold expansion: the ideal gas's ln 4, and nothing from heating
    e = expected_entropy_increase(1.0, 1.0, 4.0, 1.0, 3.0)
    assert e["ideal"] == pytest.approx(np.log(4.0), rel=1e-15) and e["heating"] == 0.0
    # w(0) = 5/(9 pi) at h = 3: the estimator sees ln((4 + w0)/(1 + w0)) instead of ln 4
    w0 = 5 / (9 * np.pi)
    assert e["self_term"] == pytest.approx(np.log((4 + w0) / (1 + w0)) - np.log(4.0), rel=1e-12)
    # -1.5 int w^2 (1 - 1/4), int w^2 = 55/(189 pi) at h = 3
    assert e["sampling"] == pytest.approx(-1.5 * 55 / (189 * np.pi) * 0.75, rel=1e-12)
    hot = expected_entropy_increase(0.5, 2.0, 4.0, 1.0, 3.0)
    assert hot["heating"] == pytest.approx(np.log(4.0)) and hot["total"] == pytest.approx(e["total"] + np.log(4.0))
