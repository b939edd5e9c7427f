"""A smooth-particle shock tube against the exact Riemann solution: profile errors over the wave region.

The particles of a quasi-1D tube (rows of particles across a periodic width
W) carry density rho, velocity u = v_x and pressure p.  The exact solution at
time t (twoview.physics.riemann) is constant outside the fans and fronts, so
the comparison is made over the *wave region*: from the head of the left wave
to the head of the right wave, widened by ``margin`` on each side so that the
smeared fronts (SPH spreads a jump over about a kernel diameter) are inside.
For each of rho, u and p:

* ``l1`` = (1/L) integral |f - f_exact| dx over the widened region, L the
  width of the exact wave region (head to head), which does not depend on the
  resolution; the integral is the particle sum  sum_i |f_i - f_exact(x_i)| V_i / W
  with V_i = m_i / rho_i the area a particle stands for;
* ``mean_abs`` = the mean of |f_i - f_exact(x_i)| over the particles in the region;
* ``l1_bound`` = h TV(f_exact) / L, TV the total variation of the exact profile: the L1 error a scheme makes
  when it spreads each change of the exact solution (jump or fan corner) over a linear ramp at most 4 h wide,
  two kernel supports (the summation density and the forces of smooth particles reach h to either side, and
  Monaghan's viscosity spreads a shock over a few h): a ramp of width w across a jump D costs D w / 4.
"""

from __future__ import annotations

import numpy as np

from ..physics import riemann


def wave_region(left, right, gamma: float, t: float, x0: float, margin: float) -> tuple[float, float, float]:
    """(lo, hi, L): the widened wave region [lo, hi] at time t and the width L of the exact one."""
    fronts = riemann.wave_fronts(left, right, gamma, t, x0)
    a, b = fronts["left_head"], fronts["right_head"]
    return a - margin, b + margin, b - a


def profile_errors(x, rho, u, p, volume, width: float, left, right, gamma: float, t: float, x0: float,
                   margin: float, h: float) -> dict:
    """L1 and mean absolute errors of rho, u, p (arrays (N,) at positions x (N,)) over the widened wave region.

    ``volume`` (N,) the area (2D) each particle stands for, ``width`` the tube's periodic width.
    Returns {"region": [lo, hi], "length": L, "n_in_region": count, "rho": {"l1", "mean_abs"}, "u": ..., "p": ...}.
    """
    x, rho, u, p, volume = (np.asarray(a, float) for a in (x, rho, u, p, volume))
    for name, a in (("x", x), ("rho", rho), ("u", u), ("p", p), ("volume", volume)):
        if not np.all(np.isfinite(a)):
            raise ValueError(f"the shock-tube profile has non-finite {name}: no error can be measured")
    lo, hi, length = wave_region(left, right, gamma, t, x0, margin)
    inside = (x >= lo) & (x <= hi)
    out = {"region": [float(lo), float(hi)], "length": float(length), "n_in_region": int(inside.sum())}
    if not inside.any() or not length > 0:
        raise ValueError(f"no particle lies in the wave region [{lo:g}, {hi:g}] at t = {t:g}")
    exact = riemann.solution(left, right, gamma, x[inside], t, x0)
    fine = riemann.solution(left, right, gamma, np.linspace(lo, hi, 20001), t, x0)
    for name, f, fe, ff in zip(("rho", "u", "p"), (rho, u, p), exact, fine):
        err = np.abs(f[inside] - fe)
        out[name] = {"l1": float(np.sum(err * volume[inside]) / width / length), "mean_abs": float(err.mean()),
                     "l1_bound": float(h * np.sum(np.abs(np.diff(ff))) / length)}
    return out


def convergence_order(spacings, errors) -> float | None:
    """Least-squares slope of log(error) against log(spacing): the measured order (None with < 2 usable points)."""
    s, e = np.asarray(spacings, float), np.asarray(errors, float)
    ok = (s > 0) & (e > 0) & np.isfinite(e)
    if ok.sum() < 2 or np.ptp(s[ok]) == 0:
        return None
    return float(np.polyfit(np.log(s[ok]), np.log(e[ok]), 1)[0])
