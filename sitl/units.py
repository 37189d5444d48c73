"""MAVLink's integer scalings of position and velocity: the one home of each conversion.

Part of sitl's client API (``sitl.CLIENT_API``): the simulator's wire
codec, the controller, the mission codec, the file readers and the ground tools all convert
through these functions, so every end of every link reads and writes a degE7, a millimetre or
a cm/s the same way. A unit test fails if a degree conversion (``1e7`` / ``1e-7``) is written
anywhere else in ``mavreact/`` or ``sitl/``.

The rules:

- **SI -> integer** rounds to nearest (PX4's ``mavlink_mission.cpp`` writes
  ``round(lat * 1e7)``; truncation would move every point up to 1.1 cm towards the equator and
  the meridian), saturates to the field's range and sends NaN as 0, so an absurd value never
  raises ``struct.error`` inside pymavlink.
- **integer -> SI** divides by the scale: ``e7_to_deg(473977420)`` is the double nearest
  47.3977420 (the same double ``float("47.397742")`` gives), where multiplying by ``1e-7`` can
  be one unit in the last place off.

``deg_to_e7_truncated`` is not a rule of ours: it is what pymavlink's ``mavwp`` (MAVProxy's
``wp load``) does, ``int(deg * 1e7)``, for code that must predict what MAVProxy reads.
"""
from __future__ import annotations

INT16_MIN, INT16_MAX = -32768, 32767
INT32_MIN, INT32_MAX = -2147483648, 2147483647

DEG_E7_PER_DEG = 10_000_000  # degE7: degrees x 1e7 (1 unit = 1.1 cm of latitude)
MM_PER_M = 1000
CM_S_PER_M_S = 100


def saturate_int(value: float, lo: int, hi: int) -> int:
    """``value`` rounded to the nearest integer inside ``[lo, hi]``; NaN -> 0."""
    if value != value:  # NaN
        return 0
    if value >= hi:
        return hi
    if value <= lo:
        return lo
    return int(round(value))


def deg_to_e7(deg: float) -> int:
    """Degrees -> degE7 (int32), rounded to nearest."""
    return saturate_int(deg * 1e7, INT32_MIN, INT32_MAX)


def e7_to_deg(deg_e7: float) -> float:
    """degE7 -> degrees."""
    return deg_e7 / 1e7


def deg_to_e7_truncated(deg: float) -> int:
    """Degrees -> degE7 as pymavlink's ``mavwp`` (MAVProxy's ``wp load``) writes it: truncated."""
    return int(deg * 1e7)


def m_to_mm(m: float) -> int:
    """Metres -> millimetres (int32), rounded to nearest."""
    return saturate_int(m * 1000.0, INT32_MIN, INT32_MAX)


def mm_to_m(mm: float) -> float:
    """Millimetres -> metres."""
    return mm / 1000.0


def m_s_to_cm_s(m_s: float) -> int:
    """m/s -> cm/s (int16), rounded to nearest."""
    return saturate_int(m_s * 100.0, INT16_MIN, INT16_MAX)


def m_s_to_cm_s_3(v) -> tuple:
    """``m_s_to_cm_s`` of three components in one call (the simulator's hot loop): inside the
    range each is ``round``ed as ``saturate_int`` does; outside, or NaN, ``saturate_int`` decides."""
    x, y, z = v[0] * 100.0, v[1] * 100.0, v[2] * 100.0
    lo, hi = INT16_MIN, INT16_MAX
    return (round(x) if lo < x < hi else saturate_int(x, lo, hi),
            round(y) if lo < y < hi else saturate_int(y, lo, hi),
            round(z) if lo < z < hi else saturate_int(z, lo, hi))


def geodetic_to_e7_e7_mm(lat_deg: float, lon_deg: float, alt_m: float) -> tuple:
    """``(deg_to_e7(lat_deg), deg_to_e7(lon_deg), m_to_mm(alt_m))`` in one call (the simulator's
    hot loop): inside the range each is ``round``ed as ``saturate_int`` does; outside, or NaN,
    ``saturate_int`` decides."""
    a, b, c = lat_deg * 1e7, lon_deg * 1e7, alt_m * 1000.0
    lo, hi = INT32_MIN, INT32_MAX
    return (round(a) if lo < a < hi else saturate_int(a, lo, hi),
            round(b) if lo < b < hi else saturate_int(b, lo, hi),
            round(c) if lo < c < hi else saturate_int(c, lo, hi))


def cm_s_to_m_s(cm_s: float) -> float:
    """cm/s -> m/s."""
    return cm_s / 100.0
