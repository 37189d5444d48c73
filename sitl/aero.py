"""The aerodynamic forces of the air-relative velocity ``v_a = v - w`` (NED), and their
coefficients (the airframe file's ``[aero]`` table; ``sitl.air`` says the model and its sources).

- Rotor drag: ``F = -k_d (sum_i omega_i) v_a_perp``, ``v_a_perp`` the part of ``v_a``
  perpendicular to the rotor axis (body z).
- Body drag, quadratic in body axes: ``F_b = -c |v_a| v_a_b``, ``c_xy`` on body x and y,
  ``c_z`` on body z.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass


@dataclass(frozen=True)
class AeroSpec:
    """The airframe's ``[aero]`` table (SI). Zero by default: no drag."""

    rotor_drag_coefficient_kg_per_rad: float = 0.0
    body_drag_xy_kg_per_m: float = 0.0
    body_drag_z_kg_per_m: float = 0.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                    or value < 0:
                raise ValueError(f"aero.{f.name} must be a finite number >= 0, got {value!r}")
            object.__setattr__(self, f.name, float(value))


def aero_spec_from_dict(data, source: str) -> AeroSpec:
    if not isinstance(data, dict):
        raise ValueError(f"{source}: aero must be an [aero] table")
    names = {f.name for f in dataclasses.fields(AeroSpec)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ValueError(f"{source}: unknown key(s) aero." + ", aero.".join(unknown))
    try:
        return AeroSpec(**data)
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from None


def aero_acceleration(x, wind_ned, sum_omega_rad_s: float, spec: AeroSpec, mass_kg: float) -> tuple:
    """The acceleration (NED, m/s^2) of rotor drag and body drag at state ``x`` in air moving
    at ``wind_ned``, the rotors summing ``sum_omega_rad_s``."""
    qw, qx, qy, qz = x[3], x[4], x[5], x[6]
    ax = x[7] - wind_ned[0]
    ay = x[8] - wind_ned[1]
    az = x[9] - wind_ned[2]
    # rotation body -> NED, rows r1, r2, r3
    r11 = 1.0 - 2.0 * (qy * qy + qz * qz)
    r12 = 2.0 * (qx * qy - qw * qz)
    r13 = 2.0 * (qx * qz + qw * qy)
    r21 = 2.0 * (qx * qy + qw * qz)
    r22 = 1.0 - 2.0 * (qx * qx + qz * qz)
    r23 = 2.0 * (qy * qz - qw * qx)
    r31 = 2.0 * (qx * qz - qw * qy)
    r32 = 2.0 * (qy * qz + qw * qx)
    r33 = 1.0 - 2.0 * (qx * qx + qy * qy)
    # body-frame air-relative velocity
    bx = r11 * ax + r21 * ay + r31 * az
    by = r12 * ax + r22 * ay + r32 * az
    bz = r13 * ax + r23 * ay + r33 * az
    speed = math.sqrt(ax * ax + ay * ay + az * az)
    kr = spec.rotor_drag_coefficient_kg_per_rad * sum_omega_rad_s
    cxy = spec.body_drag_xy_kg_per_m * speed
    fx = -(kr + cxy) * bx  # rotor drag acts on the body x-y part (perpendicular to the rotor axis)
    fy = -(kr + cxy) * by
    fz = -spec.body_drag_z_kg_per_m * speed * bz
    inv_m = 1.0 / mass_kg
    return ((r11 * fx + r12 * fy + r13 * fz) * inv_m,
            (r21 * fx + r22 * fy + r23 * fz) * inv_m,
            (r31 * fx + r32 * fy + r33 * fz) * inv_m)
