"""Exact solution of the Riemann problem for the 1D Euler equations of an ideal gas.

Reference: E. F. Toro, *Riemann Solvers and Numerical Methods for Fluid Dynamics*
(Springer, 3rd ed. 2009), chapter 4.

A diaphragm at x0 separates two constant states (rho, u, p); at t = 0 it is removed.
The solution depends on x and t only through xi = (x - x0)/t and consists of four
constant regions, left | star-left | star-right | right, joined by three waves:
a left wave (shock or rarefaction fan), the contact at the star velocity u*, and a
right wave.  Across the contact p and u are continuous and only rho jumps.

Star pressure.  For one side K (sound speed c_K = sqrt(g p_K / rho_K)) the function
f_K(p) gives the velocity jump the K wave produces when it brings the pressure from
p_K to p:

* p > p_K, shock (Rankine-Hugoniot):
  f_K = (p - p_K) sqrt(A_K / (p + B_K)),  A_K = 2 / ((g+1) rho_K),  B_K = p_K (g-1)/(g+1);
* p <= p_K, rarefaction (isentrope p / rho^g fixed, Riemann invariant carried across):
  f_K = (2 c_K / (g-1)) ((p / p_K)^((g-1)/(2g)) - 1).

p* is the one root of f(p) = f_L(p) + f_R(p) + (u_R - u_L), which is increasing and
concave in p.  The signs of f at p_min and p_max tell the wave pattern and bracket the
root; Newton's method starts from the two-rarefaction estimate (exact when both waves
are fans; clipped into [p_min, p_max] for one shock) or the two-shock estimate, and a
step that leaves the bracket is replaced by bisection, so p stays positive.  Then
u* = (u_L + u_R)/2 + (f_R(p*) - f_L(p*))/2.  A root exists only if f(0) < 0, i.e.
(2/(g-1))(c_L + c_R) > u_R - u_L; otherwise the waves tear a vacuum open.

Sampling.  Left of the contact (xi < u*): a left shock moves at
S_L = u_L - c_L sqrt((g+1)/(2g) p*/p_L + (g-1)/(2g)) with rho*_L from the Hugoniot;
a left fan spans head u_L - c_L to tail u* - c*_L, with rho*_L = rho_L (p*/p_L)^(1/g),
and inside it u - c = xi with u + 2c/(g-1) and p/rho^g those of the left state.
The right side is the mirror image (u + c = xi in a right fan).

Arrays: ``xi`` and ``x`` may have any shape; ``sample`` and ``solution`` return
(rho, u, p), each of that shape.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from twoview.errors import InputError


@dataclass(frozen=True)
class State:
    """One constant state of the gas: density, velocity, pressure."""

    rho: float
    u: float
    p: float


@dataclass(frozen=True)
class StarRegion:
    """The two constant states between the left and right waves."""

    p: float          # star pressure
    u: float          # star (contact) velocity
    rho_left: float   # density left of the contact
    rho_right: float  # density right of the contact
    left_wave: str    # "shock" or "rarefaction"
    right_wave: str


def internal_energy(rho, p, gamma):
    """Specific internal energy e = p / ((gamma - 1) rho); numbers or arrays of one shape."""
    return p / ((gamma - 1.0) * rho)


def _check(left: State, right: State, gamma: float) -> None:
    if not (np.isfinite(gamma) and gamma > 1.0):
        raise InputError(f"Riemann problem: gamma must be > 1; got {gamma!r}")
    for name, s in (("left", left), ("right", right)):
        if not (np.isfinite(s.rho) and s.rho > 0.0):
            raise InputError(f"Riemann problem: {name} density must be positive and finite; got {s.rho!r}")
        if not (np.isfinite(s.p) and s.p > 0.0):
            raise InputError(f"Riemann problem: {name} pressure must be positive and finite; got {s.p!r}")
        if not np.isfinite(s.u):
            raise InputError(f"Riemann problem: {name} velocity must be finite; got {s.u!r}")
    cl, cr = _sound(left, gamma), _sound(right, gamma)
    if 2.0 / (gamma - 1.0) * (cl + cr) <= right.u - left.u:
        raise InputError(f"Riemann problem: the states generate a vacuum (2/(gamma-1))(cL + cR) = "
                         f"{2.0 / (gamma - 1.0) * (cl + cr):.6g} <= uR - uL = {right.u - left.u:.6g}")


def _sound(s: State, gamma: float) -> float:
    return float(np.sqrt(gamma * s.p / s.rho))


def _branch(p: float, s: State, gamma: float) -> tuple[float, float]:
    """f_K(p) and its derivative for side K in state ``s``."""
    if p > s.p:  # shock
        a = 2.0 / ((gamma + 1.0) * s.rho)
        b = s.p * (gamma - 1.0) / (gamma + 1.0)
        q = np.sqrt(a / (p + b))
        return (p - s.p) * q, q * (1.0 - 0.5 * (p - s.p) / (p + b))
    c = _sound(s, gamma)
    r = p / s.p
    return (2.0 * c / (gamma - 1.0) * (r ** ((gamma - 1.0) / (2.0 * gamma)) - 1.0),
            r ** (-(gamma + 1.0) / (2.0 * gamma)) / (s.rho * c))


def star_region(left: State, right: State, gamma: float, tol: float = 1e-12, max_iter: int = 100) -> StarRegion:
    """Star pressure and velocity, the densities either side of the contact and the kind of each wave.

    Newton iteration on f(p) until |dp|/p < ``tol``; InputError if that takes more than ``max_iter`` steps.
    """
    _check(left, right, gamma)
    cl, cr, du = _sound(left, gamma), _sound(right, gamma), right.u - left.u

    def f(p):
        (fl, dl), (fr, dr) = _branch(p, left, gamma), _branch(p, right, gamma)
        return fl + fr + du, dl + dr

    z = (gamma - 1.0) / (2.0 * gamma)
    log_tr = np.log((cl + cr - 0.5 * (gamma - 1.0) * du) / (cl / left.p ** z + cr / right.p ** z)) / z
    pmin, pmax = sorted((left.p, right.p))
    if f(pmin)[0] >= 0.0:  # two fans: the two-rarefaction estimate is the root itself
        lo, hi, p = 0.0, pmin, min(float(np.exp(log_tr)), pmin)
    elif f(pmax)[0] <= 0.0:  # two shocks: the two-shock estimate, linearised about pmax
        gl, gr = (np.sqrt(2.0 / ((gamma + 1.0) * s.rho) / (pmax + s.p * (gamma - 1.0) / (gamma + 1.0)))
                  for s in (left, right))
        lo, hi, p = pmax, np.inf, max(pmax, (gl * left.p + gr * right.p - du) / (gl + gr))
    else:  # one shock, one fan: the root lies between the two pressures
        lo, hi, p = pmin, pmax, float(np.exp(np.clip(log_tr, np.log(pmin), np.log(pmax))))
    for _ in range(max_iter):  # the bracket is kept: f(lo) <= 0 <= f(hi)
        fp, dfp = f(p)
        if fp < 0.0:
            lo = max(lo, p)
        elif fp > 0.0:
            hi = min(hi, p)
        new = p - fp / dfp
        if new != p and not lo < new < hi:  # Newton left the bracket: bisect it, in log p when lo > 0
            new = (np.sqrt(lo * hi) if lo > 0.0 else 0.5 * hi) if np.isfinite(hi) else 2.0 * p
        done = abs(new - p) < tol * new or fp == 0.0
        p = new
        if done:
            break
    else:
        raise InputError(f"Riemann problem: Newton iteration for p* not converged to {tol:g} in {max_iter} steps")
    fl, _ = _branch(p, left, gamma)
    fr, _ = _branch(p, right, gamma)
    k = (gamma - 1.0) / (gamma + 1.0)

    def rho_star(s: State) -> float:
        r = p / s.p
        return s.rho * (r + k) / (k * r + 1.0) if p > s.p else s.rho * r ** (1.0 / gamma)

    return StarRegion(p=float(p), u=float(0.5 * (left.u + right.u) + 0.5 * (fr - fl)),
                      rho_left=float(rho_star(left)), rho_right=float(rho_star(right)),
                      left_wave="shock" if p > left.p else "rarefaction",
                      right_wave="shock" if p > right.p else "rarefaction")


def _speeds(left: State, right: State, gamma: float, star: StarRegion) -> dict[str, float]:
    """Similarity speeds of every wave edge (same keys as :func:`wave_fronts`)."""
    out = {"contact": star.u}
    for side, s, rho_s, kind, sign in (("left", left, star.rho_left, star.left_wave, -1.0),
                                       ("right", right, star.rho_right, star.right_wave, 1.0)):
        c = _sound(s, gamma)
        if kind == "shock":
            head = tail = s.u + sign * c * np.sqrt((gamma + 1.0) / (2.0 * gamma) * star.p / s.p
                                                   + (gamma - 1.0) / (2.0 * gamma))
        else:
            head, tail = s.u + sign * c, star.u + sign * np.sqrt(gamma * star.p / rho_s)
        out[f"{side}_head"], out[f"{side}_tail"] = float(head), float(tail)
    return out


def sample(left: State, right: State, gamma: float, xi: np.ndarray,
           star: StarRegion | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rho, u, p) of the self-similar solution at xi = (x - x0)/t (any shape).  ``star`` skips the solve."""
    star = star_region(left, right, gamma) if star is None else star
    xi = np.asarray(xi, dtype=float)
    sp = _speeds(left, right, gamma, star)
    rho, u, p = (np.empty(xi.shape) for _ in range(3))
    g1, g2 = gamma - 1.0, gamma + 1.0
    for s, rho_s, sign, outside, fan in (
            (left, star.rho_left, -1.0, xi < sp["left_head"], (xi >= sp["left_head"]) & (xi < sp["left_tail"])),
            (right, star.rho_right, 1.0, xi > sp["right_head"], (xi <= sp["right_head"]) & (xi > sp["right_tail"]))):
        side = xi < star.u if sign < 0 else xi >= star.u
        inner = side & ~outside & ~fan
        rho[inner], u[inner], p[inner] = rho_s, star.u, star.p
        out = side & outside
        rho[out], u[out], p[out] = s.rho, s.u, s.p
        fan = side & fan
        if fan.any():
            c = _sound(s, gamma)
            w = 2.0 / g2 - sign * g1 / (g2 * c) * (s.u - xi[fan])  # c / c_K inside the fan
            rho[fan] = s.rho * w ** (2.0 / g1)
            u[fan] = 2.0 / g2 * (-sign * c + 0.5 * g1 * s.u + xi[fan])
            p[fan] = s.p * w ** (2.0 * gamma / g1)
    return rho, u, p


def solution(left: State, right: State, gamma: float, x: np.ndarray, t: float,
             x0: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rho, u, p) at positions ``x`` (any shape) and time ``t`` >= 0; t == 0 gives the initial step."""
    x = np.asarray(x, dtype=float)
    if not (np.isfinite(t) and t >= 0.0):
        raise InputError(f"Riemann problem: time must be >= 0 and finite; got {t!r}")
    if t == 0.0:
        _check(left, right, gamma)
        lft = x < x0
        return (np.where(lft, left.rho, right.rho), np.where(lft, left.u, right.u), np.where(lft, left.p, right.p))
    return sample(left, right, gamma, (x - x0) / t)


def wave_fronts(left: State, right: State, gamma: float, t: float, x0: float = 0.0) -> dict[str, float]:
    """Positions at time ``t`` of the wave edges: left_head <= left_tail <= contact <= right_tail <= right_head.

    The heads are the outermost disturbed points; for a shock head == tail.
    """
    if not (np.isfinite(t) and t >= 0.0):
        raise InputError(f"Riemann problem: time must be >= 0 and finite; got {t!r}")
    sp = _speeds(left, right, gamma, star_region(left, right, gamma))
    return {k: x0 + v * t for k, v in sp.items()}
