"""Quaternion algebra, scalar-first ``(w, x, y, z)``, as small pure functions.

A quaternion ``q`` maps body to inertial: ``u_n = q ⊗ u_b ⊗ q*`` (paper eq. 2).
Every function works on tuples of floats and, component-wise, on numpy arrays.

Part of sitl's client API (``sitl.CLIENT_API``): the simulator's attitude convention.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

Quat = tuple[float, float, float, float]
Vec3 = tuple[float, float, float]

IDENTITY: Quat = (1.0, 0.0, 0.0, 0.0)


def product(p: Sequence, q: Sequence) -> tuple:
    """Quaternion product ``p ⊗ q`` (paper eq. 3)."""
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return (
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + qw * px + py * qz - pz * qy,
        pw * qy + qw * py + pz * qx - px * qz,
        pw * qz + qw * pz + px * qy - py * qx,
    )


def conjugate(q: Sequence) -> tuple:
    """``q* = (w, -x, -y, -z)``."""
    w, x, y, z = q
    return (w, -x, -y, -z)


def norm(q: Sequence):
    w, x, y, z = q
    return (w * w + x * x + y * y + z * z) ** 0.5


def normalize(q: Sequence) -> tuple:
    n = norm(q)
    w, x, y, z = q
    return (w / n, x / n, y / n, z / n)


def rotate(q: Sequence, v: Sequence) -> tuple:
    """``q ⊗ v ⊗ q*``: a body vector expressed in the inertial frame (unit ``q``)."""
    w, x, y, z = q
    vx, vy, vz = v
    # t = 2 q_v × v ; v' = v + w t + q_v × t
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


def rotate_inverse(q: Sequence, v: Sequence) -> tuple:
    """``q* ⊗ v ⊗ q``: an inertial vector expressed in the body frame (unit ``q``)."""
    return rotate(conjugate(q), v)


def kinematics(q: Sequence, omega_b: Sequence) -> tuple:
    """``q̇ = ½ q ⊗ (0, ω_b)`` (paper eq. 4)."""
    w, x, y, z = q
    p, r_, s = omega_b
    return (
        0.5 * (-x * p - y * r_ - z * s),
        0.5 * (w * p + y * s - z * r_),
        0.5 * (w * r_ + z * p - x * s),
        0.5 * (w * s + x * r_ - y * p),
    )


def from_axis_angle(axis: Sequence[float], angle_rad: float) -> Quat:
    """Paper eq. (1): ``(cos θ/2, u sin θ/2)`` for a unit axis ``u``."""
    ax, ay, az = axis
    n = math.sqrt(ax * ax + ay * ay + az * az)
    s = math.sin(angle_rad / 2.0) / n
    return (math.cos(angle_rad / 2.0), ax * s, ay * s, az * s)


def to_euler(q: Sequence[float]) -> Vec3:
    """Roll, pitch, yaw in radians (ZYX, aerospace convention) of a unit quaternion."""
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    sinp = max(-1.0, min(1.0, 2.0 * (w * y - z * x)))
    pitch = math.asin(sinp)
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (roll, pitch, yaw)


def from_euler(roll_rad: float, pitch_rad: float, yaw_rad: float) -> Quat:
    """Unit quaternion of ZYX Euler angles (yaw, then pitch, then roll)."""
    cr, sr = math.cos(roll_rad / 2), math.sin(roll_rad / 2)
    cp, sp = math.cos(pitch_rad / 2), math.sin(pitch_rad / 2)
    cy, sy = math.cos(yaw_rad / 2), math.sin(yaw_rad / 2)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )
