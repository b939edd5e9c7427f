"""Heat conduction of a sinusoidal temperature in smooth particles at rest on a square lattice: exact decay rates.

A 2D square lattice of spacing a (volume per particle V = a^2 = m/rho), at rest
with uniform density, carries e(x) = e0 + A sin(k x).  Both heat-flux forms of
:mod:`twoview.physics.spam` are then linear in e and translation invariant on
the lattice, so sin(k x) is an eigenvector and its amplitude decays as exp(-lambda t):

* continuum: lambda = D k^2 for the "lammps" form (e_dot = D lap e), kappa k^2 / (rho c)
  for Hoover's (rho c T_dot = kappa lap T, T = e/c) (:func:`continuum_rate`);
* the discrete system (:func:`lattice_rate`), with f(r) = -(1/r) dw/dr >= 0 of Lucy's kernel and the
  lattice vectors d != 0 with |d| < h:

      lammps:  lambda = D * 2 V sum_d (1 - cos k d_x) f(|d|)                     (-> D k^2)
      hoover:  lambda = kappa g^2 / (rho c),   g = V sum_d sin(k d_x) d_x f(|d|)   (-> k)

  Hoover's g is the SPH gradient's eigenvalue (grad sin = g cos), applied twice: the gradient of T, then the
  divergence of Q; the lammps form is one second-derivative sum.

Expanding the cosine and sine in k d_x gives lambda / lambda_continuum = M2^p (1 - C (k h)^2 + O((k h)^4)),
p = 1 (lammps) or 2 (hoover), where M2 = V sum_d d_x^2 f is the lattice's second moment of the kernel (1 in the
continuum, :func:`second_moment`) and C follows from the kernel's fourth moment V sum d_x^4 f -> (3/2) <r^2>,
<r^2> = integral r^2 w d^2x = 5 h^2 / 28 for Lucy's 2D weight:  C = (3/2)(5/28)/12 = 5/224 (lammps) and
2 (3/2)(5/28)/6 = 5/56 (hoover, twice the wide gradient stencil's error).  The next orders, +(5/48)(kh)^4/360
and +(a^2 + 2b)(kh)^4 with a = 15/336, b = 5/5760, both reduce the error.

A time integrator turns lambda into a per-step amplification G(lambda dt) of the amplitude
(:func:`amplification`): RK4's 1 - z + z^2/2 - z^3/6 + z^4/24, and for fix sph's scheme (integrator "verlet":
e is kicked by half steps whose rates are those of the previous half step) 1 - z, after a first step of
(1 - z/2)^2.  The rate a fit of log amplitude against time measures over frames after the first step is
-ln G / dt (:func:`observed_rate`).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from .kernels import lucy_fscalar

FORMS = ("lammps", "hoover")
SMOOTHING_COEFFICIENT = {"lammps": 5.0 / 224.0, "hoover": 5.0 / 56.0}
MOMENT_POWER = {"lammps": 1, "hoover": 2}
RK4_REAL_STABILITY = 2.785293563405282  # RK4's stability interval on the negative real axis: |G(-z)| = 1


def _form(form: str) -> str:
    if form not in FORMS:
        raise InputError(f"unknown heat-flux form {form!r}; accepted: {', '.join(FORMS)}")
    return form


def continuum_rate(form: str, k: float, conductivity: float, rho: float, heat_capacity: float = 1.0) -> float:
    """The continuum decay rate of sin(k x): D k^2 (lammps) or kappa k^2 / (rho c) (hoover)."""
    if _form(form) == "lammps":
        return conductivity * k * k
    return conductivity * k * k / (rho * heat_capacity)


def lattice_offsets(h: float, spacing: float = 1.0) -> np.ndarray:
    """Lattice vectors d = spacing (p, q) with 0 < |d| < h, (M, 2)."""
    n = int(math.floor(h / spacing)) + 1
    p, q = np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1), indexing="ij")
    d = spacing * np.column_stack([p.ravel(), q.ravel()]).astype(float)
    r = np.hypot(d[:, 0], d[:, 1])
    return d[(r > 0) & (r < h)]


def _f(d: np.ndarray, h: float) -> np.ndarray:
    return lucy_fscalar(np.hypot(d[:, 0], d[:, 1]), h, 2)


def lattice_symbols(k, h: float, spacing: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """(L(k), g(k)) for wavevectors k (K, 2): the second-derivative sum 2 V sum_d (1 - cos k.d) f and the gradient
    sum g = V sum_d sin(k.d) d f (K, 2); the lammps rate is D L, Hoover's kappa |g|^2 / (rho c)."""
    k = np.atleast_2d(np.asarray(k, float))
    d = lattice_offsets(h, spacing)
    vf = spacing * spacing * _f(d, h)
    phase = k @ d.T  # (K, M)
    lap = 2.0 * (1.0 - np.cos(phase)) @ vf
    grad = (np.sin(phase) * vf) @ d
    return lap, grad


def lattice_rate(form: str, k: float, h: float, conductivity: float, rho: float, heat_capacity: float = 1.0,
                 spacing: float = 1.0) -> float:
    """The exact decay rate of sin(k x) on the lattice (see the module docstring)."""
    lap, grad = lattice_symbols([[k, 0.0]], h, spacing)
    if _form(form) == "lammps":
        return float(conductivity * lap[0])
    return float(conductivity * grad[0, 0] ** 2 / (rho * heat_capacity))


def second_moment(h: float, spacing: float = 1.0) -> float:
    """M2 = V sum_d d_x^2 f(|d|): the lattice's second moment of Lucy's kernel, 1 for the continuum integral."""
    d = lattice_offsets(h, spacing)
    return float(spacing * spacing * np.sum(d[:, 0] ** 2 * _f(d, h)))


def lattice_factor(form: str, h: float, spacing: float = 1.0) -> float:
    """M2^p: the limit k -> 0 of lattice rate / continuum rate (p = 1 lammps, 2 hoover)."""
    return second_moment(h, spacing) ** MOMENT_POWER[_form(form)]


def smoothed_ratio(form: str, kh: float) -> float:
    """The rate of the kernel-smoothed continuum operator (particle spacing -> 0 at fixed k h) over the exact rate.

    lammps: (2/k^2) integral (1 - J0(k r)) f 2 pi r dr; hoover: (integral 2 pi J1(k r) r^2 f dr / k)^2, f of
    Lucy's kernel; the lattice sums of :func:`lattice_symbols` are their quadratures on the lattice."""
    from scipy.integrate import quad
    from scipy.special import j0, j1

    h, k = 1.0, float(kh)
    f = lambda r: float(lucy_fscalar(r, h, 2))  # noqa: E731
    if _form(form) == "lammps":
        val = quad(lambda r: 2.0 * math.pi * r * (1.0 - j0(k * r)) * f(r), 0.0, h, epsabs=0, epsrel=1e-13)[0]
        return 2.0 * val / (k * k)
    g = quad(lambda r: 2.0 * math.pi * r * r * j1(k * r) * f(r), 0.0, h, epsabs=0, epsrel=1e-13)[0]
    return (g / k) ** 2


def amplification(integrator: str, z: float) -> float:
    """Per-step amplification of an amplitude decaying at rate lambda, z = lambda dt (after the first step)."""
    if integrator == "rk4":
        return 1.0 - z + z * z / 2.0 - z**3 / 6.0 + z**4 / 24.0
    if integrator == "verlet":
        return 1.0 - z
    raise InputError(f"unknown integrator {integrator!r}; accepted: rk4, verlet")


def amplitude_factors(integrator: str, rate: float, dt: float, steps) -> np.ndarray:
    """a_n / a_0 after each of ``steps`` (array of step numbers): G^n for RK4; for fix sph's scheme
    (1 - z/2)^2 (1 - z)^(n - 1) for n >= 1, its first half-kick using the rate at e_0."""
    n = np.asarray(steps, float)
    z = rate * dt
    if integrator == "verlet":
        return np.where(n > 0, (1.0 - 0.5 * z) ** 2 * (1.0 - z) ** np.maximum(n - 1.0, 0.0), 1.0)
    return amplification(integrator, z) ** n


def observed_rate(integrator: str, rate: float, dt: float) -> float:
    """-ln G(rate dt) / dt: the decay rate that ``integrator`` at ``dt`` shows for a true rate ``rate``."""
    g = amplification(integrator, rate * dt)
    if not g > 0:
        raise InputError(f"dt = {dt:g} is too large for a decay rate {rate:.4g} with {integrator}: the amplitude's "
                         f"factor per step is {g:.3g}, not in (0, 1)")
    return -math.log(g) / dt


def largest_rate(form: str, h: float, conductivity: float, rho: float, heat_capacity: float = 1.0,
                 spacing: float = 1.0, points: int = 129) -> float:
    """The largest decay rate of any lattice mode (on a points x points grid of the Brillouin zone's quarter)."""
    q = np.linspace(0.0, math.pi / spacing, points)
    kx, ky = np.meshgrid(q, q, indexing="ij")
    lap, grad = lattice_symbols(np.column_stack([kx.ravel(), ky.ravel()]), h, spacing)
    if _form(form) == "lammps":
        return float(conductivity * lap.max())
    return float(conductivity * np.max(np.sum(grad * grad, axis=1)) / (rho * heat_capacity))


def largest_stable_dt(form: str, integrator: str, h: float, conductivity: float, rho: float,
                      heat_capacity: float = 1.0, spacing: float = 1.0) -> float:
    """dt at which the fastest lattice mode leaves the integrator's stability interval: 2 / lambda_max for fix
    sph's scheme (G = 1 - z), 2.7853 / lambda_max for RK4."""
    lam = largest_rate(form, h, conductivity, rho, heat_capacity, spacing)
    limit = {"verlet": 2.0, "rk4": RK4_REAL_STABILITY}
    if integrator not in limit:
        raise InputError(f"unknown integrator {integrator!r}; accepted: rk4, verlet")
    return limit[integrator] / lam
