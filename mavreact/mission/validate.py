"""Per-item checks of an uploaded mission: each failure is a ``MAV_MISSION_RESULT`` and a reason.

``validate_item`` answers the question the vehicle's mission service asks for every
``MISSION_ITEM_INT`` it receives: may this item be stored? The result names the first field
that is wrong (``INVALID_PARAM1..4`` for param1..4, ``INVALID_PARAM5..7`` for x, y, z as
MAVLink numbers them), and the reason is one line fit for a ``STATUSTEXT`` (at most 50
characters is not required: the service splits long texts).

Parameters the vehicle does not act on are not checked: they are stored and come back on
download exactly as uploaded.
"""
from __future__ import annotations

import enum
import math
from typing import NamedTuple

from pymavlink.dialects.v20 import common as mavlink

from sitl.geodesy import Home

from . import geo
from .items import (
    DO_CHANGE_SPEED,
    DO_COMMANDS,
    DO_JUMP,
    FRAME_LOCAL_NED,
    GLOBAL_FRAMES,
    NAV_LAND,
    NAV_LOITER_TIME,
    NAV_LOITER_TURNS,
    NAV_RETURN_TO_LAUNCH,
    NAV_TAKEOFF,
    NAV_WAYPOINT,
    RELATIVE_ALT_FRAMES,
    SUPPORTED_COMMANDS,
    SUPPORTED_FRAMES,
    MissionItem,
)

MAX_DISTANCE_FROM_HOME_M = 10_000.0
MAX_LOITER_RADIUS_M = 1_000.0
MAX_LOITER_TURNS = 1_000.0
MAX_SPEED_M_S = 20.0


class MissionResult(enum.IntEnum):
    """MAVLink's ``MAV_MISSION_RESULT``."""

    ACCEPTED = mavlink.MAV_MISSION_ACCEPTED
    ERROR = mavlink.MAV_MISSION_ERROR
    UNSUPPORTED_FRAME = mavlink.MAV_MISSION_UNSUPPORTED_FRAME
    UNSUPPORTED = mavlink.MAV_MISSION_UNSUPPORTED
    NO_SPACE = mavlink.MAV_MISSION_NO_SPACE
    INVALID = mavlink.MAV_MISSION_INVALID
    INVALID_PARAM1 = mavlink.MAV_MISSION_INVALID_PARAM1
    INVALID_PARAM2 = mavlink.MAV_MISSION_INVALID_PARAM2
    INVALID_PARAM3 = mavlink.MAV_MISSION_INVALID_PARAM3
    INVALID_PARAM4 = mavlink.MAV_MISSION_INVALID_PARAM4
    INVALID_PARAM5 = mavlink.MAV_MISSION_INVALID_PARAM5_X
    INVALID_PARAM6 = mavlink.MAV_MISSION_INVALID_PARAM6_Y
    INVALID_PARAM7 = mavlink.MAV_MISSION_INVALID_PARAM7
    INVALID_SEQUENCE = mavlink.MAV_MISSION_INVALID_SEQUENCE
    DENIED = mavlink.MAV_MISSION_DENIED
    OPERATION_CANCELLED = mavlink.MAV_MISSION_OPERATION_CANCELLED


class Verdict(NamedTuple):
    result: MissionResult
    reason: str = ""

    @property
    def ok(self) -> bool:
        return self.result is MissionResult.ACCEPTED


ACCEPT = Verdict(MissionResult.ACCEPTED)
_PARAM_RESULT = {1: MissionResult.INVALID_PARAM1, 2: MissionResult.INVALID_PARAM2, 3: MissionResult.INVALID_PARAM3,
                 4: MissionResult.INVALID_PARAM4, 5: MissionResult.INVALID_PARAM5, 6: MissionResult.INVALID_PARAM6,
                 7: MissionResult.INVALID_PARAM7}
_PARAM_NAME = {1: "param1", 2: "param2", 3: "param3", 4: "param4", 5: "x", 6: "y", 7: "z"}


def _bad(item: MissionItem, index: int, what: str) -> Verdict:
    return Verdict(_PARAM_RESULT[index], f"item {item.seq} {_PARAM_NAME[index]}: {what}")


def _value(item: MissionItem, index: int) -> float:
    return (item.param1, item.param2, item.param3, item.param4, item.x, item.y, item.z)[index - 1]


def _finite_at_least(item, index, low, what, nan_ok=False) -> Verdict | None:
    v = _value(item, index)
    if nan_ok and math.isnan(v):
        return None
    if not math.isfinite(v) or v < low:
        return _bad(item, index, f"{what} must be a finite number >= {low:g}, got {v!r}")
    return None


def _position(item: MissionItem, home: Home | None, needs_horizontal: bool) -> Verdict | None:
    """x/y/z checks shared by every positional command."""
    if item.frame in GLOBAL_FRAMES:
        lat, lon = item.x / 1e7, item.y / 1e7
        if not math.isfinite(item.x) or not -90.0 <= lat <= 90.0:
            return _bad(item, 5, f"latitude {lat!r} is outside [-90, 90] deg")
        if not math.isfinite(item.y) or not -180.0 <= lon <= 180.0:
            return _bad(item, 6, f"longitude {lon!r} is outside [-180, 180] deg")
        if needs_horizontal and not geo.has_horizontal(item):
            return _bad(item, 5, "latitude and longitude 0, 0 is not a waypoint")
        if home is not None:
            dist = geo.distance_from_home_m(item, home)
            if dist > MAX_DISTANCE_FROM_HOME_M:
                return _bad(item, 5, f"{dist / 1000:.1f} km from home, the limit is {MAX_DISTANCE_FROM_HOME_M / 1000:g} km")
    elif item.frame == FRAME_LOCAL_NED:
        for index in (5, 6):
            v = _value(item, index)
            if not math.isfinite(v) or abs(v) > MAX_DISTANCE_FROM_HOME_M:
                return _bad(item, index, f"{v!r} m is not within {MAX_DISTANCE_FROM_HOME_M:g} m of home")
    if not math.isfinite(item.z):
        return _bad(item, 7, f"altitude must be a finite number, got {item.z!r}")
    return None


def _takeoff_altitude(item: MissionItem, home: Home | None) -> Verdict | None:
    if item.frame in RELATIVE_ALT_FRAMES and item.z <= 0.0:
        return _bad(item, 7, f"takeoff altitude {item.z:g} m must be above home (> 0)")
    if item.frame == FRAME_LOCAL_NED and item.z >= 0.0:
        return _bad(item, 7, f"takeoff down {item.z:g} m must be above home (< 0 in NED)")
    if item.frame in GLOBAL_FRAMES - RELATIVE_ALT_FRAMES and home is not None and item.z <= home.alt_m:
        return _bad(item, 7, f"takeoff altitude {item.z:g} m AMSL must be above home ({home.alt_m:g} m)")
    return None


def _check_waypoint(item, count, home):
    return (_finite_at_least(item, 1, 0.0, "hold time (s)")
            or _finite_at_least(item, 2, 0.0, "acceptance radius (m)")
            or _yaw(item) or _position(item, home, needs_horizontal=True))


def _check_takeoff(item, count, home):
    return _yaw(item) or _position(item, home, needs_horizontal=False) or _takeoff_altitude(item, home)


def _check_land(item, count, home):
    return _yaw(item) or _position(item, home, needs_horizontal=False)


def _check_loiter_time(item, count, home):
    return _finite_at_least(item, 1, 0.0, "loiter time (s)") or _position(item, home, needs_horizontal=False)


def _check_loiter_turns(item, count, home):
    turns, radius = item.param1, item.param3
    if not math.isfinite(turns) or not 0.0 < turns <= MAX_LOITER_TURNS:
        return _bad(item, 1, f"turns must be in (0, {MAX_LOITER_TURNS:g}], got {turns!r}")
    if not math.isfinite(radius) or not 0.5 <= abs(radius) <= MAX_LOITER_RADIUS_M:
        return _bad(item, 3, f"loiter radius must be 0.5 to {MAX_LOITER_RADIUS_M:g} m (sign: direction), got {radius!r}")
    return _position(item, home, needs_horizontal=False)


def _check_rtl(item, count, home):
    return None


def _check_jump(item, count, home):
    target, repeat = item.param1, item.param2
    if not math.isfinite(target) or target != int(target) or not 0 <= target < count:
        return _bad(item, 1, f"jump target {target!r} is not an item of this {count}-item mission")
    if int(target) == item.seq:
        return _bad(item, 1, "a jump to itself never ends")
    if not math.isfinite(repeat) or repeat != int(repeat) or repeat < -1:
        return _bad(item, 2, f"repeat count must be a whole number >= 0 (or -1: forever), got {repeat!r}")
    return None


def _check_change_speed(item, count, home):
    kind, speed = item.param1, item.param2
    if not math.isfinite(kind) or kind not in (0.0, 1.0, 2.0, 3.0):
        return _bad(item, 1, f"speed type must be 0 (air), 1 (ground), 2 (climb) or 3 (descent), got {kind!r}")
    if speed in (-1.0, -2.0):
        return None
    if not math.isfinite(speed) or not 0.0 < speed <= MAX_SPEED_M_S:
        return _bad(item, 2, f"speed must be in (0, {MAX_SPEED_M_S:g}] m/s, or -1 (no change), -2 (default), got {speed!r}")
    return None


def _yaw(item: MissionItem) -> Verdict | None:
    if math.isinf(item.param4):
        return _bad(item, 4, f"yaw must be finite degrees or NaN (keep heading), got {item.param4!r}")
    return None


_CHECKS = {
    NAV_WAYPOINT: _check_waypoint, NAV_TAKEOFF: _check_takeoff, NAV_LAND: _check_land,
    NAV_LOITER_TIME: _check_loiter_time, NAV_LOITER_TURNS: _check_loiter_turns,
    NAV_RETURN_TO_LAUNCH: _check_rtl, DO_JUMP: _check_jump, DO_CHANGE_SPEED: _check_change_speed,
}
assert set(_CHECKS) == set(SUPPORTED_COMMANDS)


def validate_item(item: MissionItem, count: int, home: Home | None = None) -> Verdict:
    """May ``item`` (of a ``count``-item mission) be stored? ``home`` enables distance checks."""
    if item.command not in SUPPORTED_COMMANDS:
        name = mavlink.enums["MAV_CMD"].get(item.command)
        label = name.name if name is not None else "unknown"
        return Verdict(MissionResult.UNSUPPORTED, f"item {item.seq}: command {item.command} ({label}) is not supported")
    positional = item.command not in DO_COMMANDS and item.command != NAV_RETURN_TO_LAUNCH
    if item.frame not in SUPPORTED_FRAMES or (positional and item.frame not in GLOBAL_FRAMES | {FRAME_LOCAL_NED}):
        name = mavlink.enums["MAV_FRAME"].get(item.frame)
        label = name.name if name is not None else "unknown"
        return Verdict(MissionResult.UNSUPPORTED_FRAME,
                       f"item {item.seq}: frame {item.frame} ({label}) is not supported for this command")
    if item.autocontinue == 0:
        return Verdict(MissionResult.UNSUPPORTED, f"item {item.seq}: autocontinue 0 (stop and wait) is not supported")
    return _CHECKS[item.command](item, count, home) or ACCEPT


def validate_mission(items, home: Home | None = None) -> Verdict:
    """Whole-mission checks: sequence numbers 0..n-1 in order, then every item."""
    count = len(items)
    for index, item in enumerate(items):
        if item.seq != index:
            return Verdict(MissionResult.INVALID_SEQUENCE, f"item at position {index} has sequence number {item.seq}")
        verdict = validate_item(item, count, home)
        if not verdict.ok:
            return verdict
    return ACCEPT


def result_name(result: int) -> str:
    """``MAV_MISSION_INVALID_PARAM1`` style name of a result code (``UNKNOWN(n)`` if not one)."""
    entry = mavlink.enums["MAV_MISSION_RESULT"].get(int(result))
    return entry.name if entry is not None else f"UNKNOWN({int(result)})"
