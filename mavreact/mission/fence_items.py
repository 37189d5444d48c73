"""Geofence and rally point items (``MAV_MISSION_TYPE_FENCE`` / ``MAV_MISSION_TYPE_RALLY``):
which commands each type holds and the checks an uploaded item and a whole upload must pass.

A fence is a list of ``MISSION_ITEM_INT`` in a global frame:
- polygon vertices (``NAV_FENCE_POLYGON_VERTEX_INCLUSION`` 5001 / ``_EXCLUSION`` 5002):
  ``param1`` is the polygon's vertex count, the same on each of its consecutive vertices
  (at least 3, as PX4's mission manager requires);
- circles (``NAV_FENCE_CIRCLE_INCLUSION`` 5003 / ``_EXCLUSION`` 5004): ``param1`` the radius (m);
- an optional return point (``NAV_FENCE_RETURN_POINT`` 5000), stored but not flown (as PX4).
Rally points are ``NAV_RALLY_POINT`` (5100) items: latitude, longitude, altitude.

Altitudes of fence items are not used (PX4 ignores them too); ``autocontinue`` and
``current`` mean nothing here and are kept as uploaded (MAVSDK sends ``autocontinue`` 0).
Pure functions returning ``mavreact.mission.validate.Verdict``.
"""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from sitl.units import e7_to_deg

from .items import (
    GLOBAL_FRAMES,
    MISSION_TYPE_FENCE,
    MISSION_TYPE_MISSION,
    MISSION_TYPE_RALLY,
    MissionItem,
)
from .validate import ACCEPT, MissionResult, Verdict, validate_item, validate_mission

FENCE_RETURN_POINT = mavlink.MAV_CMD_NAV_FENCE_RETURN_POINT  # 5000
FENCE_POLYGON_INCLUSION = mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION  # 5001
FENCE_POLYGON_EXCLUSION = mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION  # 5002
FENCE_CIRCLE_INCLUSION = mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION  # 5003
FENCE_CIRCLE_EXCLUSION = mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION  # 5004
RALLY_POINT = mavlink.MAV_CMD_NAV_RALLY_POINT  # 5100

POLYGON_COMMANDS = frozenset({FENCE_POLYGON_INCLUSION, FENCE_POLYGON_EXCLUSION})
CIRCLE_COMMANDS = frozenset({FENCE_CIRCLE_INCLUSION, FENCE_CIRCLE_EXCLUSION})
INCLUSION_COMMANDS = frozenset({FENCE_POLYGON_INCLUSION, FENCE_CIRCLE_INCLUSION})
FENCE_COMMANDS = POLYGON_COMMANDS | CIRCLE_COMMANDS | {FENCE_RETURN_POINT}
MIN_POLYGON_VERTICES = 3
MAX_CIRCLE_RADIUS_M = 100_000.0


def _command_label(command: int) -> str:
    entry = mavlink.enums["MAV_CMD"].get(command)
    return entry.name if entry is not None else "not a MAVLink command"


def _latlon(item: MissionItem) -> Verdict | None:
    if item.frame not in GLOBAL_FRAMES:
        entry = mavlink.enums["MAV_FRAME"].get(item.frame)
        label = entry.name if entry is not None else "unknown"
        return Verdict(MissionResult.UNSUPPORTED_FRAME,
                       f"item {item.seq}: frame {item.frame} ({label}): fence and rally items need a global frame")
    lat, lon = e7_to_deg(item.x), e7_to_deg(item.y)
    if not math.isfinite(item.x) or not -90.0 <= lat <= 90.0:
        return Verdict(MissionResult.INVALID_PARAM5_X, f"item {item.seq}: latitude {lat!r} is outside [-90, 90] deg")
    if not math.isfinite(item.y) or not -180.0 <= lon <= 180.0:
        return Verdict(MissionResult.INVALID_PARAM6_Y, f"item {item.seq}: longitude {lon!r} is outside [-180, 180] deg")
    # latitude and longitude 0, 0 is a place: PX4's mission manager (``mavlink_mission.cpp``)
    # stores a fence or rally item's x, y as they come, and so do we (MAVSDK 3.x's geofence
    # example uploads a circle there)
    return None


def validate_fence_item(item: MissionItem, count: int, home=None) -> Verdict:
    """May ``item`` be stored as a fence item? (Same signature as ``validate.validate_item``.)"""
    if item.command not in FENCE_COMMANDS:
        return Verdict(MissionResult.UNSUPPORTED, f"item {item.seq}: command {item.command} "
                       f"({_command_label(item.command)}) is not a fence item")
    bad = _latlon(item)
    if bad is not None:
        return bad
    if item.command in POLYGON_COMMANDS:
        n = item.param1
        if not math.isfinite(n) or n != int(n) or n < MIN_POLYGON_VERTICES:
            return Verdict(MissionResult.INVALID_PARAM1, f"item {item.seq}: vertex count {n!r}: a polygon needs a "
                           f"whole number of at least {MIN_POLYGON_VERTICES} vertices")
        if n > count:
            return Verdict(MissionResult.INVALID_PARAM1, f"item {item.seq}: a polygon of {int(n)} vertices "
                           f"in a fence of {count} items")
    elif item.command in CIRCLE_COMMANDS:
        r = item.param1
        if not math.isfinite(r) or not 0.0 < r <= MAX_CIRCLE_RADIUS_M:
            return Verdict(MissionResult.INVALID_PARAM1, f"item {item.seq}: circle radius {r!r} m must be in "
                           f"(0, {MAX_CIRCLE_RADIUS_M:g}]")
    return ACCEPT


def validate_fence(items, home=None) -> Verdict:
    """Whole-fence checks: sequence 0..n-1, every item, and each polygon's vertices consecutive,
    of one kind and all giving the same vertex count."""
    count = len(items)
    for index, item in enumerate(items):
        if item.seq != index:
            return Verdict(MissionResult.INVALID_SEQUENCE, f"item at position {index} has sequence number {item.seq}")
        verdict = validate_fence_item(item, count, home)
        if not verdict.ok:
            return verdict
    i = 0
    while i < count:
        first = items[i]
        if first.command not in POLYGON_COMMANDS:
            i += 1
            continue
        n = int(first.param1)
        run = items[i:i + n]
        for vertex in run:
            if vertex.command != first.command or int(vertex.param1) != n:
                return Verdict(MissionResult.INVALID_PARAM1,
                               f"item {vertex.seq}: the polygon starting at item {first.seq} has {n} vertices, "
                               f"but item {vertex.seq} is not one of them ({_command_label(vertex.command)}, "
                               f"count {vertex.param1:g})")
        if len(run) < n:
            return Verdict(MissionResult.INVALID_PARAM1, f"item {first.seq}: the polygon has {n} vertices, "
                           f"the fence ends after {len(run)}")
        i += n
    return ACCEPT


def validate_rally_item(item: MissionItem, count: int, home=None) -> Verdict:
    """May ``item`` be stored as a rally point?"""
    if item.command != RALLY_POINT:
        return Verdict(MissionResult.UNSUPPORTED, f"item {item.seq}: command {item.command} "
                       f"({_command_label(item.command)}) is not a rally point (NAV_RALLY_POINT, 5100)")
    bad = _latlon(item)
    if bad is not None:
        return bad
    if not math.isfinite(item.z):
        return Verdict(MissionResult.INVALID_PARAM7, f"item {item.seq}: altitude must be a finite number, got {item.z!r}")
    return ACCEPT


def validate_rally(items, home=None) -> Verdict:
    for index, item in enumerate(items):
        if item.seq != index:
            return Verdict(MissionResult.INVALID_SEQUENCE, f"item at position {index} has sequence number {item.seq}")
        verdict = validate_rally_item(item, len(items), home)
        if not verdict.ok:
            return verdict
    return ACCEPT


#: mission type -> (check of one item, check of the whole upload)
VALIDATORS = {
    MISSION_TYPE_MISSION: (validate_item, validate_mission),
    MISSION_TYPE_FENCE: (validate_fence_item, validate_fence),
    MISSION_TYPE_RALLY: (validate_rally_item, validate_rally),
}
