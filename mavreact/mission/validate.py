"""Checks of an uploaded (or loaded) mission: each failure is a ``MAV_MISSION_RESULT`` and a reason.

``validate_item`` answers the question the vehicle's mission service (and the file loader)
asks for every item: may this item be stored? In order, and with one reason per item: the
command must be one the command table (``mavreact.mission.commands``) loads; a positional
command needs a position frame (global, terrain or local NED; the frame of an item without a
position is not read, as ArduPilot's tools write DO items in any frame); a parameter the command
reads may be NaN only where MAVLink allows it; then the command's own check. The result names
the first field that is wrong, and the reason is one line fit for a ``STATUSTEXT``.

How far from home a mission may go is not an upload question (PX4 stores any mission and
refuses to *start* an infeasible one): ``flight_problem`` answers it at mission start.
"""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from sitl.geodesy import Home

from . import commands
from .checks import ACCEPT, PARAM_RESULT, MissionResult, Verdict, bad, distance_from_home, result_name, value
from .items import AMSL_FRAMES, FRAME_LOCAL_NED, POSITION_FRAMES, RELATIVE_ALT_FRAMES, MissionItem

MAX_DISTANCE_FROM_HOME_M = 10_000.0

__all__ = ["MissionResult", "Verdict", "ACCEPT", "result_name", "validate_item", "validate_mission", "flight_problem",
           "MAX_DISTANCE_FROM_HOME_M", "PARAM_RESULT", "start_warnings"]

# ArduCopter's ModeAuto::loc_from_cmd (mode_auto.cpp): a waypoint, spline or loiter item with
# altitude 0 (in any frame) keeps the current altitude
KEEPS_ALTITUDE_IN_ARDUCOPTER = frozenset({mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_CMD_NAV_SPLINE_WAYPOINT,
                                          mavlink.MAV_CMD_NAV_LOITER_UNLIM, mavlink.MAV_CMD_NAV_LOITER_TIME,
                                          mavlink.MAV_CMD_NAV_LOITER_TURNS})


def frame_label(frame: int) -> str:
    entry = mavlink.enums["MAV_FRAME"].get(int(frame))
    return entry.name.removeprefix("MAV_FRAME_") if entry is not None and not entry.name.endswith("ENUM_END") \
        else "not a MAVLink value"


def validate_item(item: MissionItem, count: int | None, home: Home | None = None) -> Verdict:
    """May ``item`` (of a ``count``-item mission; None: not known yet) be stored? ``home``
    checks AMSL takeoff altitudes."""
    spec = commands.get(item.command)
    if spec is None or not spec.loadable:
        return Verdict(MissionResult.UNSUPPORTED, f"item {item.seq}: command {commands.refusal(item.command)}")
    positional = spec.position is not commands.Position.NONE
    if positional and item.frame not in POSITION_FRAMES:
        return Verdict(MissionResult.UNSUPPORTED_FRAME,
                       f"item {item.seq}: frame {item.frame} ({frame_label(item.frame)}) is not supported for "
                       f"{spec.name}: use a global, terrain or local NED frame")
    for index, label in enumerate(spec.params, start=1):
        if label and index not in spec.nan_ok and math.isnan(value(item, index)):
            return bad(item, index, f"{label} is NaN (not a number)")
    return (spec.check(item, count, home) if spec.check is not None else None) or ACCEPT


def validate_mission(items, home: Home | None = None) -> Verdict:
    """Whole-mission checks: sequence numbers 0..n-1 in order, then every item, then the
    DO_JUMP_TAG targets."""
    count = len(items)
    for index, item in enumerate(items):
        if item.seq != index:
            return Verdict(MissionResult.INVALID_SEQUENCE, f"item at position {index} has sequence number {item.seq}")
        verdict = validate_item(item, count, home)
        if not verdict.ok:
            return verdict
    return jump_tags(items)


def jump_tags(items) -> Verdict:
    """Every DO_JUMP_TAG names a tag some JUMP_TAG item has."""
    tags = {int(it.param1) for it in items if it.command == mavlink.MAV_CMD_JUMP_TAG}
    for it in items:
        if it.command == mavlink.MAV_CMD_DO_JUMP_TAG and int(it.param1) not in tags:
            return bad(it, 1, f"DO_JUMP_TAG to tag {int(it.param1)}, which no JUMP_TAG item of this mission has")
    return ACCEPT


def flight_problem(items, home: Home | None, limit_m: float = MAX_DISTANCE_FROM_HOME_M) -> str:
    """"" when the mission may start from ``home``; else why not (an item too far away)."""
    if home is None:
        return ""
    positional = [it for it in items
                  if (spec := commands.get(it.command)) is not None and spec.position is not commands.Position.NONE]
    return distance_from_home(positional, home, limit_m)


def start_warnings(items, home: Home | None, acceptance_radius_m: float = 2.0) -> list[str]:
    """What PX4's ``MissionFeasibilityChecker`` says about a mission it starts (or refuses), and
    what ArduCopter would fly differently, one line each (``mission show`` lists them, the vehicle
    sends them as STATUSTEXT warnings at mission start):

    - "Waypoint N below home" (``checkHomePositionAltitude``): a positional item lower than home;
    - "Takeoff altitude too low" (``checkTakeoff``: PX4 refuses a takeoff less than the acceptance
      radius + 1 m above home; this vehicle refuses one at or below home and flies a low one,
      saying so);
    - an item held (autocontinue 0): PX4's navigator stays there until the mission is continued;
    - altitude 0 above home on a waypoint or loiter: ArduCopter keeps the current altitude
      there, PX4 (and this vehicle) flies down to home's altitude.
    """
    out: list[str] = []
    for it in items:
        spec = commands.get(it.command)
        if spec is None or spec.position is commands.Position.NONE or it.command == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            if it.autocontinue == 0 and spec is not None and spec.kind is commands.Kind.NAV:
                out.append(f"item {it.seq}: autocontinue 0: the mission holds after it until continued")
            continue
        height = _height_above_home(it, home)
        if it.command == mavlink.MAV_CMD_NAV_TAKEOFF:
            if height is not None and height <= 0:
                out.append(f"item {it.seq}: takeoff to {-height:g} m below home: the vehicle refuses to start the "
                           "mission (PX4: \"Takeoff altitude too low\")")
            elif height is not None and height - 1.0 < acceptance_radius_m:
                out.append(f"item {it.seq}: takeoff to {height:g} m above home: PX4 refuses a takeoff lower than "
                           f"{acceptance_radius_m + 1.0:g} m (acceptance radius + 1 m)")
        elif height is not None and height < 0 and it.command != mavlink.MAV_CMD_NAV_LAND:
            out.append(f"item {it.seq}: {spec.name} {-height:g} m below home (PX4: \"Waypoint below home\")")
        if it.command in KEEPS_ALTITUDE_IN_ARDUCOPTER and it.is_global and it.z == 0.0 and (it.x or it.y):
            ref = {**dict.fromkeys(RELATIVE_ALT_FRAMES, "above home"), **dict.fromkeys(AMSL_FRAMES, "AMSL")}.get(
                it.frame, "above terrain")
            out.append(f"item {it.seq}: {spec.name} at altitude 0 {ref}: ArduCopter keeps the current "
                       f"altitude there; this vehicle, as PX4, flies to altitude 0 {ref}")
        if it.autocontinue == 0:
            out.append(f"item {it.seq}: autocontinue 0: the mission holds at it until continued")
    return out


def _height_above_home(item: MissionItem, home: Home | None) -> float | None:
    """Metres above home of a positional item (None: not known without home, or terrain)."""
    if item.frame in RELATIVE_ALT_FRAMES:
        return float(item.z)
    if item.frame == FRAME_LOCAL_NED:
        return -float(item.z)
    if item.frame in AMSL_FRAMES and home is not None and math.isfinite(home.alt_m):
        return float(item.z) - home.alt_m
    return None
