"""Exact solutions for the elastic-plastic smooth-particle solid (Hoover 2007, section VII): moduli, wave speeds and
uniaxial strain of a hypoelastic, perfectly plastic von Mises material.

Moduli (:func:`elastic_constants`).  From Young's modulus E and Poisson's ratio nu, the three-dimensional constants
(a two-dimensional solid is taken in plane strain, D_zz = 0, so it uses them unchanged):
lambda = E nu / ((1 + nu)(1 - 2 nu)), G = E / (2 (1 + nu)), K = E / (3 (1 - 2 nu)), and the P-wave (uniaxial
strain) modulus M = lambda + 2 G = K + 4 G / 3.

Wave speeds (:func:`wave_speeds`).  Linearised about the stress-free state of density rho, a longitudinal plane
wave travels at c_p = sqrt(M / rho) and a transverse one at c_s = sqrt(G / rho).

Uniaxial strain (:func:`uniaxial_strain_stress`, :func:`yield_point`).  The Lagrangian velocity field
v_x = rate X, held fixed on each material point, stretches every line along x by lambda(t) = 1 + rate t; the rate
of deformation is D = diag(d, 0, 0), d = rate / (1 + rate t), with no spin (so the Jaumann rate is the material
rate), and the logarithmic strain eps = Int d dt = ln(1 + rate t).  Stresses are Cauchy, positive in tension.

* Hypoelastic law: d sigma / dt = lambda tr(D) I + 2 G D, so while elastic sxx = M eps, syy = szz = lambda eps =
  (K - 2G/3) eps.  The pressure part is -p = K eps throughout (plastic flow is isochoric); the deviator is
  s = (2 G eps) diag(2/3, -1/3, -1/3), whose von Mises equivalent sqrt(3/2)|s| = 2 G |eps|.
* Yield when 2 G |eps| = Y: eps_y = Y / (2 G) (log strain), at 1 + rate t_y = exp(sign(rate) eps_y), with
  sxx = M sign(rate) eps_y (compression: sxx = -(K + 4G/3) Y / (2G)).
* Beyond, perfect plasticity holds the deviator on the yield surface, s = Y sign(eps) diag(2/3, -1/3, -1/3), so
  sxx = K eps + (2/3) Y sign(eps), syy = szz = K eps - (1/3) Y sign(eps), seq = Y.
* Plastic strain.  The whole deviatoric rate d_dev = d diag(2/3, -1/3, -1/3) (|d_dev| = sqrt(2/3) |d|) is plastic,
  D^p = d_dev, and the equivalent plastic strain rate sqrt(2/3 D^p : D^p) = (2/3) |d|.  The radial return of
  LAMMPS's smd model gives the same: per step the trial deviator s + 2 G dt d_dev, parallel to s, has
  J2_trial = sqrt(3/2)|s + 2 G dt d_dev| = Y + 2 G |d| dt, and the increment (J2_trial - Y) / (3 G) = (2/3)|d| dt.
  Summed: ep = (2/3) (|eps| - eps_y) after yield, 0 before (checked by this derivation; the sum is exact in the
  limit dt -> 0, the first yielding step of a discrete run overshooting by at most one increment).
"""

from __future__ import annotations

import numpy as np


def elastic_constants(youngs: float, poisson: float) -> dict:
    """``lame_lambda``, ``shear`` G, ``bulk`` K and ``m_modulus`` M = K + 4G/3 from Young's modulus E > 0 and
    Poisson's ratio -1 < nu < 1/2 (3D isotropic formulas, which plane strain uses)."""
    e, nu = float(youngs), float(poisson)
    if not (e > 0 and -1.0 < nu < 0.5):
        raise ValueError(f"need youngs > 0 and -1 < poisson < 1/2, got {youngs!r}, {poisson!r}")
    lam = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    g = e / (2.0 * (1.0 + nu))
    k = e / (3.0 * (1.0 - 2.0 * nu))
    return {"lame_lambda": lam, "shear": g, "bulk": k, "m_modulus": k + 4.0 * g / 3.0}


def wave_speeds(youngs: float, poisson: float, density: float) -> tuple[float, float]:
    """(c_p, c_s) = (sqrt((K + 4G/3) / rho), sqrt(G / rho)): longitudinal and shear plane-wave speeds."""
    if not density > 0:
        raise ValueError(f"density must be positive, got {density!r}")
    c = elastic_constants(youngs, poisson)
    return float(np.sqrt(c["m_modulus"] / density)), float(np.sqrt(c["shear"] / density))


def _uniaxial_args(rate, youngs, poisson, yield_stress):
    if not (np.isfinite(rate) and rate != 0.0):
        raise ValueError(f"rate must be finite and non-zero, got {rate!r}")
    if not yield_stress > 0:
        raise ValueError(f"yield_stress must be positive, got {yield_stress!r}")
    return elastic_constants(youngs, poisson)


def uniaxial_strain_stress(t, rate: float, youngs: float, poisson: float, yield_stress: float) -> dict:
    """Stresses and plastic strain at times t (array) under v_x = rate X (uniaxial strain, see the module).

    Returns arrays of t's shape: ``strain`` eps = ln(1 + rate t), ``sxx``, ``syy``, ``szz`` (Cauchy, tension
    positive), ``seq`` (von Mises sqrt(3/2)|dev sigma|) and ``ep`` (effective plastic strain); also ``strain_yield``
    eps_y = Y / (2G).  Raises ValueError where 1 + rate t <= 0 (a compression run past total collapse) or t < 0."""
    c = _uniaxial_args(rate, youngs, poisson, yield_stress)
    t = np.asarray(t, float)
    if np.any(t < 0):
        raise ValueError("times must be >= 0")
    stretch = 1.0 + rate * t
    if np.any(stretch <= 0):
        raise ValueError(f"1 + rate t <= 0 for some t: the material has collapsed (rate = {rate!r})")
    eps = np.log(stretch)
    k, g, y = c["bulk"], c["shear"], float(yield_stress)
    eps_y = y / (2.0 * g)
    sign = np.sign(eps)
    plastic = np.abs(eps) > eps_y
    dev = np.where(plastic, y * sign, 2.0 * g * eps)  # (3/2) s_xx: 2 G eps elastic, +-Y on the yield surface
    sxx = k * eps + (2.0 / 3.0) * dev
    syy = k * eps - (1.0 / 3.0) * dev
    return {"strain": eps, "sxx": sxx, "syy": syy, "szz": syy.copy(), "seq": np.abs(dev),
            "ep": np.where(plastic, (2.0 / 3.0) * (np.abs(eps) - eps_y), 0.0), "strain_yield": eps_y}


def yield_point(rate: float, youngs: float, poisson: float, yield_stress: float) -> dict:
    """When uniaxial strain v_x = rate X first reaches the yield surface: ``time`` t_y with
    1 + rate t_y = exp(sign(rate) Y / (2G)), the log ``strain`` sign(rate) Y / (2G) and ``sxx`` = M times it
    (also ``syy`` = szz = (K - 2G/3) times it).  t_y = expm1(sign(rate) eps_y) / rate is finite and positive for
    either sign of the rate (in compression exp(-eps_y) > 0: the material yields before it could collapse)."""
    c = _uniaxial_args(rate, youngs, poisson, yield_stress)
    strain = float(np.sign(rate)) * float(yield_stress) / (2.0 * c["shear"])
    time = float(np.expm1(strain) / rate)
    return {"time": time, "strain": strain, "sxx": c["m_modulus"] * strain,
            "syy": (c["bulk"] - 2.0 * c["shear"] / 3.0) * strain}
