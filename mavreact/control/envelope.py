"""The flight envelope every controller flies inside: a tilt limit and a collective-thrust range.

The paper's law (and ``reactive-ff``, ``se3``) turns the reference into a desired force f (N, NED,
along body z: f = T b3, f = m g e3 for hover). Nothing in (34) keeps f pointing down: when the
demanded acceleration points down by more than g (braking a fast climb, say), f points up and
the law turns the vehicle over to follow it, with the thrust of (32) at its norm. PX4 never asks
for that: its ``PositionControl::_accelerationControl`` limits the tilt of the thrust direction
(``MPC_TILTMAX_AIR``) and ``_velocityControl`` keeps the vertical thrust in
[``MPC_THR_MIN``, ``MPC_THR_MAX``] first and gives the horizontal only what is left
(``sqrt(thr_max² - thr_z²)``): vertical priority, the horizontal cut.

``limit_force`` does the same to f:

1. f_z (down, the part that holds the vehicle up) is clipped to [T_min, T_max];
2. the horizontal part is scaled down (direction kept) to at most f_z tan(tilt_max) and
   sqrt(T_max² - f_z²).

Inside the envelope f is returned unchanged (the same object), so the paper's law is flown as
published; the controllers see the limit as a changed reference acceleration
(``limit_reference``: f is affine in p̈_d with coefficient -m in all three laws, so shifting p̈_d
by (f - f')/m makes each law produce f' exactly). Where this departs from PX4: inside the
limits PX4 scales the horizontal thrust by f_z / (m g) (it builds the tilt from the horizontal
acceleration against g); here the force is the law's own.

``limit_attitude`` clips an attitude set-point's tilt (offboard attitude) to the same limit
(turned back towards vertical in its own tilt plane); its thrust is the set-point's own, as PX4
flies an offboard attitude's thrust.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .law import Reference

ZERO3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Envelope:
    """Tilt limit (rad) of the thrust direction from vertical, collective thrust range (N)."""

    tilt_max_rad: float = math.radians(45.0)
    thrust_min_n: float = 0.0
    thrust_max_n: float = math.inf

    @classmethod
    def from_params(cls, tilt_max_deg: float, thr_min: float, thr_max: float, max_thrust_n: float) -> Envelope:
        """PX4's ``MPC_TILTMAX_AIR`` (deg) and ``MPC_THR_MIN``/``MPC_THR_MAX`` (fractions of the
        rotors' full thrust ``max_thrust_n``)."""
        lo, hi = thr_min * max_thrust_n, max(thr_max, thr_min) * max_thrust_n
        return cls(math.radians(tilt_max_deg), lo, hi)

    def contains(self, f) -> bool:
        return limit_force(f, self) is f


def limit_force(f, env: Envelope) -> tuple:
    """f (N, NED, along body z) within the envelope: vertical first, then the horizontal cut.
    Returns ``f`` itself when it is inside."""
    fx, fy, fz = f
    fz_c = min(max(fz, env.thrust_min_n), env.thrust_max_n)
    h2 = fx * fx + fy * fy
    h_max = fz_c * math.tan(env.tilt_max_rad)
    room2 = env.thrust_max_n * env.thrust_max_n - fz_c * fz_c
    if room2 < h_max * h_max:
        h_max = math.sqrt(max(room2, 0.0))
    if fz_c == fz and h2 <= h_max * h_max:
        return f
    if h2 > h_max * h_max:
        k = h_max / math.sqrt(h2)
        fx, fy = fx * k, fy * k
    return (fx, fy, fz_c)


def limit_reference(ref: Reference, f, env: Envelope, mass_kg: float) -> Reference:
    """``ref`` with its acceleration shifted so that a law whose force is ``f`` for it (f
    affine in p̈_d with coefficient -m) produces ``limit_force(f)``; ``ref`` itself when f is
    inside. The jerk and snap are dropped then: the reference is not flown exactly, and its
    derivatives would feed forward a motion the envelope does not allow."""
    g = limit_force(f, env)
    if g is f:
        return ref
    a = ref.acc_ned_m_s2
    acc = (a[0] + (f[0] - g[0]) / mass_kg, a[1] + (f[1] - g[1]) / mass_kg, a[2] + (f[2] - g[2]) / mass_kg)
    return ref._replace(acc_ned_m_s2=acc, jerk_ned_m_s3=ZERO3, snap_ned_m_s4=ZERO3)


def tilt_rad(q) -> float:
    """The angle between body z and the NED down axis of the body->NED quaternion ``q``:
    cos = (w² + z²) - (x² + y²) and sin = 2 hypot(w, z) hypot(x, y), so 2 atan2(hypot(x, y),
    hypot(w, z)), well conditioned at every tilt (the arccos of R33 loses half the digits near
    0 and π: upside down it was 1.5e-8 rad short, and the limited attitude 2e-8 over its limit)."""
    w, x, y, z = q
    return 2.0 * math.atan2(math.hypot(x, y), math.hypot(w, z))


def limit_attitude(q_d, tilt_max_rad: float) -> tuple:
    """``q_d`` with its tilt at most ``tilt_max_rad``, turned about the horizontal axis that
    tilts it (the least rotation); ``q_d`` itself when within."""
    tilt = tilt_rad(q_d)
    if tilt <= tilt_max_rad:
        return q_d
    w, x, y, z = q_d
    # body z in NED and the axis (horizontal, NED) that tilts e3 onto it: e3 x b3
    bx, by = 2.0 * (x * z + w * y), 2.0 * (y * z - w * x)
    ax, ay = -by, bx
    n = math.hypot(ax, ay)
    if n < 1e-12:  # upside down: no axis to prefer; about the body's own x axis
        ax, ay, n = 1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z), 1.0
        n = math.hypot(ax, ay) or 1.0
    ax, ay = ax / n, ay / n
    back = tilt_max_rad - tilt  # rotate (in NED) about the axis by this much: q = r ⊗ q_d
    s, c = math.sin(0.5 * back), math.cos(0.5 * back)
    rw, rx, ry = c, s * ax, s * ay
    return (rw * w - rx * x - ry * y,
            rw * x + rx * w + ry * z,
            rw * y - rx * z + ry * w,
            rw * z + rx * y - ry * x)

