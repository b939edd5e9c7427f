"""The scene builders' ``observables(scene, final, thermo)``: the numbers a run records in summary.json.

No engine is run: each scene is built with load_scene (small n), and ``final`` (the last frame: x, v (N, 3) and
columns) and ``thermo`` (the thermo.csv columns) are made by hand.  Masses are not 1 and initial momenta not zero
wherever the observable weighs velocities by mass, so that a mass weighting applied the wrong way, or an initial
momentum left out or added, changes the number.  Expected values are derived in the tests.
"""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from twoview.scenes import load_scene
from twoview.scenes.chain import BUILDER as CHAIN
from twoview.scenes.collision import BUILDER as COLLISION
from twoview.scenes.free_expansion import BUILDER as FREE_EXPANSION
from twoview.scenes.spam_free_expansion import BUILDER as SPAM
from twoview.scenes.sph_gas import BUILDER as SPH_GAS


def frame(x, v, **columns):
    """A final frame: positions and velocities (N, 3), and extra per-particle columns."""
    return SimpleNamespace(x=np.asarray(x, float), v=np.asarray(v, float), columns=columns)


def thermo(step, ke, pe, etotal=None, dt=1.0):
    ke, pe = np.asarray(ke, float), np.asarray(pe, float)
    return {"step": np.asarray(step, np.int64), "time": np.asarray(step, float) * dt, "ke": ke, "pe": pe,
            "etotal": ke + pe if etotal is None else np.asarray(etotal, float)}


def rk4_energy_factor(z: float) -> float:
    """|R(i z)|^2 of classic RK4, R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24:
    (1 - z^2/2 + z^4/24)^2 + (z - z^3/6)^2 = 1 - z^6/72 + z^8/576."""
    return 1.0 - z**6 / 72.0 + z**8 / 576.0


# --- chain -------------------------------------------------------------------------------------------------------

# n = 4, k = 3, m = 2: w_q = 2 sqrt(k/m) |sin(pi q/4)|, so w_1 = 2 sqrt(1.5) sin(pi/4) = sqrt(3), w_2 = sqrt(6)
CHAIN_SETS = ["n=4", "spacing=2", "spring=3", "mass=2", "amplitude=0.1"]


def laplacian_forces(u: np.ndarray, k: float) -> np.ndarray:
    """Forces on a periodic chain of linear springs from displacements u: f_i = k (u_{i+1} - 2 u_i + u_{i-1})."""
    return k * (np.roll(u, -1) - 2.0 * u + np.roll(u, 1))


def test_chain_verlet_prediction_is_the_shadow_energy_change():
    scene = load_scene("chain", sets=[*CHAIN_SETS, "mode=1"], overrides={"integrator": "verlet", "dt": 0.125,
                                                                          "steps": 8})
    n, a, k, m, dt = 4, 2.0, 3.0, 2.0, 0.125
    sites = (np.arange(n) + 0.5) * a
    # mode 1 from rest: u_i = A cos(2 pi i/4) / max = 0.1 (1, 0, -1, 0)
    u0 = scene.particles.positions[:, 0] - sites
    assert u0 == pytest.approx([0.1, 0.0, -0.1, 0.0], abs=1e-15)  # the scene starts where the mode says
    # a hand-made final state u = (0, 0.05, 0, -0.05), particle 0 written one box length L = n a = 8 further on
    # (an unfolded coordinate): the forces are the same by minimum image over L
    u1 = np.array([0.0, 0.05, 0.0, -0.05])
    x1 = sites + u1
    x1[0] += n * a
    f0, f1 = laplacian_forces(u0, k), laplacian_forces(u1, k)
    # sum f0^2 = (2kA)^2 * 2 = 0.72 and sum f1^2 = (0.1 k)^2 * 2 = 0.18
    assert np.sum(f0**2) == pytest.approx(0.72) and np.sum(f1**2) == pytest.approx(0.18)
    # from rest: K0 = 0, Phi0 = k/2 sum (u_{i+1} - u_i)^2 = (3/2) 4 (0.01) = 0.06 = E0; the run ends at E = 0.0605
    th = thermo([0, 8], [0.0, 0.04], [0.06, 0.0205], dt=dt)
    obs = CHAIN.observables(scene, frame(np.column_stack([x1, np.zeros((n, 2))]), np.zeros((n, 3))), th)
    # the shadow energy S = K + Phi - dt^2/8 sum f^2/m is conserved, so E_end - E0 = dt^2/8 (sum f1^2 - sum f0^2)/m:
    # predicted (E_end - E0)/E0 = (1/512) (0.18 - 0.72)/2 / 0.06 = -4.5/512
    predicted = -4.5 / 512
    measured = (0.0605 - 0.06) / 0.06
    # the four observables of observables_doc, by name
    assert set(obs) == {"omega_min", "omega_max", "predicted_final_rel_error", "final_rel_error_minus_predicted"}
    assert obs["predicted_final_rel_error"] == pytest.approx(predicted, rel=1e-12)  # the shadow-energy prediction
    # measured (E_end - E0)/E0 from the thermo rows, minus the prediction
    assert obs["final_rel_error_minus_predicted"] == pytest.approx(measured - predicted, rel=1e-12)
    # a single mode: lowest and highest excited frequency are both w_1 = sqrt(3)
    assert obs["omega_min"] == pytest.approx(math.sqrt(3.0), rel=1e-15)
    assert obs["omega_max"] == pytest.approx(math.sqrt(3.0), rel=1e-15)


def test_chain_rk4_prediction_weighs_each_mode_by_its_energy():
    dt, steps = 0.125, 16
    scene = load_scene("chain", sets=[*CHAIN_SETS, "mode=all"], overrides={"integrator": "rk4", "dt": dt,
                                                                            "steps": steps})
    # mode "all" for n = 4: u = A (phi_1 + (w_1/w_2) phi_2) / max with phi_1 = cos(pi i/2) (|phi_1|^2 = 2) and
    # phi_2 = cos(pi i) (|phi_2|^2 = 4).  Started from rest, mode q holds (m/2) w_q^2 c_q^2 |phi_q|^2 of the
    # energy: w_1^2 * 1 * 2 = 6 against w_2^2 * (1/2) * 4 = 12, i.e. 1/3 and 2/3.  RK4 multiplies each mode's
    # energy by |R(i w_q dt)|^2 per step; the run's last thermo row (step 16) gives the number of steps.
    w1, w2 = math.sqrt(3.0), math.sqrt(6.0)
    predicted = (rk4_energy_factor(w1 * dt) ** steps - 1) / 3 + 2 * (rk4_energy_factor(w2 * dt) ** steps - 1) / 3
    th = thermo([0, 8, 16], [0.0, 0.5, 0.25], [1.0, 0.5, 0.75], etotal=[1.0, 1.0, 0.999])
    obs = CHAIN.observables(scene, frame(np.zeros((4, 3)), np.zeros((4, 3))), th)
    assert obs["predicted_final_rel_error"] == pytest.approx(predicted, rel=1e-9)  # the energy-weighted sum above
    assert predicted < 0  # RK4 loses energy
    # measured (E_end - E0)/E0 = -0.001
    assert obs["final_rel_error_minus_predicted"] == pytest.approx(-0.001 - predicted, rel=1e-9)
    # modes 1 and 2 are excited: w_1 = sqrt(3) the lowest, w_2 = sqrt(6) the highest
    assert obs["omega_min"] == pytest.approx(w1, rel=1e-15) and obs["omega_max"] == pytest.approx(w2, rel=1e-15)


# --- collision ---------------------------------------------------------------------------------------------------

def test_collision_single_particle_momentum_change():
    scene = load_scene("collision", sets=["n=1", "speed=1.5"])
    # n = 1 moves at speed 1.5 along x: P_0 = (1.5, 0) (unit mass).  At the end it moves at (1, 0.5); the z
    # column of the dump (9) is not part of the 2D momentum.
    obs = COLLISION.observables(scene, frame([[3.0, 10.0, 0.0]], [[1.0, 0.5, 9.0]]), thermo([0], [1.0], [0.0]))
    # |P_end - P_0| = |(-0.5, 0.5)| (P_0 summed per component: a total over both components, 1.5, subtracted
    # from each would give |(-0.5, -1)|); one particle has no separation or relative speed
    assert obs == {"momentum_change": pytest.approx(math.sqrt(0.5), rel=1e-15)}


def test_collision_pair_separation_by_minimum_image_and_relative_speed():
    scene = load_scene("collision", sets=["n=2", "speed=1", "box=20", "separation=8"])
    # P_0 = (0.5, 0) + (-0.5, 0) = 0.  At the end the pair sits across the periodic boundary: 19.5 and 0.5 are 1
    # apart by minimum image in a box of 20 (19 apart directly)
    final = frame([[19.5, 10.0, 0.0], [0.5, 10.0, 0.0]], [[-0.5, 0.25, 0.0], [0.75, -0.25, 0.0]])
    obs = COLLISION.observables(scene, final, thermo([0], [1.0], [0.0]))
    assert set(obs) == {"momentum_change", "final_separation", "final_relative_speed"}  # a pair has all three
    assert obs["final_separation"] == pytest.approx(1.0, abs=1e-12)  # by minimum image, as derived above
    # |v_1 - v_2| = |(-1.25, 0.5)|, |P_end| = |(0.25, 0)|
    assert obs["final_relative_speed"] == pytest.approx(math.sqrt(1.5625 + 0.25), rel=1e-15)
    assert obs["momentum_change"] == 0.25  # |(-0.5 + 0.75, 0.25 - 0.25) - 0|


# --- free expansion ----------------------------------------------------------------------------------------------

def test_free_expansion_partition_and_sound_traversal_time():
    scene = load_scene("free-expansion", sets=["n=64", "h=1.5", "rho0=4", "energy_per_particle=2"])
    n = 64
    # per-particle series at t = 0..4; the plateau is the last quarter, t >= 3: rows 3 and 4
    ke = np.array([0.5, 1.0, 1.5, 1.25, 1.75])
    pe = np.array([1.5, 1.0, 0.5, 0.75, 0.25])
    obs = FREE_EXPANSION.observables(scene, None, thermo(range(5), ke * n, pe * n))
    # box side L = 2 m a with m = sqrt(64) = 8, a = 1/sqrt(rho0) = 1/2: L = 8; sound speed c^2 = rho + 2T at
    # rho = rho0/4 = 1 and T = E/N - rho/2 = 1.5: c = 2; traversal time L/c = 4
    assert obs == {"compensating_ke_per_particle": 0.5,   # K/N at t = 0
                   "initial_pe_per_particle": 1.5,        # Phi/N at t = 0
                   "ke_per_particle_plateau": 1.5,        # mean of 1.25, 1.75
                   "pe_per_particle_plateau": 0.5,        # mean of 0.75, 0.25
                   "ke_per_particle_plateau_std": 0.25,   # population std of 1.25, 1.75
                   "sound_traversal_time": 4.0}


# --- SPAM free expansion and the SPH gas: mass-weighted momenta --------------------------------------------------

def moving_start(scene, masses=None):
    """The scene with particle 1 moving at (1, 0.5) and the others at rest (a non-zero initial momentum), and
    optionally other masses."""
    p = scene.particles
    v0 = np.zeros_like(p.velocities)
    v0[0] = (1.0, 0.5)
    changes = {"velocities": v0} if masses is None else {"velocities": v0, "masses": np.full(p.n, masses)}
    return dataclasses.replace(scene, particles=dataclasses.replace(p, **changes))


def final_velocities(n):
    """At the end particle 2 moves at (0.25, -0.25) (and 7 along z, which a 2D scene ignores), the others rest."""
    v = np.zeros((n, 3))
    v[1] = (0.25, -0.25, 7.0)
    return v


def test_spam_momentum_change_is_mass_weighted():
    # SPAM particles have mass 1; scaled to mass 2 here so that the mass weighting shows
    scene = moving_start(load_scene("spam-free-expansion", sets=["n=64", "h=1.5", "start=md"]), masses=2.0)
    n = scene.particles.n
    obs = SPAM.observables(scene, frame(scene.particles.positions, final_velocities(n)), thermo([0], [1.0], [0.0]))
    # P_0 = 2 (1, 0.5) = (2, 1), P_end = 2 (0.25, -0.25) = (0.5, -0.5): |P_end - P_0| = |(-1.5, -1.5)|
    assert set(obs) == {"interpenetration_final", "momentum_change"}  # the two of observables_doc
    assert obs["momentum_change"] == pytest.approx(1.5 * math.sqrt(2.0), rel=1e-15)


def test_spam_interpenetration_from_pure_and_fully_mixed_final_frames():
    scene = load_scene("spam-free-expansion", sets=["n=64", "h=1.5"])
    p = scene.particles
    two = p.types == 2
    f = float(np.mean(two))  # the share of label 2 (quadrants 1 and 3 of the filled square: half)
    assert f == 0.5  # 4 x 4 of the 8 x 8 lattice points in each of the two quadrants
    v = np.zeros((p.n, 3))
    # labels 2 gathered at (1, 1) and labels 1 at (6, 6), cells h wide apart: every occupied cell holds one label,
    # the mixing entropy is 0
    x = np.where(two[:, None], [1.0, 1.0, 0.0], [6.0, 6.0, 0.0])
    assert SPAM.observables(scene, frame(x, v), thermo([0], [1.0], [0.0]))["interpenetration_final"] == 0.0
    # every particle at one point: one cell with label share f, entropy -(f ln f + (1-f) ln(1-f)) / ln 2 = 1
    x = np.tile([4.0, 4.0, 0.0], (p.n, 1))
    assert SPAM.observables(scene, frame(x, v), thermo([0], [1.0], [0.0]))["interpenetration_final"] == \
        pytest.approx(1.0, rel=1e-15)


def test_sph_gas_momentum_change_and_internal_energy_fraction():
    # the SPH gas's particle mass is rho0 (spacing 1): 2 here
    scene = moving_start(load_scene("sph-gas", sets=["n=64", "rho0=2"]))
    assert np.all(scene.particles.masses == 2.0)  # not 1, so that the mass weighting shows
    n = scene.particles.n
    # four thermo rows; the last has internal energy (the pe column of a smooth-particle run) 6 of E = 8
    th = thermo([0, 1, 2, 3], [7.0, 4.0, 9.0, 2.0], [1.0, 2.0, 3.0, 6.0], etotal=[8.0, 6.0, 12.0, 8.0])
    obs = SPH_GAS.observables(scene, frame(scene.particles.positions, final_velocities(n)), th)
    # P_0 = 2 (1, 0.5) = (2, 1), P_end = (0.5, -0.5): |(-1.5, -1.5)|; the fraction is 6/8 of the last row
    assert obs == {"momentum_change": pytest.approx(1.5 * math.sqrt(2.0), rel=1e-15),
                   "internal_energy_fraction_final": 0.75}
