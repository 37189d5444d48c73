"""Names of what a PX4-style HEARTBEAT says: flight mode, armed flag, system status.

PX4 packs its mode into ``custom_mode`` (``px4_custom_mode.h``): bits 16-23 are the main
mode, bits 24-31 the sub mode (used by AUTO and POSCTL). Names are the ones QGroundControl
shows, in capitals so they read at a glance.
"""
from __future__ import annotations

from mavreact.protocol.modes import (
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    MAV_MODE_FLAG_SAFETY_ARMED,
    AutoSubMode,
    MainMode,
    decode_custom_mode,
    encode_custom_mode,
)

# the names the dashboard shows; the encoding is the vehicle's (mavreact.protocol.modes)
_MAIN_NAMES = {
    MainMode.MANUAL: "MANUAL", MainMode.ALTCTL: "ALTITUDE", MainMode.POSCTL: "POSITION", MainMode.AUTO: "AUTO",
    MainMode.ACRO: "ACRO", MainMode.OFFBOARD: "OFFBOARD", MainMode.STABILIZED: "STABILIZED",
    MainMode.RATTITUDE: "RATTITUDE", MainMode.SIMPLE: "SIMPLE", MainMode.TERMINATION: "TERMINATION",
}
_AUTO_SUB_NAMES = {
    AutoSubMode.READY: "READY", AutoSubMode.TAKEOFF: "TAKEOFF", AutoSubMode.LOITER: "HOLD",
    AutoSubMode.MISSION: "MISSION", AutoSubMode.RTL: "RETURN", AutoSubMode.LAND: "LAND",
    AutoSubMode.FOLLOW_TARGET: "FOLLOW", AutoSubMode.PRECLAND: "PRECLAND", 10: "VTOL TAKEOFF",
}
_POSCTL_SUB_NAMES = {0: "POSITION", 1: "ORBIT", 2: "POSITION SLOW"}

# MAV_STATE
_SYSTEM_STATUS_NAMES = {
    0: "UNINIT", 1: "BOOT", 2: "CALIBRATING", 3: "STANDBY", 4: "ACTIVE", 5: "CRITICAL",
    6: "EMERGENCY", 7: "POWEROFF", 8: "TERMINATION",
}


def px4_mode_name(base_mode: int, custom_mode: int) -> str:
    """The flight mode name of a PX4 HEARTBEAT (``"MISSION"``, ``"HOLD"``, ``"OFFBOARD"``...).

    Unknown encodings come back as ``"MODE m/s"`` with the raw main/sub numbers, never raise.
    """
    if not base_mode & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return f"BASE {base_mode:#04x}"
    main, sub = decode_custom_mode(custom_mode)
    if main == MainMode.AUTO:
        name = _AUTO_SUB_NAMES.get(sub)
    elif main == MainMode.POSCTL:
        name = _POSCTL_SUB_NAMES.get(sub)
    else:
        name = _MAIN_NAMES.get(main)
    return name if name is not None else f"MODE {main}/{sub}"


px4_custom_mode = encode_custom_mode  # the custom_mode word of a PX4 main/sub mode


def is_armed(base_mode: int) -> bool:
    return bool(base_mode & MAV_MODE_FLAG_SAFETY_ARMED)


def system_status_name(system_status: int) -> str:
    """Name of a ``MAV_STATE`` value (``"STANDBY"``, ``"ACTIVE"``, ``"CRITICAL"``...)."""
    return _SYSTEM_STATUS_NAMES.get(system_status, f"STATE {system_status}")
