"""What the geofence says over MAVLink: ``SYS_STATUS``'s ``MAV_SYS_STATUS_GEOFENCE`` bits and
``FENCE_STATUS``.

The geofence bit is present and enabled while there is something to check (a fence, or
``GF_MAX_HOR_DIST`` / ``GF_MAX_VER_DIST``, with ``GF_ACTION`` not 0), and healthy whenever
there is no breach, present or not, with or without a state from the sim (no state is no
breach): MAVProxy's fence module announces "fence breach" whenever the healthy bit is low, so
a vehicle that leaves it low reads as breached at connection.
``FENCE_STATUS`` (1 Hz, only while the fence is enabled): breached now, breach count, type
(``FENCE_BREACH_BOUNDARY`` / ``_MAXALT``), time of the last breach (ms of sim time), mitigation
``FENCE_MITIGATE_NONE`` (the action is a mode change, not a velocity limit).
"""
from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

GEOFENCE_BIT = mavlink.MAV_SYS_STATUS_GEOFENCE


def geofence_bits(src) -> tuple[int, int, int]:
    """(present, enabled, health) bits of ``SYS_STATUS`` for the vehicle ``src``."""
    st = src.geofence.status()
    on = GEOFENCE_BIT if st.enabled else 0
    return on, on, 0 if (st.enabled and st.breached) else GEOFENCE_BIT


def fence_status(src):
    st = src.geofence.status()
    if not st.enabled:
        return None
    return mavlink.MAVLink_fence_status_message(int(st.breached), min(st.breach_count, 65535), st.breach_type,
                                                st.breach_time_ms & 0xFFFFFFFF, mavlink.FENCE_MITIGATE_NONE)
