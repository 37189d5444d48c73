"""Fixed-step RK4 with quaternion renormalisation and ground contact.

Works on a tuple of floats (one vehicle) or on a 2-D array / tuple of rows (a batch).
"""
from __future__ import annotations

from collections.abc import Callable

from .mathops import SCALAR


def rk4_step(f: Callable, t: float, x, dt: float) -> tuple:
    """One classical Runge-Kutta step of ``ẋ = f(t, x)``; returns the new state tuple."""
    h2 = 0.5 * dt
    k1 = f(t, x)
    k2 = f(t + h2, tuple(a + h2 * b for a, b in zip(x, k1)))
    k3 = f(t + h2, tuple(a + h2 * b for a, b in zip(x, k2)))
    k4 = f(t + dt, tuple(a + dt * b for a, b in zip(x, k3)))
    h6 = dt / 6.0
    return tuple(a + h6 * (b + 2.0 * (c + d) + e) for a, b, c, d, e in zip(x, k1, k2, k3, k4))


def renormalize_quaternion(x, xp=SCALAR) -> tuple:
    """Project the attitude (components 3..6) back onto the unit sphere."""
    qw, qx, qy, qz = x[3:7]
    inv = 1.0 / xp.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    return tuple(x[0:3]) + (qw * inv, qx * inv, qy * inv, qz * inv) + tuple(x[7:])


def ground_contact(x, xp=SCALAR) -> tuple:
    """The ground at z = 0 NED: the vehicle never sinks below it.

    A vehicle pushed into the ground stops there: its height is clamped to zero, its
    downward velocity removed, and it rests (no sliding, no rotation) while it is pressed
    against the ground. Above the ground the state passes through unchanged.
    """
    pz, vz = x[2], x[9]
    below = pz > 0.0
    zero = 0.0 * pz
    return (x[0], x[1], xp.where(below, zero, pz)) + tuple(x[3:7]) + (
        xp.where(below, zero, x[7]),
        xp.where(below, zero, x[8]),
        xp.where(below, xp.minimum(vz, zero), vz),
        xp.where(below, zero, x[10]),
        xp.where(below, zero, x[11]),
        xp.where(below, zero, x[12]),
    ) + tuple(x[13:])
