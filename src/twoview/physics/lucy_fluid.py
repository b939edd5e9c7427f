"""Equilibrium estimates for the 2D Lucy fluid, used as expected values for the free expansion.

* Mean field (Hoover 2007, section III): Phi/N = rho/2 (the potential is
  normalised), P = rho^2/2; at E/N = 2 and rho = 1, K/N = 3/2, Phi/N = 1/2.
* Random-phase approximation (the Debye-Hueckel ring sum for a soft
  potential): S(k) = 1/(1 + rho phi^(k)/T), so the potential energy per
  particle is

      Phi/N = rho/2 phi^(0) - 1/2 Int d^2k/(2 pi)^2 (rho/T) phi^(k)^2 / (1 + rho phi^(k)/T),

  with phi^(k) = 2 pi Int phi(r) J0(k r) r dr and phi^(0) = 1.  In 2D with
  k_B = m = 1, K/N = T; solving T + Phi/N(T) = E/N gives the equilibrium
  partition.  The RPA is the leading correlation correction at high density
  and weak coupling (rho phi^(0)/T ~ 0.7 here); it omits higher-order terms.
"""

from __future__ import annotations

import numpy as np

from .kernels import lucy_weight


def lucy_fourier(k, h: float, nodes: int = 400) -> np.ndarray:
    """2D Fourier transform phi^(k) = 2 pi Int_0^h w(r) J0(k r) r dr of Lucy's weight (phi^(0) = 1).

    Gauss-Legendre quadrature on [0, h], vectorised over k.
    """
    from scipy.special import j0

    z, wq = np.polynomial.legendre.leggauss(nodes)
    r = 0.5 * h * (z + 1.0)
    wr = 0.5 * h * wq * lucy_weight(r, h) * r
    return 2.0 * np.pi * (j0(np.outer(np.atleast_1d(k), r)) @ wr)


def _pe_function(rho: float, h: float, kmax_h: float = 120.0, nk: int = 6001):
    k = np.linspace(0.0, kmax_h / h, nk)
    ph = lucy_fourier(k, h)

    def pe(temperature: float) -> float:
        g = rho / temperature
        return 0.5 * rho * ph[0] - 0.5 * float(np.trapezoid(g * ph**2 / (1.0 + g * ph) * k / (2.0 * np.pi), k))

    return pe


def rpa_potential_energy(rho: float, temperature: float, h: float) -> float:
    """Phi/N of the 2D Lucy fluid in the random-phase approximation."""
    return _pe_function(rho, h)(temperature)


def rpa_partition(rho: float, energy_per_particle: float, h: float) -> dict:
    """{ke_per_particle, pe_per_particle} at equilibrium for density rho and E/N, in the RPA."""
    from scipy.optimize import brentq

    pe = _pe_function(rho, h)
    t = brentq(lambda t: t + pe(t) - energy_per_particle, 1e-3 * energy_per_particle, 2.0 * energy_per_particle)
    return {"ke_per_particle": float(t), "pe_per_particle": float(pe(t))}


def mean_field_partition(rho: float, energy_per_particle: float) -> dict:
    """Hoover's mean-field values: Phi/N = rho/2, K/N = E/N - rho/2."""
    return {"ke_per_particle": energy_per_particle - rho / 2.0, "pe_per_particle": rho / 2.0}


def expanded_rpa_partition(rho0: float, energy_per_particle: float, h: float) -> dict:
    """The RPA partition after Hoover's fourfold free expansion: density rho0/4 at the same E/N."""
    return rpa_partition(rho0 / 4.0, energy_per_particle, h)
