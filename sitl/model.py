"""Equations (5)-(13) of the paper: rigid-body quadrotor, rotor map, first-order motors.

The state is a fixed-layout sequence (a tuple of floats for one vehicle, or an array whose
rows are the components for a batch):

    px py pz  qw qx qy qz  vx vy vz  wx wy wz  [s1 s2 s3 s4]

position NED (m), attitude body->NED, velocity NED (m/s), body rates FRD (rad/s), and for
the ``motors`` actuator model the four rotor speeds (rad/s). Functions here are pure and
array-generic: pass ``xp=ARRAY`` for numpy rows.
"""
from __future__ import annotations

from typing import NamedTuple

from .airframe import Airframe
from .mathops import SCALAR

STATE_NAMES = ("px", "py", "pz", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "wx", "wy", "wz")
ROTOR_NAMES = ("s1", "s2", "s3", "s4")
N_RIGID = 13
N_MOTORS = 17


class PlantParams(NamedTuple):
    """Airframe numbers flattened for the hot loop (SI units)."""

    mass: float
    g: float
    jx: float
    jy: float
    jz: float
    c_t: float
    c_q: float
    arm: float
    s_min: float
    s_max: float
    tau_m: float

    @classmethod
    def from_airframe(cls, a: Airframe) -> PlantParams:
        # floats whatever the file wrote (``mass_kg = 2``): ``sitl.compiled`` takes floats only
        return cls(*map(float, (a.mass_kg, a.gravity_m_s2, a.jxx_kg_m2, a.jyy_kg_m2, a.jzz_kg_m2,
                                a.thrust_coefficient_n_per_rad_s2, a.torque_coefficient_nm_per_rad_s2,
                                a.arm_length_m, a.rotor_speed_min_rad_s, a.rotor_speed_max_rad_s,
                                a.motor_time_constant_s)))


def rigid_body_derivative(x, thrust_n, tau_x, tau_y, tau_z, p: PlantParams) -> tuple:
    """Eqs. (5)-(8): time derivative of the 13 rigid-body states.

    ``thrust_n`` acts along body +z as ``f_T = [0, 0, T]`` enters eq. (7) with a minus sign,
    so positive thrust accelerates the vehicle along body -z (up when level).
    """
    _, _, _, qw, qx, qy, qz, vx, vy, vz, wx, wy, wz = x[:13]
    a = thrust_n / p.mass
    # third column of the rotation matrix: body z in NED
    r13 = 2.0 * (qx * qz + qw * qy)
    r23 = 2.0 * (qy * qz - qw * qx)
    r33 = 1.0 - 2.0 * (qx * qx + qy * qy)
    jx, jy, jz = p.jx, p.jy, p.jz
    return (
        vx, vy, vz,
        0.5 * (-qx * wx - qy * wy - qz * wz),
        0.5 * (qw * wx + qy * wz - qz * wy),
        0.5 * (qw * wy + qz * wx - qx * wz),
        0.5 * (qw * wz + qx * wy - qy * wx),
        -a * r13,
        -a * r23,
        p.g - a * r33,
        (tau_x - (jz - jy) * wy * wz) / jx,
        (tau_y - (jx - jz) * wz * wx) / jy,
        (tau_z - (jy - jx) * wx * wy) / jz,
    )


def rotor_wrench(s1, s2, s3, s4, p: PlantParams) -> tuple:
    """Eqs. (9)-(13): collective thrust (N) and body torques (N m) of rotor speeds (rad/s)."""
    q1, q2, q3, q4 = s1 * s1, s2 * s2, s3 * s3, s4 * s4
    ct, arm = p.c_t, p.arm
    return (
        ct * (q1 + q2 + q3 + q4),
        arm * ct * (q2 - q4),
        arm * ct * (q1 - q3),
        p.c_q * (q1 - q2 + q3 - q4),
    )


def rotor_speeds_squared(thrust_n, tau_x, tau_y, tau_z, p: PlantParams) -> tuple:
    """The inverse of eq. (13): squared rotor speeds ((rad/s)^2) giving a wrench exactly."""
    a = thrust_n / (4.0 * p.c_t)
    bx = tau_x / (2.0 * p.arm * p.c_t)
    by = tau_y / (2.0 * p.arm * p.c_t)
    cz = tau_z / (4.0 * p.c_q)
    return (a + by + cz, a + bx - cz, a - by + cz, a - bx - cz)


def motors_derivative(x, u1, u2, u3, u4, p: PlantParams, xp=SCALAR) -> tuple:
    """The 17-state derivative: rigid body driven by rotors, each a first-order lag.

    ``u_i`` are normalised commands in [0, 1]; the commanded rotor speed is ``u * s_max``
    clipped to the airframe's rotor speed limits.
    """
    s1, s2, s3, s4 = x[13:17]
    thrust, tx, ty, tz = rotor_wrench(s1, s2, s3, s4, p)
    body = rigid_body_derivative(x, thrust, tx, ty, tz, p)
    k = 1.0 / p.tau_m
    lo, hi = p.s_min, p.s_max
    return body + (
        k * (xp.minimum(xp.maximum(u1 * hi, lo), hi) - s1),
        k * (xp.minimum(xp.maximum(u2 * hi, lo), hi) - s2),
        k * (xp.minimum(xp.maximum(u3 * hi, lo), hi) - s3),
        k * (xp.minimum(xp.maximum(u4 * hi, lo), hi) - s4),
    )


def hover_state(pz_m: float = 0.0, motors: bool = False, p: PlantParams | None = None) -> tuple:
    """Level, at rest at height ``-pz_m``; with ``motors`` the rotors spin at hover speed."""
    x: tuple[float, ...] = (0.0, 0.0, pz_m, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    if motors:
        assert p is not None
        s = (p.mass * p.g / (4.0 * p.c_t)) ** 0.5
        x = x + (s, s, s, s)
    return x
