"""Names of what a PX4-style HEARTBEAT says: flight mode, armed flag, system status.

PX4 packs its mode into ``custom_mode`` (``px4_custom_mode.h``): bits 16-23 are the main
mode, bits 24-31 the sub mode (used by AUTO and POSCTL). Names are the ones QGroundControl
shows, in capitals so they read at a glance.
"""
from __future__ import annotations

MAV_MODE_FLAG_SAFETY_ARMED = 0x80
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 0x01

# PX4 main modes
MAIN_MANUAL, MAIN_ALTCTL, MAIN_POSCTL, MAIN_AUTO, MAIN_ACRO = 1, 2, 3, 4, 5
MAIN_OFFBOARD, MAIN_STABILIZED, MAIN_RATTITUDE, MAIN_SIMPLE, MAIN_TERMINATION = 6, 7, 8, 9, 10

_MAIN_NAMES = {
    MAIN_MANUAL: "MANUAL", MAIN_ALTCTL: "ALTITUDE", MAIN_POSCTL: "POSITION", MAIN_AUTO: "AUTO",
    MAIN_ACRO: "ACRO", MAIN_OFFBOARD: "OFFBOARD", MAIN_STABILIZED: "STABILIZED",
    MAIN_RATTITUDE: "RATTITUDE", MAIN_SIMPLE: "SIMPLE", MAIN_TERMINATION: "TERMINATION",
}
_AUTO_SUB_NAMES = {
    1: "READY", 2: "TAKEOFF", 3: "HOLD", 4: "MISSION", 5: "RETURN", 6: "LAND",
    8: "FOLLOW", 9: "PRECLAND", 10: "VTOL TAKEOFF",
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
    main = (custom_mode >> 16) & 0xFF
    sub = (custom_mode >> 24) & 0xFF
    if main == MAIN_AUTO:
        name = _AUTO_SUB_NAMES.get(sub)
    elif main == MAIN_POSCTL:
        name = _POSCTL_SUB_NAMES.get(sub)
    else:
        name = _MAIN_NAMES.get(main)
    return name if name is not None else f"MODE {main}/{sub}"


def px4_custom_mode(main: int, sub: int = 0) -> int:
    """The ``custom_mode`` word for a PX4 main/sub mode (the inverse of the decoding above)."""
    return ((main & 0xFF) << 16) | ((sub & 0xFF) << 24)


def is_armed(base_mode: int) -> bool:
    return bool(base_mode & MAV_MODE_FLAG_SAFETY_ARMED)


def system_status_name(system_status: int) -> str:
    """Name of a ``MAV_STATE`` value (``"STANDBY"``, ``"ACTIVE"``, ``"CRITICAL"``...)."""
    return _SYSTEM_STATUS_NAMES.get(system_status, f"STATE {system_status}")
