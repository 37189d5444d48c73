"""Flight modes and PX4's custom-mode encoding (``px4_custom_mode.h``), so that QGroundControl,
MAVProxy and MAVSDK show the right names.

``HEARTBEAT.custom_mode`` is a union ``{uint16 reserved; uint8 main_mode; uint8 sub_mode}``:
``custom_mode = main << 16 | sub << 24``. ``base_mode`` carries CUSTOM_MODE_ENABLED always,
SAFETY_ARMED when armed and, as PX4's ``get_mavlink_navigation_mode`` sends them,
AUTO|GUIDED|STABILIZE for the autonomous modes (auto and offboard), MANUAL_INPUT|STABILIZE for
the stick modes (stabilized, altitude) and MANUAL_INPUT|STABILIZE|GUIDED for position and orbit.
"""
from __future__ import annotations

import enum

MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_AUTO_ENABLED = 4
MAV_MODE_FLAG_GUIDED_ENABLED = 8
MAV_MODE_FLAG_STABILIZE_ENABLED = 16
MAV_MODE_FLAG_MANUAL_INPUT_ENABLED = 64
MAV_MODE_FLAG_SAFETY_ARMED = 128
AUTO_MODE_FLAGS = MAV_MODE_FLAG_AUTO_ENABLED | MAV_MODE_FLAG_GUIDED_ENABLED | MAV_MODE_FLAG_STABILIZE_ENABLED
STICK_MODE_FLAGS = MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | MAV_MODE_FLAG_STABILIZE_ENABLED
POSCTL_SUB_ORBIT = 1  # PX4_CUSTOM_SUB_MODE_POSCTL_ORBIT


class MainMode(enum.IntEnum):
    """``PX4_CUSTOM_MAIN_MODE``."""

    MANUAL = 1
    ALTCTL = 2
    POSCTL = 3
    AUTO = 4
    ACRO = 5
    OFFBOARD = 6
    STABILIZED = 7
    RATTITUDE = 8
    SIMPLE = 9
    TERMINATION = 10


class AutoSubMode(enum.IntEnum):
    """``PX4_CUSTOM_SUB_MODE_AUTO``."""

    READY = 1
    TAKEOFF = 2
    LOITER = 3
    MISSION = 4
    RTL = 5
    LAND = 6
    FOLLOW_TARGET = 8
    PRECLAND = 9


class FlightMode(enum.Enum):
    """The modes this vehicle flies, with their PX4 (main, sub) encoding."""

    HOLD = (MainMode.AUTO, AutoSubMode.LOITER)
    TAKEOFF = (MainMode.AUTO, AutoSubMode.TAKEOFF)
    LAND = (MainMode.AUTO, AutoSubMode.LAND)
    RETURN = (MainMode.AUTO, AutoSubMode.RTL)
    MISSION = (MainMode.AUTO, AutoSubMode.MISSION)
    OFFBOARD = (MainMode.OFFBOARD, 0)
    FOLLOW = (MainMode.AUTO, AutoSubMode.FOLLOW_TARGET)
    ORBIT = (MainMode.POSCTL, POSCTL_SUB_ORBIT)
    POSITION = (MainMode.POSCTL, 0)
    ALTITUDE = (MainMode.ALTCTL, 0)
    STABILIZED = (MainMode.STABILIZED, 0)

    @property
    def main_mode(self) -> int:
        return int(self.value[0])

    @property
    def sub_mode(self) -> int:
        return int(self.value[1])

    @property
    def custom_mode(self) -> int:
        """The 32-bit ``HEARTBEAT.custom_mode``."""
        return encode_custom_mode(self.main_mode, self.sub_mode)

    @property
    def label(self) -> str:
        """The name PX4's ground stations show (QGroundControl's)."""
        return _LABELS[self]


_LABELS = {
    FlightMode.HOLD: "Hold", FlightMode.TAKEOFF: "Takeoff", FlightMode.LAND: "Land",
    FlightMode.RETURN: "Return", FlightMode.MISSION: "Mission", FlightMode.OFFBOARD: "Offboard",
    FlightMode.FOLLOW: "Follow Me", FlightMode.ORBIT: "Orbit", FlightMode.POSITION: "Position",
    FlightMode.ALTITUDE: "Altitude", FlightMode.STABILIZED: "Stabilized",
}

# the modes flown on MANUAL_CONTROL sticks (they need a fresh stick stream, COM_RC_LOSS_T)
STICK_MODES = frozenset({FlightMode.POSITION, FlightMode.ALTITUDE, FlightMode.STABILIZED})


def encode_custom_mode(main_mode: int, sub_mode: int = 0) -> int:
    return ((int(main_mode) & 0xFF) << 16) | ((int(sub_mode) & 0xFF) << 24)


def decode_custom_mode(custom_mode: int) -> tuple[int, int]:
    """``(main_mode, sub_mode)`` of a 32-bit custom mode."""
    return (int(custom_mode) >> 16) & 0xFF, (int(custom_mode) >> 24) & 0xFF


def mode_from_px4(main_mode: int, sub_mode: int) -> FlightMode | None:
    """The flight mode a PX4 (main, sub) pair selects, or None if this vehicle has none.

    Like PX4, a sub mode is ignored outside AUTO and POSCTL (where sub mode 1 is orbit), AUTO
    with sub mode 0 (or READY) means the current auto mode's default: hold, and MANUAL is
    stabilized on a multicopter."""
    main_mode, sub_mode = int(main_mode), int(sub_mode)
    simple = {MainMode.OFFBOARD: FlightMode.OFFBOARD, MainMode.ALTCTL: FlightMode.ALTITUDE,
              MainMode.STABILIZED: FlightMode.STABILIZED, MainMode.MANUAL: FlightMode.STABILIZED}
    if main_mode in simple:
        return simple[main_mode]
    if main_mode == MainMode.POSCTL:
        return FlightMode.ORBIT if sub_mode == POSCTL_SUB_ORBIT else FlightMode.POSITION
    if main_mode != MainMode.AUTO:
        return None
    if sub_mode in (0, AutoSubMode.READY):
        return FlightMode.HOLD
    for mode in FlightMode:
        if mode.main_mode == MainMode.AUTO and mode.sub_mode == sub_mode:
            return mode
    return None


def base_mode(mode: FlightMode, armed: bool) -> int:
    """``HEARTBEAT.base_mode`` as PX4 sends it."""
    if mode.main_mode == MainMode.POSCTL:
        flags = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | STICK_MODE_FLAGS | MAV_MODE_FLAG_GUIDED_ENABLED
    elif mode in STICK_MODES:
        flags = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | STICK_MODE_FLAGS
    else:
        flags = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | AUTO_MODE_FLAGS
    if armed:
        flags |= MAV_MODE_FLAG_SAFETY_ARMED
    return flags


def heartbeat_mode_fields(mode: FlightMode, armed: bool) -> tuple[int, int]:
    """``(base_mode, custom_mode)`` of the HEARTBEAT."""
    return base_mode(mode, armed), mode.custom_mode


class LandedState(enum.IntEnum):
    """``MAV_LANDED_STATE``."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4
