"""The ball-plate contact law of the penetration problem (Hoover 2007, section VII: "a purely repulsive
short-ranged pair potential"), written once for both engines.

phi(r) = (k / 2.5) (rc - r)^2.5 for r < rc, else 0: the Hertz law of a cylinder pressed by the overlap
delta = rc - r, force magnitude -phi'(r) = k delta^1.5, smooth (phi, phi' and phi'' vanish at rc), so that
velocity Verlet conserves energy through the contact.  r is the distance from the ball's centre to a solid
particle; rc = ball radius + the particle's contact radius (half a lattice spacing).
"""

from __future__ import annotations

import numpy as np


def contact_potential(r, k: float, rc: float):
    """phi(r) = (k / 2.5)(rc - r)^2.5 for r < rc, else 0 (r array)."""
    d = np.clip(rc - np.asarray(r, float), 0.0, None)
    return (k / 2.5) * d ** 2.5


def contact_force(r, k: float, rc: float):
    """-phi'(r) = k (rc - r)^1.5 for r < rc, else 0: the repulsive force magnitude."""
    d = np.clip(rc - np.asarray(r, float), 0.0, None)
    return k * d ** 1.5


def contact_lepton(ball) -> str:
    """The law as a pair_style lepton expression of r (numbers at full precision)."""
    return f"{float(ball.stiffness) / 2.5!r}*({float(ball.cutoff)!r}-r)^2.5"


def contact_energy(scene) -> float:
    """The contact energy of a scene's initial configuration (each ball against every solid particle)."""
    ball = next((o for o in scene.interactions if o.kind == "ball_contact"), None)
    solid = next((o for o in scene.interactions if o.kind == "tlsph"), None)
    if ball is None or solid is None:
        return 0.0
    p = scene.particles
    plate = p.positions[p.types == solid.type]
    total = 0.0
    for c in p.positions[p.types == ball.type]:
        total += float(np.sum(contact_potential(np.linalg.norm(plate - c, axis=1), ball.stiffness, ball.cutoff)))
    return total
