"""The reactive law's attitude part, driven by an attitude or body-rate set-point.

In the full law (``law.reactive_control``) the torque τ = e3 × f̃_b − k_ω ω turns body z
towards the saturated force f̃ (norm at most α). An attitude set-point q_d names the body z
it wants directly, so here f̃ is α times q_d's body z axis (in NED) and the same torque and
the same case 2 yaw law (heading = q_d's x axis) follow; body-rate feed-forward (and a pure
body-rate set-point) enters through the damping term, k_ω (ω_d − ω). Thrust is the set-point's,
a normalised [0, 1] value of the rotors' full thrust, as PX4's ``thrust_body``.
"""
from __future__ import annotations

from typing import NamedTuple

from .gains import Gains
from .law import ControlOutput, to_body, yaw_torque


class AttitudeTarget(NamedTuple):
    """Body->NED quaternion (scalar first) or None, FRD body rates (rad/s) or None, thrust (N)."""

    q_d: tuple | None
    rates_b_rad_s: tuple | None
    thrust_n: float


def body_z_ned(q) -> tuple:
    """The body z axis in NED: the third column of R(q)."""
    w, x, y, z = q
    return (2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y))


def body_x_ned(q) -> tuple:
    """The body x axis in NED: the first column of R(q)."""
    w, x, y, z = q
    return (1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z), 2.0 * (x * z - w * y))


def max_thrust_n(geometry) -> float:
    """All four rotors at full speed: 4 c_T ω_max²."""
    return 4.0 * geometry.thrust_coefficient_n_per_rad_s2 * geometry.rotor_speed_max_rad_s ** 2


def attitude_control(q, omega_b, target: AttitudeTarget, gains: Gains) -> ControlOutput:
    """Thrust (N) and body torque (N m) for an attitude or body-rate set-point."""
    k = gains.k_omega
    rates = target.rates_b_rad_s if target.rates_b_rad_s is not None else (0.0, 0.0, 0.0)
    if target.q_d is None:
        return ControlOutput(target.thrust_n, k * (rates[0] - omega_b[0]), k * (rates[1] - omega_b[1]),
                             k * (rates[2] - omega_b[2]))
    zx, zy, zz = body_z_ned(target.q_d)
    f_b = to_body(q, (gains.alpha * zx, gains.alpha * zy, gains.alpha * zz))
    hx, hy, _ = body_x_ned(target.q_d)
    if hx * hx + hy * hy < 1e-6:  # q_d points body x straight up or down: no heading to hold
        tz = k * (rates[2] - omega_b[2])
    else:
        tz = yaw_torque(q, omega_b[2], (hx, hy), rates[2], gains)
    return ControlOutput(target.thrust_n, -f_b[1] + k * (rates[0] - omega_b[0]),
                         f_b[0] + k * (rates[1] - omega_b[1]), tz)
