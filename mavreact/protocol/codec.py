"""MAVLink integer scalings the controller sends, as pure functions: where SI values meet the wire.

The position and velocity scalings (degE7, mm, cm/s) are ``sitl.units``'s, the one home both
ends share, re-exported here; this module adds the vehicle's own fields (headings, PWM, boot
times). Every function names its unit on both sides. Integers are rounded to nearest and
clamped to the field's range, so an absurd value never raises ``struct.error`` inside pymavlink.
"""
from __future__ import annotations

import math

from sitl.units import (  # noqa: F401  (re-exported: the vehicle's codec is sitl.units plus these)
    INT16_MAX,
    INT16_MIN,
    INT32_MAX,
    INT32_MIN,
    cm_s_to_m_s,
    deg_to_e7,
    e7_to_deg,
    m_s_to_cm_s,
    m_to_mm,
    mm_to_m,
    saturate_int,
)

UINT16_MAX = 65535
# 1 g, the unit of MAVLink's milli-g fields (SCALED_IMU's xacc...), as PX4's CONSTANTS_ONE_G: a unit
# of measure, not the world's gravity (``mavreact.control.law.WORLD_GRAVITY_M_S2``)
STANDARD_GRAVITY_M_S2 = 9.80665


def m_s_to_cm_s_u16(m_s: float) -> int:
    """A non-negative speed, m/s -> cm/s (uint16; 65535 means unknown)."""
    return saturate_int(m_s * 100.0, 0, UINT16_MAX - 1)


def heading_cdeg(yaw_rad: float) -> int:
    """Yaw (rad, any range) -> heading in centidegrees [0, 36000) (uint16)."""
    if not math.isfinite(yaw_rad):
        return UINT16_MAX
    cdeg = int(round(math.degrees(yaw_rad) * 100.0)) % 36000
    return cdeg


def heading_deg(yaw_rad: float) -> int:
    """Yaw (rad) -> compass heading in whole degrees [0, 360) (VFR_HUD)."""
    return int(round(math.degrees(yaw_rad))) % 360


def motor_to_pwm_us(u: float, pwm_min_us: int = 1000, pwm_max_us: int = 2000) -> int:
    """Normalised motor command [0, 1] -> PWM microseconds (SERVO_OUTPUT_RAW)."""
    u = 0.0 if u != u else min(1.0, max(0.0, u))
    return int(round(pwm_min_us + u * (pwm_max_us - pwm_min_us)))


def usec_to_ms_u32(time_usec: int) -> int:
    """Microseconds -> milliseconds, wrapped to uint32 (``time_boot_ms`` fields)."""
    return (int(time_usec) // 1000) & 0xFFFFFFFF


def usec_to_u32(time_usec: int) -> int:
    """Microseconds wrapped to uint32 (SERVO_OUTPUT_RAW's ``time_usec``)."""
    return int(time_usec) & 0xFFFFFFFF
