"""Total-Lagrangian SPH solid in plane strain, as LAMMPS's MACHDYN package integrates it.

This module re-implements, in NumPy, one particular LAMMPS setup so that the
two agree step for step to roundoff: ``pair_style smd/tlsph`` with
``*STRENGTH_LINEAR_PLASTIC`` and ``*EOS_LINEAR`` (a linear-elastic, perfectly
or linearly hardening plastic solid), advanced by ``fix smd/integrate_tlsph``,
plus any number of free "contact" particles (balls) that only push on the
solid through a short-ranged repulsive pair law (``pair_style lepton``) and
are advanced by ``fix nve``.  The description below is our own account of the
method; the symbols follow the code.  Checked against LAMMPS 22 Jul 2025:
positions agree to ~1e-15 relatively after 2000 steps of an impact that
yields the plate (see the tests).

Kernel
------
Every solid pair (i, j) carries a smoothing range h = r_i + r_j (the sum of the
two particles' kernel radii).  The kernel is the 2D "spiky" kernel

    w(r)  = (10 / (pi h^5)) (h - r)^3,     w'(r) = dw/dr = -(30 / (pi h^5)) (h - r)^2,

for r < h, written with the truncated constants LAMMPS uses (pi/10 as
0.3141592654 and 1/3 as 0.333333333333, w obtained from w' as -(h - r) w' / 3).
Its integral over the plane is 1 (to 1.3e-10, the truncation of pi/10).

Reference configuration
-----------------------
The partner list of particle i holds every solid particle j with
|X_j - X_i| < h_ij in the configuration at the start of the run (the
positions X are frozen as the reference).  The kernel value w and its
derivative w' of each pair are computed once, in double precision, and then
stored in SINGLE precision (C ``float``); every later use promotes that float
back to double.  The rounding to float changes the kernel by ~1e-8
relatively - far more than double roundoff - so a re-implementation must
round the same way (here through ``np.float32``) or it drifts from LAMMPS at
the 1e-8 level from the first step.  Nothing else is single precision.

Shape matrix and deformation gradient
-------------------------------------
With X_ij = X_j - X_i, r0 = |X_ij|, V_j the reference volume (area) and the
uncorrected kernel gradient g_ij = (w'_ij / r0) X_ij, each particle sums over
its OWN partner list (there is no Newton's-third-law sharing of pair terms;
momentum is still conserved, as every pair term is antisymmetric in i, j):

    B_i   = - sum_j V_j g_ij X_ij^T                      (shape matrix)
    F_i   = I - sum_j V_j (x_ij - X_ij) g_ij^T  B_i^+     (deformation gradient)
    Fdot_i=   - sum_j V_j v~_ij g_ij^T        B_i^+       (its rate)

where x_ij = x_j - x_i are current separations, v~ the *extrapolated*
velocities (see the integrator) and B^+ the pseudo-inverse of B obtained from
its singular value decomposition (singular values below 1e-16 give 0).  The
tensors are 3x3 as in LAMMPS; in plane strain the z row and column of B are
empty, so B^+ is zero there and F_zz = 1.  The correction by B^+ makes F exact
for any affine motion x = F0 X, also at free edges where the kernel support
is cut off.

Rate of deformation in the unrotated frame
------------------------------------------
F is split by polar decomposition F = R U (LAMMPS: from the SVD F = P S Q^T,
R = P Q^T, U = Q S Q^T; if det R < 0 the smallest singular value - the z one,
1, included - is negated and R rebuilt as F Q S'^-1 Q^T), and F is replaced
by R U.  Here, where det F > 0, the in-plane rotation is taken in closed form
(its angle from F_yx - F_xy and F_xx + F_yy), which is the SVD's R up to
roundoff; the SVD route with LAMMPS's repair is kept for det F <= 0.  (That
repair leaves U built from the unflipped S, so an inverted particle ends up
with det(R U) > 0 and escapes the det F check.)  The velocity gradient
L = Fdot F^-1 gives D = (L + L^T)/2, which is rotated into the unrotated
(co-rotating) frame: d = R^T D R.  J = det F must
stay in [0.2, 2]; LAMMPS deletes a particle that leaves that range (or has no
partners) and goes on - here :class:`SolidStateError` is raised instead.

Stress update and return mapping (once per force evaluation)
-------------------------------------------------------------
The stored stress sigma is the unrotated Cauchy stress.  With p = tr(sigma)/3
the mean stress (tension positive) and s its deviator:

    p  <- p + dt K tr(d)                         (linear EOS, K = lambda + 2G/3)
    s* =  s + dt 2G dev(d)                       (elastic trial deviator)
    q  =  sqrt(3/2) |s*|                         (von Mises equivalent of the trial)
    if q < Y:  s <- s*
    else:      s <- (Y / q) s*,   eps_p += (q - Y) / (3G)     (radial return)

with Y = Y0 + H eps_p (H the hardening parameter, eps_p before the
increment).  sigma_zz is part of this update even though D_zz = 0: the
deviator of d has zz component -tr(d)/3.  The true (rotated) Cauchy stress is
T = R sigma R^T, and the first Piola-Kirchhoff stress, already multiplied by
the shape-matrix correction, is P_i = J_i T_i F_i^-T B_i^+.

Forces
------
For each partner j of i (r = |x_ij|, v~_ij = v~_j - v~_i, m the masses, rho0
the reference density, c0 = sqrt((lambda + 2G)/rho0) the signal velocity):

* stress:   f_s = - V_i V_j (P_i + P_j) g_ij
* artificial viscosity: u = (x_ij . v~_ij) / (r + 0.1h), clipped to
  |u| <= 0.01 c0;  mu = h u / (r + 0.1h);
  f_v = m_i m_j [(-q1 c0 mu + q2 mu^2) / rho0] w'_ij x_ij / (r + 0.01h)
* hourglass control, with the mismatch gamma = (F_i + F_j) X_ij / 2 - x_ij and
  e = |gamma| / r0:
  - stiffness form (both particles' plastic strain <= 1e-3):
    a = gamma . x_ij clipped to |a| <= 0.1 r,  delta = a / (2 (r + 0.1h)),
    f_h = - C_hg delta / (r0^2 + 0.01h^2) V_i V_j w_ij E x_ij / (r + 0.01h)
  - viscous form (otherwise): if u (gamma . x_ij) < 0,
    f_h = - m_i m_j max(e, 0.05) C_hg c0 mu / rho0 w'_ij x_ij / (r + 0.01h),
    else 0.  Because of the floor 0.05 this force does not vanish with
    gamma: it jumps when gamma . x_ij changes sign.  Where gamma is zero in
    exact arithmetic (e.g. the top-bottom pairs of a three-row plate), the
    branch LAMMPS takes is decided by the sign of roundoff, and no
    re-implementation short of a bitwise one can follow it.

i receives f_s + f_v + f_h and the internal-energy rate (f_s + f_v + f_h) . v~_ij / 2.
esph is the internal energy of the particle (not per unit mass); the sum of
kinetic, contact and internal energy is conserved up to the integrator's error
(first order in dt: esph is advanced by an explicit Euler step on desph).

Contact
-------
Between every contact particle and every solid particle: phi(r) = (k/2.5)
(rc - r)^2.5 for r < rc (force magnitude k (rc - r)^1.5, repulsive), nothing
beyond; contact particles do not interact with each other.

Integrator (one LAMMPS timestep)
--------------------------------
solid:   v += dt f/(2m);  v~ = v + dt f/(2m);  x += dt v
contact: v += dt f/(2m);                         x += dt v
forces (solid terms from x and v~, contact terms from x)
all:     v += dt f/(2m);  solid: esph += dt desph

At the setup of a fresh LAMMPS run the pair style returns ZERO solid forces
(its partner lists are built only afterwards, by the fix's setup), while the
contact forces are computed normally; :meth:`TlsphSystem.setup` does the same.

A second ``run`` in the same LAMMPS session computes the solid forces at its
setup as at any other call - and so advances the stress state once more
without the time advancing; calling :meth:`TlsphSystem.setup` again does the
same.

This scheme is first order in dt: the stress is advanced once per force call
with the rate at the END of the step (x_{n+1}, v~_{n+1}) - a right-endpoint
rule that keeps sigma half a step ahead of x - and esph by explicit Euler.

RK4 (not LAMMPS: :meth:`TlsphSystem.rk4_step`)
---------------------------------------------
Classic RK4 on the ODE in the full state y = (x, v, sigma, eps_p, esph), sigma
the unrotated stress (in-plane block and zz):

    x' = v,   v' = f(x, v, sigma, eps_p) / m,   esph' = desph

with the force terms above, v in place of v~, P built from the STATE's sigma
and the current F, R, B^+ (the stress is not advanced inside the force call),
the hourglass form chosen by the state's eps_p, contact forces at x; desph is
the same pair power f . v_ij / 2.  With d = R^T D R from Fdot (with v):

    p' = K tr(d)
    s' = 2G dev(d)                                  (q < Y or s : dev d <= 0)
    s' = 2G [dev(d) - beta (3/2) (s : dev d) / q^2 s],
    eps_p' = beta (s : dev d) / q,   beta = 3G / (3G + H)   (q >= Y, s : dev d > 0)

Derivation (associative von Mises flow): the plastic rate is dev D^p = l n,
n = s / |s|, l >= 0, with the equivalent plastic strain rate
eps_p' = sqrt(2/3 D^p : D^p) = sqrt(2/3) l, and s' = 2G (dev d - l n).  The
consistency condition q' = H eps_p', with q' = sqrt(3/2) n : s', reads
sqrt(3/2) 2G (n : dev d - l) = H sqrt(2/3) l, so l = (n : dev d) / (1 + H/(3G));
with |s| = sqrt(2/3) q that is the rate above (H = 0: Prandtl-Reuss, beta = 1,
q' = 0 on the surface; H > 0: q' = 3G H (s : dev d) / (q (3G + H)) = H eps_p').
Check against LAMMPS's return: from s on the surface the trial deviator
s + 2G dt dev d has q* = q + 3G dt (s : dev d) / q + O(dt^2), so the increment
(q* - Y) / (3G) = dt (s : dev d) / q + O(dt^2), eps_p' with beta = 1 (H = 0).
With H > 0 LAMMPS returns to Y(eps_p before the increment), so its increments
obey deps_n + (H/3G) deps_{n-1} = dt (s : dev d) / q: under steady loading
deps = beta dt (s : dev d) / q, the same rate.

A deviator with q >= (1 - 1e-10) Y counts as on the surface (YIELD_TOL), so a
state just returned to it is not taken as elastic.  After each full step, where
q > Y = Y0 + H eps_p - roundoff, the O(dt^5) error, or the step in which a
particle reaches the surface (the rate jumps there, and the stages see it in
part) - the deviator is scaled back radially with the consistent plastic
increment deps = (q - Y) / (3G + H), s <- (Y + H deps) / q s (so that q equals
the new Y0 + H eps_p; H = 0: LAMMPS's (q - Y) / (3G)); the mean stress is left
alone.  So the stress cannot drift off the yield surface.

Energy.  Every solid pair term is antisymmetric (f_ji = -f_ij), so the pair's
power into the two particles' kinetic energy, f_ij . (v_i - v_j), is exactly
what it takes from their esph; the contact forces derive from phi.  Hence
E = kinetic + contact + sum esph is an exact first integral of this ODE,
viscous and hourglass work included (the system is not Hamiltonian: esph books
the work).  RK4's error in E is then its global error, O(dt^4), where the
rates are smooth (conservative and smooth for sure with q1 = q2 = 0 and
elastic pairs): not across a contact onset (phi ~ gap^2.5 is only C^2, and
each pair that comes into range gives a local error O(dt^2.5) - a ball hitting
the plate shows an order near 2.6), the velocity clip of the viscosity, the
clip of the stiffness hourglass form, the switches of its viscous form, or a
yield onset.  Against LAMMPS's first-order scheme RK4 agrees to O(dt).

Each stage checks det F (and partners) as the Verlet path does; a
:class:`SolidStateError` in any stage leaves the state at the start of the
step.  Four rate evaluations a step: the rates at the new state are the next
step's first stage.

Roundoff-level differences with LAMMPS come from the order of the sums over a
particle's partners (LAMMPS follows its neighbour-list order; here the partners
are sorted by index and summed one after the other with np.bincount), from
Eigen's matrix kernels and Jacobi SVD versus NumPy's, and from how Lepton
evaluates the contact law.  Not modelled: failure models, damage, XSPH,
velocity limits, updates of the reference configuration, and the deletion of
particles (LAMMPS goes on without them; here :class:`SolidStateError` is raised
and the system must not be stepped further).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Material", "Contact", "SolidStateError", "TlsphSystem", "spiky_kernel_2d", "stress_update", "stress_rate"]

DETF_MIN = 0.2
DETF_MAX = 2.0
PINV_TOL = 1.0e-16
HOURGLASS_PLASTIC_SWITCH = 1.0e-3
# RK4 (continuum rate): a deviator with q >= (1 - YIELD_TOL) Y counts as on the yield surface, so that a state just
# returned to it (q = Y up to roundoff) is not taken as elastic
YIELD_TOL = 1.0e-10


@dataclass(frozen=True)
class Material:
    """LAMMPS ``*COMMON rho0 E nu q1 q2 hg cp`` + ``*STRENGTH_LINEAR_PLASTIC Y H`` + ``*EOS_LINEAR``."""

    density: float
    youngs: float
    poisson: float
    q1: float
    q2: float
    hourglass: float
    heat_capacity: float
    yield_stress: float
    hardening: float = 0.0

    # derived exactly as pair smd/tlsph's coeff() does
    @property
    def lame_lambda(self) -> float:
        nu = self.poisson
        return self.youngs * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))

    @property
    def shear(self) -> float:
        return self.youngs / (2.0 * (1.0 + self.poisson))

    @property
    def m_modulus(self) -> float:
        return self.lame_lambda + 2.0 * self.shear

    @property
    def bulk(self) -> float:
        return self.lame_lambda + 2.0 * self.shear / 3.0

    @property
    def signal_velocity(self) -> float:
        return float(np.sqrt((self.lame_lambda + 2.0 * self.shear) / self.density))


@dataclass(frozen=True)
class Contact:
    """phi(r) = (stiffness/2.5) (cutoff - r)^2.5 for r < cutoff between contact and solid particles."""

    stiffness: float
    cutoff: float


class SolidStateError(Exception):
    """A solid particle LAMMPS would delete (det F outside [0.2, 2] or no partners); the message says which."""

    def __init__(self, message: str, particle: int | None = None, det_f: float | None = None, step: int | None = None):
        super().__init__(message)
        self.particle = particle
        self.det_f = det_f
        self.step = step


def spiky_kernel_2d(h, r):
    """(w, w') of the 2D spiky kernel, with LAMMPS's constants and operation order (double precision)."""
    h = np.asarray(h, dtype=float)
    r = np.asarray(r, dtype=float)
    hr = h - r
    n = 0.3141592654e0 * h * h * h * h * h
    wfd = -3.0e0 * hr * hr / n
    wf = -0.333333333333e0 * hr * wfd
    return wf, wfd


def _owner_sum(owner, columns, n):
    """(n, k) array of the per-owner sums of the k per-pair ``columns``.  np.bincount adds in array order, one
    term after the other, as LAMMPS accumulates over a partner list (np.add.reduceat would sum pairwise)."""
    out = np.empty((n, len(columns)))
    for c, col in enumerate(columns):
        out[:, c] = np.bincount(owner, col, n)
    return out


def _ids(ids, most=10):
    ids = [int(i) for i in ids]
    return ", ".join(map(str, ids[:most])) + (f", ... ({len(ids)} in all)" if len(ids) > most else "")


# 2x2 tensors are stored as (N, 4) arrays of components [xx, xy, yx, yy].

def _mm(a, b):
    """Row-wise 2x2 product a @ b of (N, 4) component arrays."""
    a00, a01, a10, a11 = a[:, 0], a[:, 1], a[:, 2], a[:, 3]
    b00, b01, b10, b11 = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
    return np.column_stack([a00 * b00 + a01 * b10, a00 * b01 + a01 * b11, a10 * b00 + a11 * b10, a10 * b01 + a11 * b11])


def _tr(a):
    """Row-wise transpose of (N, 4) component arrays."""
    return a[:, [0, 2, 1, 3]]


def _pinv_svd(k):
    """Pseudo-inverse of (N, 4) (nearly symmetric) shape matrices from their SVD, U diag(1/s) U^T, as LAMMPS's
    pseudo_inverse_SVD: singular values not above 1e-16 are inverted to 0."""
    u, s, _ = np.linalg.svd(k.reshape(-1, 2, 2))
    ok = s > PINV_TOL
    sinv = np.where(ok, 1.0 / np.where(ok, s, 1.0), 0.0)
    return np.einsum("nab,nb,ncb->nac", u, sinv, u).reshape(-1, 4)


def _stress_update(sig, sig_zz, d, d_zz, plastic_strain, material, dt):
    """One AssembleStress update of the unrotated stress (in-plane block ``sig`` (N, 4) and ``sig_zz``) by the
    unrotated rate of deformation (``d`` (N, 4), ``d_zz``): linear EOS for the mean stress, elastic trial
    deviator and radial return onto sqrt(3/2)|s| = Y0 + H eps_p.  Returns (sig, sig_zz, plastic strain increment).
    """
    mat = material
    p0 = (sig[:, 0] + sig[:, 3] + sig_zz) / 3.0
    d_iso = d[:, 0] + d[:, 3] + d_zz
    d3 = d_iso / 3.0
    p_final = p0 + dt * (mat.bulk * d_iso)
    twog = 2.0 * mat.shear
    t_xx = (sig[:, 0] - p0) + dt * (twog * (d[:, 0] - d3))
    t_xy = sig[:, 1] + dt * (twog * d[:, 1])
    t_yx = sig[:, 2] + dt * (twog * d[:, 2])
    t_yy = (sig[:, 3] - p0) + dt * (twog * (d[:, 3] - d3))
    t_zz = (sig_zz - p0) + dt * (twog * (d_zz - d3))
    j2 = np.sqrt(3.0 / 2.0) * np.sqrt(t_xx * t_xx + t_xy * t_xy + t_yx * t_yx + t_yy * t_yy + t_zz * t_zz)
    yld = mat.yield_stress + mat.hardening * plastic_strain
    plastic = ~(j2 < yld)
    scale = np.where(plastic, yld / np.where(plastic & (j2 > 0), j2, 1.0), 1.0)
    dep = np.where(plastic, (j2 - yld) / (3.0 * mat.shear), 0.0)
    new = np.column_stack([p_final + scale * t_xx, scale * t_xy, scale * t_yx, p_final + scale * t_yy])
    return new, p_final + scale * t_zz, dep


def stress_update(sigma, d, plastic_strain, material, dt):
    """The constitutive update of one force evaluation for (N, 3, 3) unrotated stresses ``sigma`` and rates of
    deformation ``d`` in plane strain (their xz and yz components are taken as zero).  Returns
    (new sigma (N, 3, 3), plastic strain increment (N,))."""
    sigma = np.asarray(sigma, dtype=float)
    d = np.asarray(d, dtype=float)
    n = sigma.shape[0]
    ep = np.broadcast_to(np.asarray(plastic_strain, dtype=float), (n,))
    new, new_zz, dep = _stress_update(sigma[:, :2, :2].reshape(n, 4), sigma[:, 2, 2], d[:, :2, :2].reshape(n, 4),
                                      d[:, 2, 2], ep, material, dt)
    out = np.zeros((n, 3, 3))
    out[:, :2, :2] = new.reshape(n, 2, 2)
    out[:, 2, 2] = new_zz
    return out, dep


def _stress_rate(sig, sig_zz, d, d_zz, plastic_strain, material):
    """The continuum hypoelastic-plastic rate of the unrotated stress (in-plane block ``sig`` (N, 4) and
    ``sig_zz``) at the rate of deformation (``d`` (N, 4), ``d_zz``): p' = K tr d; s' = 2G dev d where elastic;
    on the yield surface and loading, s' = 2G (dev d - beta (3/2) (s : dev d) / q^2 s) and
    eps_p' = beta (s : dev d) / q with beta = 3G / (3G + H) (derivation: the module docstring, "RK4").
    Returns (sig' (N, 4), sig_zz' (N,), eps_p' (N,))."""
    mat = material
    g = mat.shear
    p = (sig[:, 0] + sig[:, 3] + sig_zz) / 3.0
    d_iso = d[:, 0] + d[:, 3] + d_zz
    d3 = d_iso / 3.0
    e_xx, e_xy, e_yx, e_yy, e_zz = d[:, 0] - d3, d[:, 1], d[:, 2], d[:, 3] - d3, d_zz - d3
    s_xx, s_xy, s_yx, s_yy, s_zz = sig[:, 0] - p, sig[:, 1], sig[:, 2], sig[:, 3] - p, sig_zz - p
    q = np.sqrt(1.5 * (s_xx * s_xx + s_xy * s_xy + s_yx * s_yx + s_yy * s_yy + s_zz * s_zz))
    sd = s_xx * e_xx + s_xy * e_xy + s_yx * e_yx + s_yy * e_yy + s_zz * e_zz
    yld = mat.yield_stress + mat.hardening * plastic_strain
    plastic = (q >= (1.0 - YIELD_TOL) * yld) & (sd > 0.0) & (q > 0.0)
    beta = 3.0 * g / (3.0 * g + mat.hardening)
    qs = np.where(plastic, q, 1.0)
    c = np.where(plastic, 1.5 * beta * sd / (qs * qs), 0.0)
    twog = 2.0 * g
    pr = mat.bulk * d_iso
    rate = np.column_stack([pr + twog * (e_xx - c * s_xx), twog * (e_xy - c * s_xy), twog * (e_yx - c * s_yx),
                            pr + twog * (e_yy - c * s_yy)])
    return rate, pr + twog * (e_zz - c * s_zz), np.where(plastic, beta * sd / qs, 0.0)


def stress_rate(sigma, d, plastic_strain, material):
    """The continuum rate (what RK4 integrates) for (N, 3, 3) unrotated stresses ``sigma`` and rates of
    deformation ``d`` in plane strain (xz, yz taken as zero).  Returns (sigma' (N, 3, 3), eps_p' (N,))."""
    sigma = np.asarray(sigma, dtype=float)
    d = np.asarray(d, dtype=float)
    n = sigma.shape[0]
    ep = np.broadcast_to(np.asarray(plastic_strain, dtype=float), (n,))
    rate, rate_zz, dep = _stress_rate(sigma[:, :2, :2].reshape(n, 4), sigma[:, 2, 2], d[:, :2, :2].reshape(n, 4),
                                      d[:, 2, 2], ep, material)
    out = np.zeros((n, 3, 3))
    out[:, :2, :2] = rate.reshape(n, 2, 2)
    out[:, 2, 2] = rate_zz
    return out, dep


def _return_to_yield(sig, sig_zz, plastic_strain, material):
    """After a full RK4 step: where q = sqrt(3/2)|s| > Y = Y0 + H eps_p, scale the deviator back radially and
    add the consistent plastic strain, deps = (q - Y) / (3G + H), s <- (Y + H deps) / q s (then q = Y0 + H
    (eps_p + deps) exactly; H = 0: LAMMPS's (q - Y)/(3G)); the mean stress is left alone.  Returns
    (sig, sig_zz, eps_p)."""
    mat = material
    p = (sig[:, 0] + sig[:, 3] + sig_zz) / 3.0
    s_xx, s_xy, s_yx, s_yy, s_zz = sig[:, 0] - p, sig[:, 1], sig[:, 2], sig[:, 3] - p, sig_zz - p
    q = np.sqrt(1.5 * (s_xx * s_xx + s_xy * s_xy + s_yx * s_yx + s_yy * s_yy + s_zz * s_zz))
    yld = mat.yield_stress + mat.hardening * plastic_strain
    over = q > yld
    if not np.any(over):
        return sig, sig_zz, plastic_strain
    dep = np.where(over, (q - yld) / (3.0 * mat.shear + mat.hardening), 0.0)
    scale = np.where(over, (yld + mat.hardening * dep) / np.where(over, q, 1.0), 1.0)
    new = np.column_stack([p + scale * s_xx, scale * s_xy, scale * s_yx, p + scale * s_yy])
    return np.where(over[:, None], new, sig), np.where(over, p + scale * s_zz, sig_zz), plastic_strain + dep


def _axpy(y, a, dy):
    """The state tuple y + a dy."""
    return tuple(u + a * w for u, w in zip(y, dy))


@dataclass
class _Rates:
    """What one RK4 evaluation gives: ``dy`` the rates of the state tuple (x, v, sig, sig_zz, eps_p, esph) and
    the by-products that :class:`TlsphSystem` reports (forces, desph, rotated stress, det F, contact energy)."""

    dy: tuple
    f: np.ndarray
    desph: np.ndarray
    stress: np.ndarray
    det_f: np.ndarray
    contact_energy: float


def _poldec(f):
    """Polar decomposition F = R U of plane-strain deformation gradients (in-plane block f (N, 4), F_zz = 1) as
    LAMMPS's PolDec does it; returns the in-plane blocks of R and R U and their zz components.

    For det F > 0 the rotation has the closed form R = rot(theta) with (cos, sin) proportional to
    (F_xx + F_yy, F_yx - F_xy): what the SVD route (R = P Q^T from F = P S Q^T) gives up to roundoff; U = R^T F.
    Where det F <= 0 the SVD route is taken, with LAMMPS's repair of an improper R: the smallest of the three
    singular values (the z one, 1, included) is negated and R rebuilt as F Q S'^-1 Q^T, while U = Q S Q^T keeps
    the unflipped S (so R U is no longer F)."""
    n = f.shape[0]
    a, b, c, d = f[:, 0], f[:, 1], f[:, 2], f[:, 3]
    p = a + d
    q = c - b
    good = (a * d - b * c) > 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_norm = 1.0 / np.sqrt(p * p + q * q)
    cs, sn = p * inv_norm, q * inv_norm
    rot = np.column_stack([cs, -sn, sn, cs])
    rzz = np.ones(n)
    ustr = _mm(_tr(rot), f)
    if not np.all(good):
        k = np.flatnonzero(~good)
        fk = f[k].reshape(-1, 2, 2)
        pu, sv, qt = np.linalg.svd(fk)
        qm = np.swapaxes(qt, 1, 2)
        rk = pu @ qt
        improper = (rk[:, 0, 0] * rk[:, 1, 1] - rk[:, 0, 1] * rk[:, 1, 0]) < 0.0
        zmin = improper & (sv[:, 1] >= 1.0)  # the z singular value (1) is the smallest: it is the one negated
        flip2 = improper & ~zmin
        sf = sv.copy()
        sf[flip2, 1] *= -1.0
        with np.errstate(divide="ignore", invalid="ignore"):
            rk_fix = fk @ (qm * (1.0 / sf)[:, None, :]) @ qt
        rk = np.where(flip2[:, None, None], rk_fix, rk)
        rot[k] = rk.reshape(-1, 4)
        rzz[k] = np.where(zmin, -1.0, 1.0)
        ustr[k] = ((qm * sv[:, None, :]) @ qt).reshape(-1, 4)
    return rot, _mm(rot, ustr), rzz, rzz.copy()


class TlsphSystem:
    """A plane-strain TLSPH solid plus contact particles, stepped as LAMMPS steps them.

    After :meth:`setup` or :meth:`step`: ``x``, ``v`` (N, 2); ``energy`` (N,) internal energy esph;
    ``plastic_strain`` (N,); ``stress`` (N, 3, 3) rotated Cauchy stress (zero for contact particles);
    ``contact_energy``; ``kinetic_energy``; ``steps``; ``evaluations`` (force calls).  Also: ``total_energy``,
    ``det_f`` (N,) of the last evaluation, ``f`` and ``desph`` of the last evaluation, ``vest`` (the
    extrapolated velocities), ``x0`` (the reference positions), the partner arrays ``pi``, ``pj`` (i's partners
    j, sorted by i then j) with their float-rounded ``wf``, ``wfd``; :meth:`evaluate` (one force call without
    integration) and :meth:`deformation_gradient` for tests.  After a :class:`SolidStateError` the state is
    that of the middle of the failed step: do not step on.  :meth:`step` is LAMMPS's timestep, :meth:`rk4_step`
    classic RK4 on the ODE in the full state (the module docstring, "RK4"; it leaves ``vest`` = ``v``).
    """

    def __init__(self, positions, velocities, masses, volumes, radii, solid, material, dt, contact=None):
        self.x = np.array(positions, dtype=float, copy=True)
        self.v = np.array(velocities, dtype=float, copy=True)
        n = self.x.shape[0]
        if self.x.shape != (n, 2) or self.v.shape != (n, 2):
            raise ValueError("positions and velocities must be (N, 2)")
        self.m = np.array(masses, dtype=float).reshape(n)
        self.vol = np.array(volumes, dtype=float).reshape(n)
        self.rad = np.array(radii, dtype=float).reshape(n)
        self.solid = np.array(solid, dtype=bool).reshape(n)
        if np.any(self.m <= 0):
            raise ValueError("masses must be positive")
        self.material = material
        self.dt = float(dt)
        self.contact = contact
        self.n = n
        self.x0 = self.x.copy()
        self.vest = self.v.copy()
        self.f = np.zeros((n, 2))
        self.desph = np.zeros(n)
        self.energy = np.zeros(n)
        self.plastic_strain = np.zeros(n)
        # unrotated stress: in-plane block and zz (xz, yz stay exactly zero in plane strain)
        self._sig = np.zeros((n, 4))
        self._sig_zz = np.zeros(n)
        self.stress = np.zeros((n, 3, 3))
        self.det_f = np.ones(n)
        self.contact_energy = 0.0
        self.kinetic_energy = self._kinetic()
        self.steps = 0
        self.evaluations = 0
        self._partners_built = False
        self._rk4_k1 = None  # (state tuple, _Rates there): the rates of the last rk4_step's new state
        self._solid_idx = np.flatnonzero(self.solid)
        self._ball_idx = np.flatnonzero(~self.solid)

    # ------------------------------------------------------------------ setup
    def _build_partners(self):
        """Partner lists from the current (= reference) positions: solid pairs with r < r_i + r_j."""
        idx = self._solid_idx
        n = self.n
        pi = pj = np.zeros(0, dtype=np.int64)
        if idx.size > 1:
            from scipy.spatial import cKDTree  # imported here: scipy.spatial costs 0.4 s to import

            tree = cKDTree(self.x[idx])
            hmax = 2.0 * float(self.rad[idx].max())
            pairs = tree.query_pairs(hmax, output_type="ndarray")
            if pairs.size:
                a, b = idx[pairs[:, 0]], idx[pairs[:, 1]]
                d = self.x[a] - self.x[b]
                r = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])
                keep = r < self.rad[a] + self.rad[b]
                a, b = a[keep], b[keep]
                pi = np.concatenate([a, b])
                pj = np.concatenate([b, a])
        order = np.lexsort((pj, pi))
        pi, pj = pi[order], pj[order]
        self.pi, self.pj = pi, pj
        d = self.x[pi] - self.x[pj]
        r = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])
        h = self.rad[pi] + self.rad[pj]
        wf, wfd = spiky_kernel_2d(h, r)
        # stored as C float by fix SMD_TLSPH_NEIGHBORS, promoted back to double on use
        self.wf = wf.astype(np.float32).astype(np.float64)
        self.wfd = wfd.astype(np.float32).astype(np.float64)
        self.h = h
        self.npartner = np.bincount(pi, minlength=n)
        # constant per-pair quantities (reference configuration)
        dx0 = self.x0[pj] - self.x0[pi]
        self.dx0 = dx0
        self.r0sq = dx0[:, 0] * dx0[:, 0] + dx0[:, 1] * dx0[:, 1]
        self.r0 = np.sqrt(self.r0sq)
        c = self.wfd / self.r0
        self.g = c[:, None] * dx0
        self.volj = self.vol[pj]
        self.voli = self.vol[pi]
        # shape matrix B_i = -sum V_j g X^T and its SVD pseudo-inverse
        g, volj = self.g, self.volj
        self._gx, self._gy = g[:, 0].copy(), g[:, 1].copy()
        self._dx0x, self._dx0y = dx0[:, 0].copy(), dx0[:, 1].copy()
        kt = np.array([volj * (-g[:, a] * dx0[:, b]) for a in range(2) for b in range(2)]).T
        self.kinv = _pinv_svd(_owner_sum(pi, list(kt.T), n))
        h = self.h
        self._vv = -self.voli * volj
        self._mm_ij = self.m[pi] * self.m[pj]
        self._h01 = 0.1 * h
        self._h001 = 1.0e-2 * h
        self._hg_den = self.r0sq + 0.01 * h * h
        self._hs_fac = -self.voli * volj * self.wf * self.material.youngs
        self._partners_built = True

    def setup(self) -> None:
        """What LAMMPS's run setup does: contact forces; zero solid forces the first time; partner lists."""
        self.f[:] = 0.0
        self.desph[:] = 0.0
        if self._partners_built:
            # a later run in the same LAMMPS session: the pair style computes normally at setup
            self._solid_forces()
        self._contact_forces()
        self.evaluations += 1
        if not self._partners_built:
            self._build_partners()
        self.kinetic_energy = self._kinetic()

    # ------------------------------------------------------------------ forces
    def _contact_forces(self):
        self.contact_energy = self._contact_into(self.x, self.f)

    def _contact_into(self, x, f) -> float:
        """Adds the contact forces at positions ``x`` to ``f`` (in place); returns the contact energy."""
        c = self.contact
        if c is None or self._ball_idx.size == 0 or self._solid_idx.size == 0:
            return 0.0
        a = c.stiffness / 2.5
        rc = c.cutoff
        sol = self._solid_idx
        xs = x[sol]
        energy = 0.0
        chunk = max(1, 2_000_000 // max(1, sol.size))
        for k0 in range(0, self._ball_idx.size, chunk):
            balls = self._ball_idx[k0:k0 + chunk]
            d = xs[None, :, :] - x[balls][:, None, :]  # solid minus ball
            rsq = d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1]
            bi, si = np.nonzero(rsq < rc * rc)
            if bi.size == 0:
                continue
            dd = d[bi, si]
            r = np.sqrt(rsq[bi, si])
            gap = rc - r
            fpair = a * (2.5 * gap ** 1.5) / r
            fv = dd * fpair[:, None]
            n = self.n
            s_glob = sol[si]
            b_glob = balls[bi]
            for ax in range(2):
                f[:, ax] += np.bincount(s_glob, fv[:, ax], n) - np.bincount(b_glob, fv[:, ax], n)
            energy += float(np.sum(a * gap ** 2.5))
        return energy

    def _kinematics(self, x=None, v=None):
        """PreCompute: per-pair separations and, per particle, F (= R U), R, F^-1, det F and d = R^T D R, from the
        positions ``x`` and velocities ``v`` (by default the current x and the extrapolated velocities vest)."""
        n = self.n
        pi, pj = self.pi, self.pj
        x = self.x if x is None else x
        v = self.vest if v is None else v
        xx, xy = x[:, 0].copy(), x[:, 1].copy()
        vx, vy = v[:, 0].copy(), v[:, 1].copy()
        dxx = xx.take(pj) - xx.take(pi)
        dxy = xy.take(pj) - xy.take(pi)
        dvx = vx.take(pj) - vx.take(pi)
        dvy = vy.take(pj) - vy.take(pi)
        gx, gy, volj = self._gx, self._gy, self.volj
        ux = dxx - self._dx0x
        uy = dxy - self._dx0y
        cols = [volj * (-dvx * gx), volj * (-dvx * gy), volj * (-dvy * gx), volj * (-dvy * gy),
                volj * (-ux * gx), volj * (-ux * gy), volj * (-uy * gx), volj * (-uy * gy)]
        sums = _owner_sum(pi, cols, n)
        kinv = self.kinv
        fdot = _mm(sums[:, 0:4], kinv)
        fsum = _mm(sums[:, 4:8], kinv)
        fsum[:, 0] += 1.0
        fsum[:, 3] += 1.0
        rot, fincr, rzz, fzz = _poldec(fsum)
        det2 = fincr[:, 0] * fincr[:, 3] - fincr[:, 1] * fincr[:, 2]
        detf = det2 * fzz
        with np.errstate(divide="ignore", invalid="ignore"):
            idet = 1.0 / det2
        inv = np.column_stack([fincr[:, 3] * idet, -fincr[:, 1] * idet, -fincr[:, 2] * idet, fincr[:, 0] * idet])
        lvel = _mm(fdot, inv)
        # D = (L + L^T)/2 (its diagonal is L's exactly: 0.5 (a + a) = a in floating point)
        dsym = np.column_stack([lvel[:, 0], 0.5 * (lvel[:, 1] + lvel[:, 2]), 0.5 * (lvel[:, 2] + lvel[:, 1]),
                                lvel[:, 3]])
        dmat = _mm(_mm(_tr(rot), dsym), rot)
        return dict(dxx=dxx, dxy=dxy, dvx=dvx, dvy=dvy, fdot=fdot, fincr=fincr, fzz=fzz, rot=rot, rzz=rzz,
                    inv=inv, detf=detf, d=dmat)

    def deformation_gradient(self):
        """(F, Fdot) (N, 3, 3) that the next force evaluation would use, from the current x and extrapolated
        velocities ``vest`` (F after its polar recombination R U; identity / zero for contact particles)."""
        if not self._partners_built:
            raise RuntimeError("call setup() first: the partner lists are built there")
        kin = self._kinematics()
        f3 = np.zeros((self.n, 3, 3))
        f3[:, :2, :2] = kin["fincr"].reshape(-1, 2, 2)
        f3[:, 2, 2] = kin["fzz"]
        fd3 = np.zeros((self.n, 3, 3))
        fd3[:, :2, :2] = kin["fdot"].reshape(-1, 2, 2)
        f3[~self.solid] = np.eye(3)
        fd3[~self.solid] = 0.0
        return f3, fd3

    def evaluate(self) -> None:
        """One force evaluation from the current x and ``vest`` (what a pair-style call does after the first):
        sets ``f`` and ``desph`` and advances the stress state; ``x``, ``v`` and ``energy`` are left alone."""
        if not self._partners_built:
            raise RuntimeError("call setup() first: the partner lists are built there")
        self.f = np.zeros((self.n, 2))
        self.desph = np.zeros(self.n)
        if self._solid_idx.size:
            self._solid_forces()
        self._contact_forces()
        self.evaluations += 1

    def _check_partners(self, step):
        bad = self.solid & (self.npartner == 0)
        if np.any(bad):
            ids = np.flatnonzero(bad) + 1
            raise SolidStateError(f"solid particle(s) {_ids(ids)} without partners (step {step}); LAMMPS would "
                                  f"delete them", int(ids[0]), 1.0, step)

    def _check_det_f(self, detf, step):
        out = self.solid & ~((detf >= DETF_MIN) & (detf <= DETF_MAX))
        if np.any(out):
            ids = np.flatnonzero(out)
            k = int(ids[0])
            raise SolidStateError(
                f"solid particle {k + 1}: det F = {float(detf[k])!r} outside [{DETF_MIN}, {DETF_MAX}] at step {step}"
                f" (LAMMPS would delete it and go on; all out of range: {_ids(ids + 1)})", k + 1, float(detf[k]), step)

    def _solid_forces(self):
        """Pair style smd/tlsph after its first call: PreCompute, AssembleStress, ComputeForces."""
        mat = self.material
        dt = self.dt
        sol = self.solid
        step = self.steps + 1
        self._check_partners(step)

        # --- PreCompute: F, Fdot, polar decomposition, d in the unrotated frame
        kin = self._kinematics()
        detf = kin["detf"]
        self._check_det_f(detf, step)
        self.det_f = np.where(sol, detf, 1.0)

        # --- AssembleStress: linear EOS + linear plastic strength, in the unrotated frame
        new, new_zz, dep = _stress_update(self._sig, self._sig_zz, kin["d"], 0.0, self.plastic_strain, mat, dt)
        keep = sol.astype(float)
        self._sig = new * keep[:, None]
        self._sig_zz = new_zz * keep
        self.plastic_strain = self.plastic_strain + dep * keep
        self.stress, acc = self._pair_forces(kin, self._sig, self._sig_zz, self.plastic_strain)
        self.f += acc[:, 0:2]
        self.desph += acc[:, 2]

    def _pair_forces(self, kin, sig, sig_zz, ep):
        """ComputeForces from the kinematics ``kin`` of :meth:`_kinematics`, the unrotated stress (``sig`` (N, 4),
        ``sig_zz``) and the plastic strain ``ep`` (the hourglass form's switch).  Returns (the rotated Cauchy
        stress (N, 3, 3), the per-particle sums (N, 3) of the pair forces fx, fy and the power de)."""
        mat = self.material
        n = self.n
        pi, pj = self.pi, self.pj
        keep = self.solid.astype(float)
        dxx, dxy, dvx, dvy = kin["dxx"], kin["dxy"], kin["dvx"], kin["dvy"]
        fincr, rot, rzz, inv, detf = kin["fincr"], kin["rot"], kin["rzz"], kin["inv"], kin["detf"]
        gx, gy, x0x, x0y = self._gx, self._gy, self._dx0x, self._dx0y
        kinv = self.kinv
        t2 = _mm(_mm(rot, sig), _tr(rot))
        tzz = rzz * sig_zz * rzz
        t2 *= keep[:, None]
        stress = np.zeros((n, 3, 3))
        stress[:, 0, 0] = t2[:, 0]
        stress[:, 0, 1] = t2[:, 1]
        stress[:, 1, 0] = t2[:, 2]
        stress[:, 1, 1] = t2[:, 3]
        stress[:, 2, 2] = tzz * keep
        pk1 = _mm(_mm(detf[:, None] * t2, _tr(inv)), kinv)
        pk1 *= keep[:, None]

        # --- ComputeForces: stress, artificial viscosity, hourglass control
        r = np.sqrt(dxx * dxx + dxy * dxy)
        a = pk1.take(pj, axis=0) + pk1.take(pi, axis=0)
        vv = self._vv
        a *= vv[:, None]
        fx = a[:, 0] * gx + a[:, 1] * gy
        fy = a[:, 2] * gx + a[:, 3] * gy
        c0 = mat.signal_velocity
        rh1 = r + self._h01
        rh2 = r + self._h001
        dvdr = (dxx * dvx + dxy * dvy) / rh1
        lim = 0.01 * c0
        big = np.abs(dvdr) > lim
        if np.any(big):
            dvdr = np.where(big, lim * np.copysign(1.0, dvdr), dvdr)
        mu = self.h * dvdr / rh1
        visc = (-mat.q1 * c0 * mu + mat.q2 * mu * mu) / mat.density
        sv = self._mm_ij * visc * self.wfd
        fx += (sv * dxx) / rh2
        fy += (sv * dxy) / rh2
        fm = fincr.take(pi, axis=0) + fincr.take(pj, axis=0)
        fm *= 0.5
        gamx = (fm[:, 0] * x0x + fm[:, 1] * x0y) - dxx
        gamy = (fm[:, 2] * x0x + fm[:, 3] * x0y) - dxy
        gdx = gamx * dxx + gamy * dxy
        viscous = np.maximum(ep.take(pi), ep.take(pj)) > HOURGLASS_PLASTIC_SWITCH
        # stiffness form (elastic pairs)
        glim = 0.1 * r
        clip = np.abs(gdx) > glim
        gcl = np.where(clip, glim * np.copysign(1.0, gdx), gdx) if np.any(clip) else gdx
        delta = 0.5 * gcl / rh1
        hs = mat.hourglass * delta / self._hg_den
        hs = hs * self._hs_fac
        hsr = hs / rh2
        hx = hsr * dxx
        hy = hsr * dxy
        if np.any(viscous):
            k = np.flatnonzero(viscous)
            hg_err = np.sqrt(gamx[k] * gamx[k] + gamy[k] * gamy[k]) / self.r0[k]
            act = (dvdr[k] * gdx[k]) < 0.0
            hv = -np.maximum(hg_err, 0.05) * mat.hourglass * c0 * mu[k] / mat.density
            hv = np.where(act, hv, 0.0)
            svh = self._mm_ij[k] * hv * self.wfd[k]
            hx[k] = (svh * dxx[k]) / rh2[k]
            hy[k] = (svh * dxy[k]) / rh2[k]
        fx += hx
        fy += hy
        de = 0.5 * (fx * dvx + fy * dvy)
        acc = _owner_sum(pi, [fx, fy, de], n)
        return stress, acc

    # --------------------------------------------------------------- stepping
    def _kinetic(self):
        return float(0.5 * np.sum(self.m * (self.v[:, 0] ** 2 + self.v[:, 1] ** 2)))

    def step(self) -> None:
        """One LAMMPS timestep (fix smd/integrate_tlsph on the solid, fix nve on the contact particles)."""
        if not self._partners_built:
            self.setup()
        dtfm = (0.5 * self.dt) / self.m
        sol = self.solid[:, None]
        self.v = self.v + dtfm[:, None] * self.f
        self.vest = np.where(sol, self.v + dtfm[:, None] * self.f, self.vest)
        self.x = self.x + self.dt * self.v
        self.evaluate()
        self.v = self.v + dtfm[:, None] * self.f
        self.energy = self.energy + np.where(self.solid, self.dt * self.desph, 0.0)
        self.steps += 1
        self.kinetic_energy = self._kinetic()

    # ------------------------------------------------------------ RK4 (ODE)
    def _state(self):
        return (self.x, self.v, self._sig, self._sig_zz, self.plastic_strain, self.energy)

    def _rates(self, y, step) -> _Rates:
        """dy/dt at the state y = (x, v, sig, sig_zz, eps_p, esph): the Verlet path's forces with v in place of
        v~ and the state's stress (not advanced), the continuum stress rate, and the pair power as desph."""
        x, v, sig, sig_zz, ep, _ = y
        n = self.n
        f = np.zeros((n, 2))
        desph = np.zeros(n)
        sig_rate, zz_rate, ep_rate = np.zeros((n, 4)), np.zeros(n), np.zeros(n)
        stress, det_f = np.zeros((n, 3, 3)), np.ones(n)
        if self._solid_idx.size:
            self._check_partners(step)
            kin = self._kinematics(x, v)
            self._check_det_f(kin["detf"], step)
            det_f = np.where(self.solid, kin["detf"], 1.0)
            stress, acc = self._pair_forces(kin, sig, sig_zz, ep)
            keep = self.solid.astype(float)
            f += acc[:, 0:2]
            desph = acc[:, 2] * keep
            rate, rate_zz, dep = _stress_rate(sig, sig_zz, kin["d"], 0.0, ep, self.material)
            sig_rate, zz_rate, ep_rate = rate * keep[:, None], rate_zz * keep, dep * keep
        ce = self._contact_into(x, f)
        self.evaluations += 1
        return _Rates((v, f / self.m[:, None], sig_rate, zz_rate, ep_rate, desph), f, desph, stress, det_f, ce)

    def rk4_step(self) -> None:
        """One classic RK4 step of the ODE in the full state (see the module docstring, "RK4"), followed by the
        return of any deviator outside the yield surface.  Four rate evaluations a step: the rates at the new
        state are kept as the next step's first stage (and give ``f``, ``desph``, ``stress``, ``det_f`` and
        ``contact_energy``).  A :class:`SolidStateError` in any stage leaves the state at the start of the step."""
        if not self._partners_built:
            self.setup()
        step = self.steps + 1
        dt = self.dt
        y = self._state()
        cached = self._rk4_k1
        if cached is not None and all(a is b for a, b in zip(cached[0], y)):
            k1 = cached[1]
        else:
            k1 = self._rates(y, step)
        k2 = self._rates(_axpy(y, 0.5 * dt, k1.dy), step)
        k3 = self._rates(_axpy(y, 0.5 * dt, k2.dy), step)
        k4 = self._rates(_axpy(y, dt, k3.dy), step)
        sixth = dt / 6.0
        x, v, sig, sig_zz, ep, e = (u + sixth * (a + 2.0 * (b + c) + d)
                                    for u, a, b, c, d in zip(y, k1.dy, k2.dy, k3.dy, k4.dy))
        sig, sig_zz, ep = _return_to_yield(sig, sig_zz, ep, self.material)
        new = (x, v, sig, sig_zz, ep, e)
        r = self._rates(new, step)
        self.x, self.v, self._sig, self._sig_zz, self.plastic_strain, self.energy = new
        self.vest = self.v
        self.f, self.desph, self.stress, self.det_f = r.f, r.desph, r.stress, r.det_f
        self.contact_energy = r.contact_energy
        self._rk4_k1 = (new, r)
        self.steps += 1
        self.kinetic_energy = self._kinetic()

    @property
    def total_energy(self) -> float:
        return self.kinetic_energy + self.contact_energy + float(np.sum(self.energy))
