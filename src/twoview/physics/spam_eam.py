"""SPAM with P = rho^3 - rho^2 as an embedded-atom potential, and Hoover's surface energy as a spline MEAM.

P/rho^2 = rho - 1, so the SPAM motion equation
v_dot_i = -m sum_j [(rho_i - 1) + (rho_j - 1)] grad_i w_ij is  m v_dot_i = -dU/dx_i  with
U = m sum_k (rho_k - 1)^2 / 2,  rho_k = m w(0) + sum_{j != k} m w_kj.  In EAM form the density
function is f(r) = m w(r) and the embedding energy F(rho_bar) = m (rho_bar + m w(0) - 1)^2 / 2, with no
pair term (EAM's density leaves out the self term, hence the shift by m w(0)).  Along the adiabat
e = (rho - 1)^2/2, U equals the internal energy sum m e, so LAMMPS's pe is SPAM's internal energy.

The surface energy kappa sum_i |G_i|^2 of section VI (G_i = grad_i rho_i = sum_j m w'(r_ij) e_ij, one mass m,
e_ij the unit vector from j to i; physics.surface_tension) is a two- plus three-body sum,

    |G_i|^2 = sum_j m^2 w'(r_ij)^2 + 2 sum_{j<k} m^2 w'(r_ij) w'(r_ik) cos theta_jik,

which is the spline-MEAM energy of LAMMPS's pair_style meam/spline (Lenosky et al. 2000; LAMMPS's
src/MANYBODY/pair_meam_spline.cpp): E_i = sum_{j<i} phi(r_ij) + U(n_i) - U(0) with
n_i = sum_j rho(r_ij) + sum_{j<k} f(r_ij) f(r_ik) g(cos theta_jik).  Taking phi = 2 kappa m^2 w'^2, rho = 0,
U(n) = 2 kappa n, f = m w' and g(c) = c gives kappa |G_i|^2 atom by atom.  LAMMPS evaluates each function as a
clamped cubic spline on uniform knots, extrapolated linearly with the end slopes.  Lucy's w' is a cubic in r,
so f is exact with two knots (the values 0, 0 and the end slopes m w''(0), 0); U and g are linear, exact with
two; only phi = 2 kappa m^2 w'^2, of degree 6, is interpolated: with K knots its error falls as (h/K)^4.
"""

from __future__ import annotations

import numpy as np

from .kernels import kernel_self, kernel_w, lucy_constant, lucy_dwdr


def density_function(r, h: float, mass: float) -> np.ndarray:
    r = np.asarray(r)
    return mass * kernel_w("lucy", r * r, h, 2)


def embedding(rho_bar, h: float, mass: float) -> np.ndarray:
    w0 = kernel_self("lucy", h, 2)
    return 0.5 * mass * (np.asarray(rho_bar) + mass * w0 - 1.0) ** 2


def setfl_text(h: float, mass: float, rho_max: float, nrho: int = 20001, nr: int = 6001, title: str = "") -> str:
    """An eam/alloy setfl file for one element: F on nrho points of [0, rho_max], f on nr points of [0, h],
    and r*phi = 0."""
    drho, dr = rho_max / (nrho - 1), h / (nr - 1)
    f_rho = embedding(np.arange(nrho) * drho, h, mass)
    f_r = density_function(np.arange(nr) * dr, h, mass)

    def block(a):
        return "\n".join(" ".join(repr(float(v)) for v in a[k:k + 5]) for k in range(0, len(a), 5))

    return "\n".join([f"# {title}", "# SPAM with P = rho^3 - rho^2 as EAM: F(rho) = m (rho + m w0 - 1)^2/2, f = m w",
                      "# pair term zero", "1 X", f"{nrho} {drho!r} {nr} {dr!r} {float(h)!r}",
                      f"1 {float(mass)!r} 0.0 none", block(f_rho), block(f_r), block(np.zeros(nr))]) + "\n"


def surface_phi(r, h: float, mass: float, kappa: float) -> np.ndarray:
    """The pair part of kappa |G_i|^2 in meam/spline's form: phi(r) = 2 kappa m^2 w'(r)^2 (zero beyond h)."""
    return 2.0 * kappa * mass * mass * lucy_dwdr(np.asarray(r, float), h, 2) ** 2


def meam_spline_text(h: float, mass: float, kappa: float, knots: int = 5001, title: str = "") -> str:
    """A meam/spline file (new format, one element X) for kappa sum_i |grad_i rho_i|^2 with Lucy's 2D weight."""
    if knots < 2:
        raise ValueError(f"a spline needs at least 2 knots, not {knots}")
    c = lucy_constant(h, 2)

    def spline(xs, ys, d0, dn):
        rows = "\n".join(f"{float(a)!r} {float(b)!r} 0.0" for a, b in zip(xs, ys))
        return f"spline3eq\n{len(xs)}\n{float(d0)!r} {float(dn)!r}\n{rows}"

    r = np.linspace(0.0, h, knots)
    phi = surface_phi(r, h, mass, kappa)
    phi[-1] = 0.0  # w'(h) = 0 exactly
    two = np.array([0.0, h])
    blocks = [
        spline(r, phi, 0.0, 0.0),  # d(phi)/dr = 4 kappa m^2 w' w'' vanishes at 0 (w' = 0) and at h (w' = w'' = 0)
        spline(two, [0.0, 0.0], 0.0, 0.0),  # rho = 0: no pair density
        spline([0.0, 1.0], [0.0, 2.0 * kappa], 2.0 * kappa, 2.0 * kappa),  # U(n) = 2 kappa n
        spline(two, [0.0, 0.0], -12.0 * c * mass / (h * h), 0.0),  # f = m w', a cubic: w''(0) = -12 C / h^2
        spline([-1.0, 1.0], [-1.0, 1.0], 1.0, 1.0),  # g(cos) = cos
    ]
    head = [f"# {title} surface energy kappa sum |grad rho|^2, kappa = {float(kappa)!r}, m = {float(mass)!r}, "
            f"h = {float(h)!r}", "meam/spline 1 X"]
    return "\n".join(head + blocks) + "\n"
