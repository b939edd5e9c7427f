"""Smooth Particle Applied Mechanics (Hoover 2007, section IV): the equations, equations of state, density sums.

The kernels are in :mod:`twoview.physics.kernels`.

Particle state {x, v, rho, e}, e the internal energy per unit mass.  With
w_ij the kernel and grad_i w_ij = (dw/dr / r) x_ij = wfd_ij x_ij:

* density by summation, rho_i = sum_j m w_ij (self term included), or by the
  continuity equation  rho_dot_i = sum_j m v_ij . grad_i w_ij;
* motion  v_dot_i = -m sum_j [(P/rho^2)_i + (P/rho^2)_j + Pi_ij] grad_i w_ij
  (momentum-conserving form, paper IV.B), Pi_ij Monaghan's artificial viscosity;
* energy  e_dot_i = (m/2) sum_j [(P/rho^2)_i + (P/rho^2)_j + Pi_ij] v_ij . grad_i w_ij
  plus heat conduction (the energy-conserving symmetric form of IV.D);
* Monaghan's trick (XSPH): x_dot_i = v_i + eps m sum_j (v_j - v_i) w_ij / rho_ij.

The scalar pressure enters through P/rho^2; a pressure tensor for solids would
replace (P/rho^2)_i by a tensor contracted with grad w in the same pair loop.
Viscosity and heat conduction follow LAMMPS's SPH package (sph/idealgas,
sph/heatconduction) term by term, so that the reference can match it.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError


def density_sum(i: np.ndarray, j: np.ndarray, w: np.ndarray, masses: np.ndarray, w0: float) -> np.ndarray:
    """Summation density rho_i = m_i w(0) + sum_j m_j w_ij over unordered pairs (i, j) with kernel values w (M,).

    The self term is included (paper IV.A); ``masses`` (N,)."""
    n = len(masses)
    return masses * w0 + np.bincount(i, masses[j] * w, n) + np.bincount(j, masses[i] * w, n)


EOS = ("hoover-ideal", "cubic", "ideal-gas", "tait")


# Equations of state: P(rho, e) and a sound speed, with the range where each is defined.
def pressure(eos: str, rho: np.ndarray, e: np.ndarray, params: dict) -> np.ndarray:
    """Pressure for density rho and internal energy per unit mass e."""
    if np.any(~(rho > 0)):
        raise InputError(f"equation of state {eos}: density must be positive; got min {float(np.min(rho)):.3g}")
    if eos == "hoover-ideal":  # 2D ideal gas isomorphic to Lucy MD: P = rho^2/2 (paper III, IV.B)
        return 0.5 * rho * rho
    if eos == "cubic":  # P = rho^3 - rho^2 (paper section VI)
        return rho**3 - rho**2
    if eos == "ideal-gas":  # LAMMPS sph/idealgas: P = (gamma - 1) rho e with gamma = 1.4 hard-coded
        if np.any(e < 0):
            raise InputError(f"equation of state ideal-gas: internal energy must be >= 0; got min {float(np.min(e)):.3g}")
        return 0.4 * rho * e
    if eos == "tait":  # LAMMPS sph/taitwater: B ((rho/rho0)^7 - 1), B = c0^2 rho0 / 7
        b = params["c0"] ** 2 * params["rho0"] / 7.0
        t = rho / params["rho0"]
        return b * (t**7 - 1.0)
    raise InputError(f"unknown equation of state {eos!r}; accepted: hoover-ideal, cubic, ideal-gas, tait")


def sound_speed(eos: str, rho: np.ndarray, e: np.ndarray, params: dict) -> np.ndarray:
    """The sound speed the artificial viscosity uses (LAMMPS's convention for ideal-gas and tait)."""
    if eos == "ideal-gas":
        return np.sqrt(0.4 * e)  # LAMMPS: sqrt((gamma-1) e), without gamma
    if eos == "tait":
        return np.full_like(rho, params["c0"])
    if eos == "hoover-ideal":
        return np.sqrt(rho)  # dP/drho
    return np.sqrt(np.clip(3.0 * rho**2 - 2.0 * rho, 0.0, None))
