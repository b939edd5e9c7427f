"""The sound speed of smooth particles on a lattice: the lattice-sum dispersion against the reference engine."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import curve_fit

from twoview.physics.kernels import lucy_weight
from twoview.physics.sph_dispersion import dispersion, lattice_sums, sound_speed_factor
from twoview.scene.model import Box, Particles, SmoothParticles
from twoview.scenes import load_scene
from twoview.trajio import iter_frames
from twoview.workflows.run import run_scene


def test_lattice_sums_by_hand_at_four_points_per_kernel_range():
    # h = 1, D = 1/4: points x = 1/4, 1/2, 3/4 inside the kernel.  Lucy 1D: w = 5/4 (1 + 3x)(1 - x)^3,
    # w' = -15 x (1 - x)^2, w'' = -15 (1 - x)(1 - 3x).  sum w over the lattice = 5/4 + 2 (135/256 + 5/32 + 13/256)
    # (times D = 1/4 gives m/rho); the sums below are written out term by term.
    w = [5 / 4 * (1 + 3 * x) * (1 - x) ** 3 for x in (0.25, 0.5, 0.75)]
    w1 = [-15 * x * (1 - x) ** 2 for x in (0.25, 0.5, 0.75)]
    w2 = [-15 * (1 - x) * (1 - 3 * x) for x in (0.25, 0.5, 0.75)]
    volume = 1.0 / (1.25 + 2 * sum(w))
    s1 = 2 * volume * sum(x * d for x, d in zip((0.25, 0.5, 0.75), w1))
    s2 = volume * sum(x * x * d for x, d in zip((0.25, 0.5, 0.75), w2))
    assert lattice_sums(4.0) == pytest.approx((s1, s2), rel=1e-14)
    assert s2 == pytest.approx(0.8488, abs=5e-4)  # far from its continuum value 1
    # long-wave factor 1 + (2/1.4)(S2 - 1) + (1 - 2/1.4)(S1^2 - 1)
    assert sound_speed_factor(4.0) == pytest.approx(math.sqrt(1 + (2 / 1.4) * (s2 - 1) + (1 - 2 / 1.4) * (s1 * s1 - 1)),
                                                    rel=1e-14)


def test_the_continuum_limit_and_the_swing_at_few_neighbours():
    # S1 -> -1, S2 -> 1 as the lattice fills the kernel (the quadratures converge like (D/h)^2)
    s1, s2 = lattice_sums(64.0)
    assert s1 == pytest.approx(-1.0, abs=1e-5) and s2 == pytest.approx(1.0, abs=1e-3)
    assert abs(sound_speed_factor(32.0) - 1.0) < 3e-3 < abs(sound_speed_factor(8.0) - 1.0)
    assert sound_speed_factor(4.0) < 0.9 < 1.05 < sound_speed_factor(3.4)  # non-monotonic in h/D


@pytest.mark.parametrize("h_over_spacing", [4.0, 3.4])
def test_the_reference_engine_rings_at_the_lattice_frequency_not_the_continuum_one(tmp_path, h_over_spacing):
    # a standing sound wave of wavelength 64 spacings on a periodic 1D lattice of smooth particles at rest
    # (amplitude 1e-4: linear), inviscid, fix sph's scheme at dt = 0.05 (its frequency error (omega dt)^2/24 ~ 1e-6)
    n, h = 64, h_over_spacing
    k = 2 * math.pi / n
    x = (np.arange(n) + 0.5)[:, None]
    base = load_scene("shock-tube", [], {"dt": 0.05, "steps": 1300})
    sph = SmoothParticles(kernel="lucy", h=h, eos="ideal-gas", density="summation", density_kernel="lucy")
    scene = dataclasses.replace(
        base, dimension=1, box=Box(lo=(0.0,), hi=(float(n),), periodic=(True,)), fields=(), interactions=(sph,),
        particles=Particles.create(x, 1e-4 * np.sin(k * x), 1.0, density=1.0, energy=2.0),
        outputs=dataclasses.replace(base.outputs, dump_every=10, thermo_every=100))
    assert run_scene(scene, tmp_path / "wave", "reference", progress=False)["status"] == "ok"
    t, a = [], []
    for f in iter_frames(tmp_path / "wave" / "traj.dump"):
        t.append(f.step * 0.05)
        a.append(2.0 / n * np.sum(f.columns["vx"] * np.sin(k * f.columns["x"])))
    (_, omega), _ = curve_fit(lambda t, amp, w: amp * np.cos(w * t), np.array(t), np.array(a), p0=[1e-4, k])
    rho = 1.0 / h * (1.25 + 2 * float(np.sum(lucy_weight(np.arange(1, 10.0), h, 1)) * h))  # m sum w, m = 1
    pressure = 0.4 * rho * 2.0  # P/rho = 0.8: the pressure term and c^2 enter apart
    assert omega == pytest.approx(dispersion(k, 1.0, h, rho, pressure), rel=2e-4)
    c = math.sqrt(1.4 * pressure / rho)
    assert abs(omega / (c * k) - 1.0) > 0.07  # the continuum's omega = c k is 8-11 % off here


def test_dispersion_scales_with_the_lattice_and_refuses_an_empty_kernel():
    # lengths scaled by D at a fixed sound speed: omega(k; D, h) = omega(k D; 1, h / D) / D
    assert dispersion(0.2, 0.5, 2.0, 1.0, 0.8) == pytest.approx(dispersion(0.1, 1.0, 4.0, 1.0, 0.8) / 0.5, rel=1e-13)
    # long waves: omega / k -> c times the long-wave factor
    c = math.sqrt(1.4 * 0.8)
    assert dispersion(1e-4, 1.0, 4.0, 1.0, 0.8) / 1e-4 == pytest.approx(c * sound_speed_factor(4.0), rel=1e-6)
    assert lattice_sums(0.5) == (0.0, 0.0)  # no neighbour inside the kernel: both sums empty
    with pytest.raises(ValueError, match="h / spacing must be positive"):
        lattice_sums(0.0)
