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
from .items import POSITION_FRAMES, MissionItem

MAX_DISTANCE_FROM_HOME_M = 10_000.0

__all__ = ["MissionResult", "Verdict", "ACCEPT", "result_name", "validate_item", "validate_mission", "flight_problem",
           "MAX_DISTANCE_FROM_HOME_M", "PARAM_RESULT"]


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
