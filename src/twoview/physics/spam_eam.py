"""SPAM with P = rho^3 - rho^2 as an embedded-atom potential (exact; see lammps-facts, "SPAM with P = rho^3 - rho^2").

P/rho^2 = rho - 1, so the SPAM motion equation
v_dot_i = -m sum_j [(rho_i - 1) + (rho_j - 1)] grad_i w_ij is  m v_dot_i = -dU/dx_i  with
U = m sum_k (rho_k - 1)^2 / 2,  rho_k = m w(0) + sum_{j != k} m w_kj.  In EAM form the density
function is f(r) = m w(r) and the embedding energy F(rho_bar) = m (rho_bar + m w(0) - 1)^2 / 2, with no
pair term (EAM's density leaves out the self term, hence the shift by m w(0)).  Along the adiabat
e = (rho - 1)^2/2, U equals the internal energy sum m e, so LAMMPS's pe is SPAM's internal energy.
"""

from __future__ import annotations

import numpy as np

from .kernels import kernel_self, kernel_w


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
