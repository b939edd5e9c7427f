"""Physics checks of the NumPy TLSPH solid (twoview.engines.reference.tlsph) and its agreement with LAMMPS.

Each expected value comes from theory (the source is named next to it), not from a previous run, except in the
last test, which runs LAMMPS's own pair style smd/tlsph on the same deck and asks for agreement to roundoff.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

from twoview.engines.reference.tlsph import (
    Contact,
    Material,
    SolidStateError,
    TlsphSystem,
    spiky_kernel_2d,
    stress_update,
)

MAT = Material(density=1.0, youngs=25.0, poisson=0.3, q1=0.06, q2=0.0, hourglass=10.0, heat_capacity=1.0,
               yield_stress=0.5, hardening=0.0)


def lattice(nx, ny, dx=1.0):
    xs = dx * (np.arange(nx) + 0.5) - 0.5 * nx * dx
    ys = -dx * (np.arange(ny) + 0.5)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    return np.c_[gx.ravel(), gy.ravel()]


def plate_and_ball(nx=20, ny=4, dx=1.0, ball_r=3.0, v0=2.0, dt=0.005, material=MAT, overlap=0.1, stiffness=500.0):
    """A free plate (kernel radius 1.005 dx, so h = 2.01 dx) and a ball already inside the contact range."""
    plate = lattice(nx, ny, dx)
    rc = ball_r + 0.5 * dx
    ball = np.array([[0.3 * dx, -0.5 * dx + rc - overlap * dx]])
    x = np.r_[plate, ball]
    n = len(x)
    v = np.zeros((n, 2))
    v[-1, 1] = -v0
    m = np.r_[np.full(n - 1, dx * dx), np.pi * ball_r ** 2]
    rad = np.r_[np.full(n - 1, 1.005 * dx), ball_r]
    solid = np.r_[np.ones(n - 1, bool), False]
    return TlsphSystem(x, v, m, m.copy(), rad, solid, material, dt, Contact(stiffness, rc))


def plate_only(nx=12, ny=6, dx=1.0, material=MAT, dt=0.005):
    x = lattice(nx, ny, dx)
    n = len(x)
    return TlsphSystem(x, np.zeros((n, 2)), np.full(n, dx * dx), np.full(n, dx * dx), np.full(n, 1.005 * dx),
                       np.ones(n, bool), material, dt)


# ---------------------------------------------------------------------------------------------- kinematics

def test_affine_motion_gives_exact_deformation_gradient_also_at_free_edges():
    """x = F0 X + c and v = L0 X must give F = F0 and Fdot = L0 at every particle: the shape-matrix correction
    B^+ makes the SPH gradient exact for linear fields (Bonet & Lok 1999, the 'corrected gradient'), including at
    edges and corners where the kernel support is cut off."""
    s = plate_only()
    s.setup()
    f0 = np.array([[1.07, 0.12], [-0.05, 0.93]])  # stretch, shear and a rotation; det > 0
    l0 = np.array([[0.3, -0.2], [0.1, 0.05]])
    X = s.x0
    s.x = X @ f0.T + np.array([2.0, -1.0])
    s.vest = X @ l0.T
    F, Fdot = s.deformation_gradient()
    assert np.max(np.abs(F[:, :2, :2] - f0)) < 1e-13
    assert np.all(F[:, 2, 2] == 1.0) and np.all(F[:, 2, :2] == 0.0) and np.all(F[:, :2, 2] == 0.0)
    assert np.max(np.abs(Fdot[:, :2, :2] - l0)) < 1e-13
    # the correction does real work: the uncorrected shape matrix at a corner is far from the identity
    b = np.zeros((s.n, 2, 2))
    np.add.at(b, s.pi, -(s.volj[:, None, None] * s.g[:, :, None] * s.dx0[:, None, :]))
    corner = 0
    assert np.max(np.abs(b[corner] - np.eye(2))) > 0.3


# ---------------------------------------------------------------------------------------------- kernel

def test_spiky_kernel_normalisation_and_derivative():
    h = 2.01
    # exact integral over the disc: 2 pi int_0^h r w dr = 1; LAMMPS writes pi/10 as 0.3141592654, a relative
    # change of 1.3e-10
    total, _ = quad(lambda r: 2.0 * np.pi * r * float(spiky_kernel_2d(h, r)[0]), 0.0, h, epsabs=1e-13,
                    epsrel=1e-13, limit=200)
    assert abs(total - 1.0) < 1e-9

    # a lattice sum sum_j V_j w(|x_j|) is the midpoint rule for that integral; the kink of w at r = 0 makes its
    # error third order in the spacing (measured: 2.7e-4 at h/20, 3.4e-5 at h/40)
    def lattice_sum(k):
        dx = h / k
        m = np.arange(-k, k + 1) * dx
        gx, gy = np.meshgrid(m, m, indexing="ij")
        r = np.hypot(gx, gy).ravel()
        r = r[r < h]
        return float(np.sum(dx * dx * spiky_kernel_2d(h, r)[0]))

    e20, e40 = abs(lattice_sum(20) - 1.0), abs(lattice_sum(40) - 1.0)
    assert e40 < 5e-5
    assert e40 < 0.2 * e20  # ~1/8 for a third-order error

    # w' = dw/dr by central differences (truncation error ~ eps^2 w''' / 6, roundoff ~ 1e-16 / eps)
    r = np.linspace(0.05, h - 0.05, 25)
    eps = 1e-5
    fd = (spiky_kernel_2d(h, r + eps)[0] - spiky_kernel_2d(h, r - eps)[0]) / (2 * eps)
    wfd = spiky_kernel_2d(h, r)[1]
    assert np.max(np.abs(fd - wfd) / np.max(np.abs(wfd))) < 1e-8
    # and w vanishes with w' at the edge of the support
    w_edge, wfd_edge = spiky_kernel_2d(h, h)
    assert w_edge == 0.0 and wfd_edge == 0.0


def test_partner_kernel_values_are_single_precision():
    """fix SMD_TLSPH_NEIGHBORS stores w and w' of every partner pair as C floats."""
    s = plate_only(6, 4)
    s.setup()
    assert np.all(s.wf == s.wf.astype(np.float32)) and np.all(s.wfd == s.wfd.astype(np.float32))
    r = np.sqrt(s.r0sq)
    wf, wfd = spiky_kernel_2d(s.h, r)
    assert np.max(np.abs(s.wfd / wfd - 1.0)) < 2 ** -24 * 1.01  # within half a float ulp
    assert np.all(r < s.h)


# ---------------------------------------------------------------------------------------------- constitutive

def test_radial_return_puts_the_stress_on_the_yield_surface():
    """Wilkins' radial return: a trial deviator s* with q = sqrt(3/2)|s*| > Y is scaled back to the yield
    surface, s = (Y/q) s*, and the equivalent plastic strain grows by (q - Y)/(3G) (the elastic-perfectly
    plastic return of Simo & Hughes, 'Computational Inelasticity', box 3.1, with eps_p = sqrt(2/3) |deps_p|)."""
    mat = Material(1.0, 25.0, 0.3, 0.0, 0.0, 0.0, 1.0, yield_stress=0.5, hardening=2.0)
    g = mat.shear
    dt = 0.01
    rng = np.random.default_rng(3)
    n = 5
    # an initial stress: a mean stress and a small plane-strain deviator (xz = yz = 0)
    sigma0 = np.zeros((n, 3, 3))
    b = rng.normal(size=(n, 2, 2)) * 0.05
    sigma0[:, :2, :2] = 0.5 * (b + np.swapaxes(b, 1, 2))
    sigma0[:, 2, 2] = rng.normal(size=n) * 0.05
    sigma0 += np.eye(3) * rng.normal(size=n)[:, None, None]
    d = np.zeros((n, 3, 3))
    a = rng.normal(size=(n, 2, 2))
    d[:, :2, :2] = 0.5 * (a + np.swapaxes(a, 1, 2)) * 10.0  # strong in-plane rates, D_zz = 0 (plane strain)
    ep0 = np.array([0.0, 0.0, 0.1, 0.2, 0.05])
    new, dep = stress_update(sigma0, d, ep0, mat, dt)
    tr_d = np.trace(d, axis1=1, axis2=2)
    dev_d = d - np.eye(3) * (tr_d / 3.0)[:, None, None]
    p0 = np.trace(sigma0, axis1=1, axis2=2) / 3.0
    trial = sigma0 - np.eye(3) * p0[:, None, None] + 2.0 * g * dt * dev_d
    q = np.sqrt(1.5) * np.linalg.norm(trial, axis=(1, 2))
    y = mat.yield_stress + mat.hardening * ep0
    assert np.all(q > y)  # every case is beyond yield
    p = np.trace(new, axis1=1, axis2=2) / 3.0
    s = new - np.eye(3) * p[:, None, None]
    assert np.allclose(np.sqrt(1.5) * np.linalg.norm(s, axis=(1, 2)), y, rtol=1e-14, atol=0)
    assert np.allclose(dep, (q - y) / (3.0 * g), rtol=1e-13, atol=0)
    # the return is radial: s is parallel to the trial deviator; the mean stress follows the EOS alone
    assert np.allclose(s, trial * (y / q)[:, None, None], rtol=0, atol=1e-14)
    assert np.allclose(p, p0 + dt * mat.bulk * tr_d, rtol=1e-13, atol=1e-15)
    # below yield nothing is plastic
    small, dep_small = stress_update(np.zeros((n, 3, 3)), d * 1e-3, ep0, mat, dt)
    assert np.all(dep_small == 0.0)
    assert np.allclose(small, 2.0 * g * dt * 1e-3 * dev_d + np.eye(3) * (dt * mat.bulk * 1e-3 * tr_d)[:, None, None],
                       rtol=1e-12, atol=1e-17)


def test_uniaxial_strain_elastic_update_through_the_particles():
    """Uniaxial strain x = diag(1 + e(t), 1) X imposed on the whole plate: the rate of deformation is
    D_xx = e'/(1 + e), so hypoelasticity gives sigma_xx = (K + 4G/3) int D_xx dt and
    sigma_yy = sigma_zz = (K - 2G/3) int D_xx dt (Hooke's law for uniaxial strain: M = lambda + 2G, lambda), at
    every particle, edges included (F is exact for affine motion)."""
    mat = Material(1.0, 25.0, 0.3, 0.0, 0.0, 10.0, 1.0, yield_stress=1e9)
    s = plate_only(20, 11, material=mat, dt=0.01)
    s.setup()
    X = s.x0
    rate = 0.4
    integral = 0.0
    for k in range(1, 21):
        e = rate * k * s.dt
        s.x = X * np.array([1.0 + e, 1.0])
        s.vest = X * np.array([rate, 0.0])
        s.evaluate()
        integral += s.dt * rate / (1.0 + e)
    m_mod = mat.bulk + 4.0 * mat.shear / 3.0
    lam = mat.bulk - 2.0 * mat.shear / 3.0
    assert np.isclose(m_mod, mat.lame_lambda + 2.0 * mat.shear) and np.isclose(lam, mat.lame_lambda)
    st = s.stress
    assert np.allclose(st[:, 0, 0], m_mod * integral, rtol=1e-12, atol=0)
    assert np.allclose(st[:, 1, 1], lam * integral, rtol=1e-12, atol=0)
    assert np.allclose(st[:, 2, 2], lam * integral, rtol=1e-12, atol=0)
    assert np.max(np.abs(st[:, 0, 1])) < 1e-13 * m_mod * integral
    # a homogeneous stress has zero divergence: no net force on a particle whose partners all have complete
    # partner sets themselves (4 spacings from every edge, h = 2.01); hourglass and viscosity vanish as the
    # motion is affine and q1 = q2 = 0.  Nearer the free edges the particles carry the traction.
    lo, hi = X.min(axis=0), X.max(axis=0)
    depth = np.minimum(X - lo, hi - X).min(axis=1)
    interior = depth >= 4.0
    assert interior.sum() >= 30
    assert np.max(np.abs(s.f[interior])) < 1e-13 * m_mod * integral
    assert np.max(np.abs(s.f[depth == 0.0])) > 0.1 * m_mod * integral


# ---------------------------------------------------------------------------------------------- conservation

def test_momentum_conserved_over_a_contact():
    """Every pair force of the solid is antisymmetric under i <-> j (g_ji = -g_ij; the viscosity and hourglass
    terms depend on the pair only through products that are even), and the contact law acts pairwise, so the
    total momentum is exact up to roundoff (Newton's third law), although each particle sums its own list."""
    s = plate_and_ball()
    s.setup()
    p0 = (s.m[:, None] * s.v).sum(axis=0)
    worst = 0.0
    touching = 0
    for _ in range(200):
        s.step()
        worst = max(worst, float(np.max(np.abs((s.m[:, None] * s.v).sum(axis=0) - p0))))
        touching += s.contact_energy > 0.0
    assert touching > 50  # a real contact
    assert np.max(np.abs(s.v[:-1])) > 0.1  # the plate has been set in motion
    assert worst < 1e-12 * np.abs(p0).max()


def test_energy_conserved_over_an_impact():
    """Kinetic + contact + internal energy: the internal energy esph is advanced by dt * desph (explicit Euler
    on the power of the internal forces), a first-order step, so the largest drift over the impact halves with
    dt; at dt = 0.005 it stays below 0.5 % (measured 0.33 %, with plastic flow and both hourglass forms)."""
    def worst_drift(dt):
        s = plate_and_ball(dt=dt)
        s.setup()
        e0 = s.total_energy
        worst = 0.0
        for _ in range(int(round(1.5 / dt))):
            s.step()
            worst = max(worst, abs(s.total_energy - e0) / e0)
        return worst, s

    d1, s1 = worst_drift(0.005)
    d2, _ = worst_drift(0.0025)
    assert np.sum(s1.energy) > 0.2 * s1.total_energy  # a real impact: a good part of the energy went into esph
    assert np.any(s1.plastic_strain > 1e-3)  # the plate yielded (viscous hourglass form in use)
    assert d1 < 5e-3
    assert 0.35 < d2 / d1 < 0.65


def test_det_f_out_of_range_raises():
    """LAMMPS deletes a particle whose det F leaves [0.2, 2]; the reference stops there and names it."""
    s = plate_and_ball(nx=20, ny=4, v0=20.0, stiffness=20000.0, overlap=0.5)
    s.setup()
    with pytest.raises(SolidStateError) as err:
        for _ in range(100):
            s.step()
    assert err.value.particle is not None and not (0.2 <= err.value.det_f <= 2.0)
    assert err.value.step == s.steps + 1
    assert f"particle {err.value.particle}" in str(err.value)


# ---------------------------------------------------------------------------------------------- LAMMPS

def _lmp():
    exe = Path(sys.executable).parent / "lmp"
    if exe.exists():
        return str(exe)
    found = shutil.which("lmp")
    return found


DECK = """units lj
dimension 2
boundary s s p
atom_style smd
atom_modify map array sort 0 0.0
newton off
comm_modify vel yes
read_data data.lmp
group tlsph type 1
group ball type 2
pair_style hybrid/overlay smd/tlsph lepton {rc!r}
pair_coeff 1 1 smd/tlsph *COMMON {rho!r} {E!r} {nu!r} {q1!r} {q2!r} {hg!r} {cp!r} &
  *STRENGTH_LINEAR_PLASTIC {Y!r} {H!r} *EOS_LINEAR *END
pair_coeff 1 2 lepton "{a!r}*({rc!r}-r)^2.5" {rc!r}
pair_coeff 2 2 none
neighbor {skin!r} bin
neigh_modify every 1 delay 0 check yes
timestep {dt!r}
fix f1 tlsph smd/integrate_tlsph
fix f2 ball nve
compute ep all smd/plastic/strain
compute st all smd/tlsph/stress
compute eint all smd/internal/energy
thermo 1000
dump d all custom 1 traj.dump id x y vx vy c_ep c_st[1] c_st[2] c_st[3] c_st[4] c_eint
dump_modify d sort id format float %.17g
run {nsteps}
"""


def _read_dump(path):
    frames = {}
    lines = Path(path).read_text().splitlines()
    k = 0
    while k < len(lines):
        if lines[k].startswith("ITEM: TIMESTEP"):
            step = int(lines[k + 1])
            n = int(lines[k + 3])
            start = k + 9
            frames[step] = np.array([[float(t) for t in ln.split()] for ln in lines[start:start + n]])
            k = start + n
        else:
            k += 1
    return frames


def test_step_for_step_agreement_with_lammps(tmp_path):
    lmp = _lmp()
    if lmp is None:
        pytest.skip("no LAMMPS binary (lmp) next to the Python interpreter")
    mat = Material(density=1.0, youngs=25.0, poisson=0.3, q1=0.06, q2=0.3, hourglass=10.0, heat_capacity=1.0,
                   yield_stress=0.5, hardening=0.5)
    # 4 rows: in a 3-row plate the top-bottom pairs have a hourglass mismatch gamma that is zero in exact
    # arithmetic, and LAMMPS's viscous hourglass force (floored at |gamma|/r0 = 0.05) then switches on the sign
    # of the roundoff in gamma . x_ij - a discontinuity no re-implementation can follow short of bitwise equality
    s = plate_and_ball(nx=12, ny=4, ball_r=2.0, v0=2.0, material=mat, overlap=0.1)
    nsteps = 200
    x, v, m, vol, rad = s.x, s.v, s.m, s.vol, s.rad
    n = s.n
    lines = ["tlsph check", "", f"{n} atoms", "2 atom types", "",
             "-40 40 xlo xhi", "-40 40 ylo yhi", "-0.5 0.5 zlo zhi", "", "Atoms # smd", ""]
    def r(z):  # shortest decimal that reads back as the same double
        return repr(float(z))

    for k in range(n):
        typ = 1 if s.solid[k] else 2
        lines.append(f"{k + 1} {typ} {typ} {r(vol[k])} {r(m[k])} {r(rad[k])} {r(rad[k])} "
                     f"{r(x[k, 0])} {r(x[k, 1])} 0.0 {r(x[k, 0])} {r(x[k, 1])} 0.0")
    lines += ["", "Velocities", ""]
    lines += [f"{k + 1} {r(v[k, 0])} {r(v[k, 1])} 0.0" for k in range(n)]
    (tmp_path / "data.lmp").write_text("\n".join(lines) + "\n")
    (tmp_path / "in.lmp").write_text(DECK.format(
        rc=float(s.contact.cutoff), a=float(s.contact.stiffness / 2.5), rho=mat.density, E=mat.youngs, nu=mat.poisson,
        q1=mat.q1, q2=mat.q2, hg=mat.hourglass, cp=mat.heat_capacity, Y=mat.yield_stress, H=mat.hardening,
        skin=1.0, dt=s.dt, nsteps=nsteps))
    run = subprocess.run([lmp, "-in", "in.lmp", "-log", "log.lammps", "-screen", "none"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    frames = _read_dump(tmp_path / "traj.dump")
    assert sorted(frames) == list(range(nsteps + 1))

    s.setup()
    worst = dict(x=0.0, v=0.0, stress=0.0, ep=0.0, e=0.0)
    for step in range(nsteps + 1):
        if step:
            s.step()
        fr = frames[step]
        st = s.stress
        mine_st = np.stack([st[:, 0, 0], st[:, 1, 1], st[:, 2, 2], st[:, 0, 1]], axis=1)
        worst["x"] = max(worst["x"], np.max(np.abs(s.x - fr[:, 1:3])) / np.max(np.abs(fr[:, 1:3])))
        worst["v"] = max(worst["v"], np.max(np.abs(s.v - fr[:, 3:5])) / np.max(np.abs(fr[:, 3:5])))
        scale = max(np.max(np.abs(fr[:, 6:10])), 1e-3)
        worst["stress"] = max(worst["stress"], np.max(np.abs(mine_st - fr[:, 6:10])) / scale)
        worst["ep"] = max(worst["ep"], np.max(np.abs(s.plastic_strain - fr[:, 5])))
        worst["e"] = max(worst["e"], np.max(np.abs(s.energy - fr[:, 10])) / max(np.max(np.abs(fr[:, 10])), 1e-3))
    # the case exercises yielding and the viscous hourglass form in the same run as elastic pairs
    assert np.max(frames[nsteps][:, 5]) > 1e-3 and np.min(frames[nsteps][:-1, 5]) < 1e-3
    print("largest relative differences from LAMMPS over", nsteps, "steps:", worst)
    assert all(val < 1e-10 for val in worst.values()), worst


# ==============================================================================================================
# RK4 on the solid (TlsphSystem.rk4_step): classic RK4 on the ODE in the full state y = (x, v, sigma, eps_p, esph),
# the continuum hypoelastic-plastic stress rate, and a radial return after each step (the module docstring of
# twoview.engines.reference.tlsph, "RK4").  Not LAMMPS's scheme: nothing here is compared with LAMMPS.
# ==============================================================================================================

from twoview.engines.reference.tlsph import stress_rate  # noqa: E402
from twoview.physics.solid_theory import uniaxial_strain_stress  # noqa: E402

ELASTIC = Material(density=1.0, youngs=25.0, poisson=0.3, q1=0.0, q2=0.0, hourglass=10.0, heat_capacity=1.0,
                   yield_stress=1e9)


def ball_on_particle(dt, material=ELASTIC, ball_mass=10.0, v0=0.5, rc=0.75, overlap=0.25, stiffness=50.0):
    """A free 20 x 4 plate and a heavy ball right above its top-row particle at x = 0.5, already inside that
    particle's contact range rc < spacing: the ball can reach no other particle (the neighbours are >= 1 > rc away
    sideways, the next row deeper down), and over the runs below it stays in range (checked), so no contact pair
    comes into or leaves the range.  Returns (system, index of the touched particle)."""
    plate = lattice(20, 4)
    top = int(np.argmin(np.abs(plate[:, 0] - 0.5) + np.abs(plate[:, 1] + 0.5)))
    x = np.r_[plate, [[0.5, -0.5 + rc - overlap]]]
    n = len(x)
    v = np.zeros((n, 2))
    v[-1, 1] = -v0
    m = np.r_[np.ones(n - 1), ball_mass]
    rad = np.r_[np.full(n - 1, 1.005), rc - 0.5]
    solid = np.r_[np.ones(n - 1, bool), False]
    return TlsphSystem(x, v, m, np.ones(n), rad, solid, material, dt, Contact(stiffness, rc)), top


def _in_range(s):
    d = s.x[:-1] - s.x[-1]
    return np.flatnonzero(np.hypot(d[:, 0], d[:, 1]) < s.contact.cutoff)


def test_rk4_energy_error_falls_as_dt4_over_an_elastic_impact():
    """E = kinetic + contact + sum esph is an exact first integral of the RK4 ODE (every solid pair term is
    antisymmetric, so its power into kinetic energy is what esph loses; the contact forces derive from phi - module
    docstring, "RK4"), although the system is not Hamiltonian.  So the energy error is RK4's global error, O(dt^4)
    for smooth rates (classic RK4: Hairer, Norsett & Wanner, 'Solving ODEs I', II.1).  Smooth here: q1 = q2 = 0,
    elastic (Y = 1e9), the stiffness hourglass form below its clip, and a contact whose pair set never changes
    (phi ~ gap^2.5 is only C^2: a pair coming into range costs O(dt^2.5) - plate_and_ball shows order ~2.6).
    Measured: largest error 1.5e-7 / 7.9e-9 of E at dt = 0.01 / 0.005, order 4.2."""
    def worst(dt):
        s, top = ball_on_particle(dt)
        s.setup()
        e0 = s.total_energy
        w = 0.0
        for _ in range(int(round(0.8 / dt))):
            s.rk4_step()
            w = max(w, abs(s.total_energy - e0) / e0)
            assert list(_in_range(s)) == [top]  # the contact pair set is fixed: smooth rates
        return w, s, e0

    e1, s1, e0 = worst(0.01)
    e2, _, _ = worst(0.005)
    assert np.sum(s1.energy) > 0.3 * e0  # a real impact: a good part of the energy is in the plate's esph
    assert np.all(s1.plastic_strain == 0.0)
    assert e1 < 1e-6
    order = np.log2(e1 / e2)
    assert 3.5 <= order <= 5.5, order


@pytest.mark.parametrize("hardening", [0.0, 2.0])
def test_rk4_uniaxial_strain_follows_the_exact_hypoelastic_plastic_solution(hardening):
    """A free 30 x 30 block with v_x = rate x (rate = -0.1, compression): until the release from the free edges
    arrives, the centre is in uniaxial strain, eps = ln(1 + rate t).  Exact (twoview.physics.solid_theory):
    sigma_xx = M eps until 2G|eps| = Y0, then K eps + (2/3) q sign(eps).  H = 0: q = Y0 (uniaxial_strain_stress).
    H > 0, from the rates of the module docstring: on proportional loading (s : dev d) / q = (2/3)|d|, so
    eps_p' = beta (2/3)|d| and q' = H eps_p', i.e. eps_p = (2/3) beta (|eps| - eps_y), q = Y0 + H eps_p, beta =
    3G / (3G + H).  RK4 integrates the stress rate K tr d, 2G dev d with d = rate / (1 + rate t) to O(dt^4), and
    the return after each step keeps q = Y exactly.  (That return, with its consistent increment, fixes eps_p from
    |eps| = q/(2G) + (3/2) eps_p and q = Y0 + H eps_p whatever the rate's hardening factor: beta itself is checked
    by test_rk4_stress_rate_is_the_limit_of_the_radial_return_and_det_f_is_checked.)  Measured: 4e-10 relative by t = 0.6 (1e-6 at t = 0.7 in a 24 x
    24 block: SPH's discrete release precursor runs ahead of c_p).  hourglass = 0: the viscous hourglass form
    (floored at e = 0.05) would act on the roundoff-level hourglass errors of the plastic centre."""
    mat = Material(density=1.0, youngs=25.0, poisson=0.3, q1=0.0, q2=0.0, hourglass=0.0, heat_capacity=1.0,
                   yield_stress=0.5, hardening=hardening)
    rate, nx = -0.1, 30
    x = lattice(nx, nx)
    x[:, 1] += 0.5 * nx
    n = len(x)
    v = np.zeros((n, 2))
    v[:, 0] = rate * x[:, 0]
    s = TlsphSystem(x, v, np.ones(n), np.ones(n), np.full(n, 1.005), np.ones(n, bool), mat, 0.01)
    s.setup()
    centre = np.flatnonzero(np.all(np.abs(s.x0) < 1.0, axis=1))
    assert len(centre) == 4
    g, k = mat.shear, mat.bulk
    beta, eps_y = 3.0 * g / (3.0 * g + hardening), mat.yield_stress / (2.0 * g)
    worst, on_surface = 0.0, 0
    for step in range(1, 61):
        s.rk4_step()
        t = step * s.dt
        eps = np.log1p(rate * t)
        ep = (2.0 / 3.0) * beta * (abs(eps) - eps_y) if abs(eps) > eps_y else 0.0
        q = mat.yield_stress + hardening * ep if ep > 0 else 2.0 * g * abs(eps)
        sxx = k * eps + (2.0 / 3.0) * q * np.sign(eps)
        if hardening == 0.0:
            assert np.isclose(sxx, uniaxial_strain_stress(np.array([t]), rate, mat.youngs, mat.poisson,
                                                          mat.yield_stress)["sxx"][0], rtol=1e-13, atol=0)
        st = s.stress
        worst = max(worst, float(np.max(np.abs(st[centre, 0, 0] - sxx))) / abs(sxx))
        dev = st - np.trace(st, axis1=1, axis2=2)[:, None, None] / 3.0 * np.eye(3)
        seq = np.sqrt(1.5 * np.sum(dev * dev, axis=(1, 2)))
        y = mat.yield_stress + hardening * s.plastic_strain
        assert np.all(seq <= y * (1.0 + 1e-12))  # nowhere outside the yield surface (the return after the step)
        if ep > 0:
            on_surface += 1
            assert np.allclose(seq[centre], y[centre], rtol=1e-12, atol=0)
            assert np.allclose(s.plastic_strain[centre], ep, rtol=1e-8, atol=0)
    assert on_surface > 30  # yield at t = 0.26 (solid_theory.yield_point), so most of the run is plastic
    assert worst < 1e-8, worst


def test_rk4_and_verlet_agree_to_first_order():
    """LAMMPS's scheme (TlsphSystem.step) is first order: the stress is advanced once per force call with the rate
    at the END of the step - a right-endpoint rule that keeps sigma half a step ahead of x - and esph by explicit
    Euler (module docstring; test_energy_conserved_over_an_impact: its energy drift halves with dt).  So RK4 and it
    differ by O(dt), not O(dt^2): the difference halves when dt halves (measured ratios 1.98 in x, 2.06 in
    stress), while RK4 converges to itself at fourth order (Richardson ratio (x_dt - x_dt/2) / (x_dt/2 - x_dt/4)
    ~ 2^4 = 16; measured 15)."""
    def run(dt, rk4):
        s, _ = ball_on_particle(dt, material=ELASTIC)
        s.setup()
        for _ in range(int(round(0.4 / dt))):
            s.rk4_step() if rk4 else s.step()
        return s

    r1, r2, r4 = run(0.01, True), run(0.005, True), run(0.0025, True)
    v1, v2 = run(0.01, False), run(0.005, False)
    dx1, dx2 = np.max(np.abs(r1.x - v1.x)), np.max(np.abs(r2.x - v2.x))
    ds1, ds2 = np.max(np.abs(r1.stress - v1.stress)), np.max(np.abs(r2.stress - v2.stress))
    assert dx1 < 0.02 * np.max(np.abs(r1.x - r1.x0))  # they agree (1 % of the largest displacement at dt = 0.01)
    assert 1.7 < dx1 / dx2 < 2.4 and 1.7 < ds1 / ds2 < 2.4, (dx1 / dx2, ds1 / ds2)
    richardson = np.max(np.abs(r1.x - r2.x)) / np.max(np.abs(r2.x - r4.x))
    assert 10.0 < richardson < 24.0, richardson


def test_rk4_momentum_conserved_over_a_contact():
    """RK4 combines forces that each sum to zero (antisymmetric pair terms, pairwise contact: Newton's third law),
    so the total momentum is exact up to roundoff - here with plastic flow and both hourglass forms."""
    s = plate_and_ball()
    s.setup()
    p0 = (s.m[:, None] * s.v).sum(axis=0)
    worst = 0.0
    for _ in range(200):
        s.rk4_step()
        worst = max(worst, float(np.max(np.abs((s.m[:, None] * s.v).sum(axis=0) - p0))))
    assert np.any(s.plastic_strain > 1e-3) and np.max(np.abs(s.v[:-1])) > 0.1
    assert worst < 1e-12 * np.abs(p0).max()


def test_rk4_stress_rate_is_the_limit_of_the_radial_return_and_det_f_is_checked():
    """(1) From a deviator on the yield surface (H = 0), LAMMPS's update over dt gives the plastic increment
    (q* - Y)/(3G) = dt (s : dev d)/q + O(dt^2) and the stress change dt sigma' + O(dt^2) (module docstring,
    "RK4"): the differences from stress_rate halve with dt.  (2) det F outside [0.2, 2] in any stage raises
    SolidStateError and leaves the state at the start of the step.  (3) below: the hardening factor beta."""
    mat = Material(1.0, 25.0, 0.3, 0.0, 0.0, 0.0, 1.0, yield_stress=0.5, hardening=0.0)
    rng = np.random.default_rng(5)
    n = 6
    sig = np.zeros((n, 3, 3))
    b = rng.normal(size=(n, 2, 2))
    sig[:, :2, :2] = 0.5 * (b + np.swapaxes(b, 1, 2))
    sig[:, 2, 2] = rng.normal(size=n)
    dev = sig - np.trace(sig, axis1=1, axis2=2)[:, None, None] / 3.0 * np.eye(3)
    q = np.sqrt(1.5 * np.sum(dev * dev, axis=(1, 2)))
    sig = sig - dev + dev * (mat.yield_stress / q)[:, None, None]  # on the surface, same mean stress
    d = np.zeros((n, 3, 3))
    d[:, :2, :2] = sig[:, :2, :2] - np.trace(sig, axis1=1, axis2=2)[:, None, None] / 3.0 * np.eye(2)  # loading
    d[:, :2, :2] += 0.3 * np.eye(2)
    rate, ep_rate = stress_rate(sig, d, 0.0, mat)
    assert np.all(ep_rate > 0)
    errs = []
    for dt in (1e-3, 5e-4):
        new, dep = stress_update(sig, d, 0.0, mat, dt)
        errs.append((np.max(np.abs(dep / dt - ep_rate)), np.max(np.abs((new - sig) / dt - rate))))
    assert errs[1][0] < 0.6 * errs[0][0] and errs[1][1] < 0.6 * errs[0][1] and errs[0][1] < 1e-2 * np.abs(rate).max()

    # (3) hardening H > 0: the rate satisfies the consistency condition q' = H eps_p' (q' = (3/2) s : s' / q), with
    # eps_p' = beta (s : dev d) / q, beta = 3G / (3G + H); and LAMMPS's return to Y(eps_p before the increment),
    # repeated under a fixed d, settles to increments beta dt (s : dev d) / q (the recurrence
    # deps_n + (H/3G) deps_{n-1} = dt (s : dev d) / q of the module docstring; H/3G = 0.35 < 1: it converges)
    hard = Material(1.0, 25.0, 0.3, 0.0, 0.0, 0.0, 1.0, yield_stress=0.5, hardening=10.0)
    beta = 3.0 * hard.shear / (3.0 * hard.shear + hard.hardening)
    rate_h, ep_rate_h = stress_rate(sig, d, 0.0, hard)
    dev_rate = rate_h - np.trace(rate_h, axis1=1, axis2=2)[:, None, None] / 3.0 * np.eye(3)
    dev = sig - np.trace(sig, axis1=1, axis2=2)[:, None, None] / 3.0 * np.eye(3)
    q_rate = 1.5 * np.sum(dev * dev_rate, axis=(1, 2)) / hard.yield_stress
    assert np.allclose(q_rate, hard.hardening * ep_rate_h, rtol=1e-12, atol=0)
    dev_d = d - np.trace(d, axis1=1, axis2=2)[:, None, None] / 3.0 * np.eye(3)
    assert np.allclose(ep_rate_h, beta * np.sum(dev * dev_d, axis=(1, 2)) / hard.yield_stress, rtol=1e-12, atol=0)
    dt, cur, ep = 1e-6, sig.copy(), np.zeros(n)
    for _ in range(60):
        cur, dep = stress_update(cur, d, ep, hard, dt)
        ep = ep + dep
    # the rate at the state reached (s turns towards dev d meanwhile), with the eps_p that LAMMPS returned it to
    ep_rate_end = stress_rate(cur, d, ep - dep, hard)[1]
    assert np.allclose(dep / dt, ep_rate_end, rtol=1e-4, atol=0)  # O(dt) and the decay 0.35^60 of the start-up
    assert not np.allclose(ep_rate_h, ep_rate, rtol=1e-2)  # beta = 0.74 here: the factor matters

    s = plate_and_ball(nx=20, ny=4, v0=20.0, stiffness=20000.0, overlap=0.5)
    s.setup()
    with pytest.raises(SolidStateError) as err:
        for _ in range(100):
            x_before, steps_before = s.x, s.steps
            s.rk4_step()
    assert not (0.2 <= err.value.det_f <= 2.0) and err.value.step == steps_before + 1
    assert s.x is x_before and s.steps == steps_before
