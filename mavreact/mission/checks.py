"""The verdict on one mission item (a ``MAV_MISSION_RESULT`` and a one-line reason) and the
per-command checks the command table (``mavreact.mission.commands``) points at.

A check is ``check(item, count, home) -> Verdict | None`` (None: nothing wrong); it names the
first field that is wrong (``INVALID_PARAM1..4`` for param1..4, ``INVALID_PARAM5..7`` for x,
y, z as MAVLink numbers them). Parameters the vehicle does not act on are not checked: they are
stored and come back on download exactly as uploaded.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from pymavlink.dialects.v20 import common as mavlink

from mavreact.protocol.enums import MissionResult
from sitl.geodesy import Home
from sitl.units import e7_to_deg

from .items import FRAME_LOCAL_NED, GLOBAL_FRAMES, RELATIVE_ALT_FRAMES, TERRAIN_FRAMES, MissionItem

MAX_LOITER_RADIUS_M = 1_000.0
MAX_LOITER_TURNS = 1_000.0
MAX_SPEED_M_S = 20.0  # DO_CHANGE_SPEED asks are flown at most this fast (PX4 clamps to its maximum)
MAX_DELAY_S = 86_400.0
MAX_LOCAL_M = 10_000.0


class Verdict(NamedTuple):
    result: MissionResult
    reason: str = ""

    @property
    def ok(self) -> bool:
        return self.result is MissionResult.ACCEPTED

    @property
    def field(self) -> str:
        """The item field the verdict is about (``param1``.. ``z``), or "" for the whole item."""
        return FIELD_OF_RESULT.get(self.result, "")


ACCEPT = Verdict(MissionResult.ACCEPTED)
PARAM_RESULT = {1: MissionResult.INVALID_PARAM1, 2: MissionResult.INVALID_PARAM2, 3: MissionResult.INVALID_PARAM3,
                4: MissionResult.INVALID_PARAM4, 5: MissionResult.INVALID_PARAM5_X, 6: MissionResult.INVALID_PARAM6_Y,
                7: MissionResult.INVALID_PARAM7}
PARAM_NAME = {1: "param1", 2: "param2", 3: "param3", 4: "param4", 5: "x", 6: "y", 7: "z"}
FIELD_OF_RESULT = {PARAM_RESULT[k]: PARAM_NAME[k] for k in PARAM_RESULT}


def result_name(result: int) -> str:
    """``MAV_MISSION_INVALID_PARAM1`` style name of a result code (``UNKNOWN(n)`` if not one)."""
    entry = mavlink.enums["MAV_MISSION_RESULT"].get(int(result))
    return entry.name if entry is not None else f"UNKNOWN({int(result)})"


def bad(item: MissionItem, index: int, what: str) -> Verdict:
    return Verdict(PARAM_RESULT[index], f"item {item.seq} {PARAM_NAME[index]}: {what}")


def value(item: MissionItem, index: int) -> float:
    return (item.param1, item.param2, item.param3, item.param4, item.x, item.y, item.z)[index - 1]


def at_least(item, index, low, what, nan_ok=False) -> Verdict | None:
    v = value(item, index)
    if nan_ok and math.isnan(v):
        return None
    if not math.isfinite(v) or v < low:
        return bad(item, index, f"{what} must be a finite number >= {low:g}, got {v!r}")
    return None


def whole(item, index, what, low=None, high=None) -> Verdict | None:
    v = value(item, index)
    if not math.isfinite(v) or v != int(v) or (low is not None and v < low) or (high is not None and v > high):
        span = f" in {low:g}..{high:g}" if low is not None and high is not None else (
            f" >= {low:g}" if low is not None else "")
        return bad(item, index, f"{what} must be a whole number{span}, got {v!r}")
    return None


def position(item: MissionItem, needs_horizontal: bool, altitude: bool = True) -> Verdict | None:
    """x/y/z checks shared by every positional command (the frame is checked before)."""
    if item.frame in GLOBAL_FRAMES:
        lat, lon = e7_to_deg(item.x), e7_to_deg(item.y)
        if not math.isfinite(item.x) or not -90.0 <= lat <= 90.0:
            return bad(item, 5, f"latitude {lat!r} is outside [-90, 90] deg")
        if not math.isfinite(item.y) or not -180.0 <= lon <= 180.0:
            return bad(item, 6, f"longitude {lon!r} is outside [-180, 180] deg")
        if needs_horizontal and item.x == 0 and item.y == 0:
            return bad(item, 5, "latitude and longitude 0, 0 is not a waypoint")
    elif item.frame == FRAME_LOCAL_NED:
        for index in (5, 6):
            v = value(item, index)
            if not math.isfinite(v) or abs(v) > MAX_LOCAL_M:
                return bad(item, index, f"{v!r} m is not within {MAX_LOCAL_M:g} m of the origin")
    if altitude and not math.isfinite(item.z):
        return bad(item, 7, f"altitude must be a finite number, got {item.z!r}")
    return None


def yaw(item: MissionItem) -> Verdict | None:
    if math.isinf(item.param4):
        return bad(item, 4, f"yaw must be finite degrees or NaN (keep heading), got {item.param4!r}")
    return None


# ----------------------------------------------------------------------- per command
def nothing(item, count, home):
    return None


def roi(item, count, home):
    return position(item, needs_horizontal=False)


def set_home(item, count, home):
    """DO_SET_HOME: param1 = 1 (here) reads no position; else the new home's point, in a global frame."""
    if item.param1 == 1:
        return None
    if item.param1 != 0:
        return bad(item, 1, f"use current must be 1 (here) or 0 (the item's point), got {item.param1!r}")
    if item.frame not in GLOBAL_FRAMES:
        return bad(item, 5, f"a new home needs a global frame (param1 = 0), got frame {item.frame}")
    return position(item, needs_horizontal=True)


def waypoint(item, count, home):
    return (at_least(item, 1, 0.0, "hold time (s)") or at_least(item, 2, 0.0, "acceptance radius (m)")
            or yaw(item) or position(item, needs_horizontal=False))


def spline(item, count, home):
    return at_least(item, 1, 0.0, "hold time (s)") or position(item, needs_horizontal=True)


def takeoff(item, count, home):
    found = yaw(item) or position(item, needs_horizontal=False)
    if found:
        return found
    if item.frame in RELATIVE_ALT_FRAMES | TERRAIN_FRAMES and item.z <= 0.0:
        return bad(item, 7, f"takeoff altitude {item.z:g} m must be above home (> 0)")
    if item.frame == FRAME_LOCAL_NED and item.z >= 0.0:
        return bad(item, 7, f"takeoff down {item.z:g} m must be above home (< 0 in NED)")
    return None  # an AMSL altitude against home is a question of flying from there: ``takeoff_below_home``


def takeoff_below_home(item: MissionItem, home: Home) -> str:
    """"" or why an AMSL takeoff cannot be flown from ``home`` (at or below it)."""
    amsl = GLOBAL_FRAMES - RELATIVE_ALT_FRAMES - TERRAIN_FRAMES
    if item.command == mavlink.MAV_CMD_NAV_TAKEOFF and item.frame in amsl and item.z <= home.alt_m:
        return f"item {item.seq}: takeoff altitude {item.z:g} m AMSL must be above home ({home.alt_m:g} m)"
    return ""


def land(item, count, home):
    return yaw(item) or position(item, needs_horizontal=False, altitude=False)


def loiter_time(item, count, home):
    return at_least(item, 1, 0.0, "loiter time (s)") or position(item, needs_horizontal=False)


def loiter_unlim(item, count, home):
    return yaw(item) or position(item, needs_horizontal=False)


def loiter_to_alt(item, count, home):
    return position(item, needs_horizontal=False)


def loiter_turns(item, count, home):
    turns, radius = item.param1, item.param3
    if not math.isfinite(turns) or not 0.0 < turns <= MAX_LOITER_TURNS:
        return bad(item, 1, f"turns must be in (0, {MAX_LOITER_TURNS:g}], got {turns!r}")
    if not math.isfinite(radius) or not 0.5 <= abs(radius) <= MAX_LOITER_RADIUS_M:
        return bad(item, 3, f"loiter radius must be 0.5 to {MAX_LOITER_RADIUS_M:g} m (sign: direction), got {radius!r}")
    return position(item, needs_horizontal=False)


def payload_place(item, count, home):
    return at_least(item, 1, 0.0, "maximum descent (m)") or position(item, needs_horizontal=False)


def delay(item, count, home):
    d = item.param1
    if not math.isfinite(d) or d > MAX_DELAY_S:
        return bad(item, 1, f"delay must be a number of seconds up to {MAX_DELAY_S:g}, got {d!r}")
    if d < 0:  # NAV_DELAY: wait for a time of day
        for index, top in ((2, 23), (3, 59), (4, 59)):
            v = value(item, index)
            if not (math.isnan(v) or v == -1 or (math.isfinite(v) and 0 <= v <= top and v == int(v))):
                return bad(item, index, f"time of day field must be 0..{top} (or -1 / NaN: any), got {v!r}")
    return None


def condition_yaw(item, count, home):
    angle, rate, direction, relative = item.param1, item.param2, item.param3, item.param4
    if not math.isfinite(angle):
        return bad(item, 1, f"angle must be finite degrees, got {angle!r}")
    if not (math.isnan(rate) or (math.isfinite(rate) and rate >= 0)):
        return bad(item, 2, f"rate must be >= 0 deg/s (0: the default), got {rate!r}")
    if not (math.isnan(direction) or direction in (-1.0, 0.0, 1.0)):
        return bad(item, 3, f"direction must be -1 (counter-clockwise), 1 (clockwise) or 0, got {direction!r}")
    if not (math.isnan(relative) or relative in (0.0, 1.0)):
        return bad(item, 4, f"relative must be 0 (absolute) or 1 (relative), got {relative!r}")
    return None


def condition_delay(item, count, home):
    d = item.param1
    if not math.isfinite(d) or d > MAX_DELAY_S:
        return bad(item, 1, f"delay must be a number of seconds up to {MAX_DELAY_S:g}, got {d!r}")
    return None  # below 0: none


def condition_distance(item, count, home):
    return at_least(item, 1, 0.0, "distance (m)")


def jump(item, count, home):
    target, repeat = item.param1, item.param2
    if not math.isfinite(target) or target != int(target) or not 0 <= target < (count if count else math.inf):
        return bad(item, 1, f"jump target {target!r} is not an item of this {count}-item mission")
    if int(target) == item.seq:
        return bad(item, 1, "a jump to itself never ends")
    if not math.isfinite(repeat) or repeat != int(repeat) or repeat < -1:
        return bad(item, 2, f"repeat count must be a whole number >= 0 (or -1: forever), got {repeat!r}")
    return None


def jump_tag(item, count, home):
    return whole(item, 1, "tag", low=0)


def do_jump_tag(item, count, home):
    return whole(item, 1, "tag", low=0) or whole(item, 2, "repeat count", low=-1)


def set_mission_current(item, count, home):
    target = item.param1
    if not math.isfinite(target) or target != int(target) or not -1 <= target < (count if count else math.inf):
        return bad(item, 1, f"item {target!r} is not an item of this {count}-item mission")
    if int(target) == item.seq:
        return bad(item, 1, "setting the current item to itself never ends")
    return None


def change_speed(item, count, home):
    kind, speed = item.param1, item.param2
    if not math.isfinite(kind) or kind not in (0.0, 1.0, 2.0, 3.0):
        return bad(item, 1, f"speed type must be 0 (air), 1 (ground), 2 (climb) or 3 (descent), got {kind!r}")
    if speed in (-1.0, -2.0):
        return None
    if not math.isfinite(speed) or not speed > 0.0:
        return bad(item, 2, f"speed must be > 0 m/s, or -1 (no change), -2 (default), got {speed!r}")
    return None


def vtol_transition(item, count, home):
    if item.param1 == mavlink.MAV_VTOL_STATE_FW:
        return bad(item, 1, "a transition to fixed-wing: this vehicle is a quadrotor (MAV_TYPE_QUADROTOR)")
    if item.param1 != mavlink.MAV_VTOL_STATE_MC:
        return bad(item, 1, f"transition state must be 3 (multicopter) or 4 (fixed-wing), got {item.param1!r}")
    return None


def distance_from_home(items, home: Home, limit_m: float) -> str:
    """"" or why the mission is too far from ``home`` to fly (PX4's feasibility check)."""
    from . import geo
    for item in items:
        below = takeoff_below_home(item, home)
        if below:
            return below
        if item.frame in GLOBAL_FRAMES and (item.x or item.y):
            d = geo.distance_from_home_m(item, home)
            if d > limit_m:
                return f"item {item.seq} is {d / 1000:.1f} km from home, the limit is {limit_m / 1000:g} km"
    return ""
