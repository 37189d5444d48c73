"""MAVLink integer scalings, as pure functions: the ONE place where SI values meet the wire.

Every function names its unit on both sides. Integers are rounded to nearest and clamped to
the field's range (``int16`` for cm/s fields, ``int32`` for degE7 and mm), so an absurd value
never raises ``struct.error`` inside pymavlink.
"""
from __future__ import annotations

import math

INT16_MIN, INT16_MAX = -32768, 32767
INT32_MIN, INT32_MAX = -2147483648, 2147483647
UINT16_MAX = 65535


def _clamp_int(value: float, lo: int, hi: int) -> int:
    if value != value:  # NaN
        return 0
    if value >= hi:
        return hi
    if value <= lo:
        return lo
    return int(round(value))


def deg_to_e7(deg: float) -> int:
    """Degrees -> degE7 (int32)."""
    return _clamp_int(deg * 1e7, INT32_MIN, INT32_MAX)


def e7_to_deg(deg_e7: int) -> float:
    """degE7 -> degrees."""
    return deg_e7 * 1e-7


def m_to_mm(m: float) -> int:
    """Metres -> millimetres (int32)."""
    return _clamp_int(m * 1000.0, INT32_MIN, INT32_MAX)


def mm_to_m(mm: int) -> float:
    """Millimetres -> metres."""
    return mm * 1e-3


def m_s_to_cm_s(m_s: float) -> int:
    """m/s -> cm/s (int16)."""
    return _clamp_int(m_s * 100.0, INT16_MIN, INT16_MAX)


def cm_s_to_m_s(cm_s: int) -> float:
    """cm/s -> m/s."""
    return cm_s * 0.01


def m_s_to_cm_s_u16(m_s: float) -> int:
    """A non-negative speed, m/s -> cm/s (uint16; 65535 means unknown)."""
    return _clamp_int(m_s * 100.0, 0, UINT16_MAX - 1)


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
