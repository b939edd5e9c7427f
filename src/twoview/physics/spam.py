"""Smooth Particle Applied Mechanics (Hoover 2007, section IV): the equations, equations of state, density sums.

The kernels are in :mod:`twoview.physics.kernels`.

Particle state {x, v, rho, e}, e the internal energy per unit mass.  With
w_ij the kernel and grad_i w_ij = (dw/dr / r) x_ij = wfd_ij x_ij:

* density by summation, rho_i = sum_j m w_ij (self term included), or by the
  continuity equation  rho_dot_i = sum_j m v_ij . grad_i w_ij;
* motion  v_dot_i = -m sum_j [(P/rho^2)_i + (P/rho^2)_j + Pi_ij] grad_i w_ij
  (momentum-conserving form, paper IV.B), Pi_ij Monaghan's artificial viscosity;
* energy  e_dot_i = (m/2) sum_j [(P/rho^2)_i + (P/rho^2)_j + Pi_ij] v_ij . grad_i w_ij
  plus heat conduction in one of two forms (:data:`HEAT_FLUX`):

  - "lammps", LAMMPS's sph/heatconduction: a diffusivity D of e in the second-derivative form of
    Brookshaw and Cleary-Monaghan (:func:`lammps_heat_rate`), e_dot = D lap e in the continuum;
  - "hoover", the paper's IV.D: e_dot_i = -m sum_j [(Q/rho^2)_i + (Q/rho^2)_j] . grad_i w_ij with
    Q_i = -kappa (grad T)_i, T = e/c (c the heat capacity per unit mass) and (grad T)_i the SPH gradient
    sum_j (m/rho_i) (T_j - T_i) grad_i w_ij (:func:`hoover_heat_rate`, two passes over the pairs),
    rho c T_dot = kappa lap T in the continuum;

  both conserve sum m e exactly (antisymmetric pair sums);
* Monaghan's trick (XSPH): x_dot_i = v_i + eps m sum_j (v_j - v_i) w_ij / rho_ij.

The scalar pressure enters through P/rho^2; a pressure tensor for solids would
replace (P/rho^2)_i by a tensor contracted with grad w in the same pair loop.
Viscosity and the "lammps" heat flux follow LAMMPS's SPH package (sph/idealgas,
sph/heatconduction) term by term, so that the reference can match it.

Pair sums here run over unordered pairs (i, j) (M,) with d = x_i - x_j (M, dim)
and wfd = (1/r) dw/dr (M,), so that grad_i w_ij = wfd d = -grad_j w_ji.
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


HEAT_FLUX = ("lammps", "hoover")


def lammps_heat_rate(i, j, wfd, masses, rho, e, diffusivity: float) -> np.ndarray:
    """de/dt (N,) of LAMMPS's sph/heatconduction with diffusivity D of e, in its operation order.

    Per pair, d(esph_i)/dt += 2 m_i m_j/(m_i + m_j) (rho_i + rho_j)/(rho_i rho_j) D (esph_i - esph_j) wfd and
    d(esph_j)/dt the opposite, esph = m e the energy per particle; for equal masses and densities this is
    e_dot_i = 2 D sum_j (m/rho) (e_i - e_j) wfd, Brookshaw's Laplacian D lap e."""
    n = len(masses)
    esph = masses * e
    q = 2.0 * masses[i] * masses[j] / (masses[i] + masses[j]) * ((rho[i] + rho[j]) / (rho[i] * rho[j])) \
        * (diffusivity * (esph[i] - esph[j]) * wfd)
    return (np.bincount(i, q, n) - np.bincount(j, q, n)) / masses


def temperature_gradient(i, j, d, wfd, masses, rho, t) -> np.ndarray:
    """(grad T)_i = sum_j (m_j/rho_i) (T_j - T_i) grad_i w_ij (N, dim): exact for a linear T in the continuum.

    The pair (i, j) adds m_j (T_j - T_i) wfd d / rho_i to i and m_i (T_i - T_j)(-wfd d) / rho_j to j."""
    n, dim = len(masses), d.shape[1]
    g = (t[j] - t[i]) * wfd
    out = np.empty((n, dim))
    for a in range(dim):
        ga = g * d[:, a]
        out[:, a] = (np.bincount(i, masses[j] * ga, n) + np.bincount(j, masses[i] * ga, n)) / rho
    return out


def hoover_heat_rate(i, j, d, wfd, masses, rho, e, conductivity: float, heat_capacity: float) -> np.ndarray:
    """de/dt (N,) of Hoover's heat flux (paper IV.D): -m sum_j [(Q/rho^2)_i + (Q/rho^2)_j] . grad_i w_ij.

    Q_i = -kappa (grad T)_i with T = e/c (:func:`temperature_gradient`, the first pass); the second pass is
    the flux divergence.  With unequal masses the pair's partner mass m_j stands for m, so that the pair adds
    -m_j s to e_dot_i and +m_i s to e_dot_j (s = [(Q/rho^2)_i + (Q/rho^2)_j] . grad_i w_ij): sum m e_dot = 0."""
    n = len(masses)
    q = -conductivity * temperature_gradient(i, j, d, wfd, masses, rho, e / heat_capacity)
    q /= (rho * rho)[:, None]
    s = np.sum((q[i] + q[j]) * d, axis=1) * wfd
    return np.bincount(j, masses[i] * s, n) - np.bincount(i, masses[j] * s, n)
