"""Mission items <-> MAVLink messages (``MISSION_ITEM_INT`` and the old float ``MISSION_ITEM``),
and the ``MISSION_STATE`` enum of ``MISSION_CURRENT``: pure conversions, shared by both ends.

Global x/y are degE7 integers inside (``MissionItem``); ``MISSION_ITEM`` carries degrees as
float32 (about 1 cm of resolution lost near 47 deg), which is why every modern client uses
``MISSION_ITEM_INT``. Local-frame x/y are metres; ``MISSION_ITEM_INT`` carries them x 1e4.
This is the only MISSION_ITEM(_INT) codec: the vehicle's mission service and the ground's
mission client both use it.
"""
from __future__ import annotations

import enum
import math

from pymavlink.dialects.v20 import common as mavlink

from sitl.units import deg_to_e7, e7_to_deg

from .items import GLOBAL_FRAMES, LOCAL_FRAMES, MISSION_TYPE_MISSION, MissionItem


class MissionState(enum.IntEnum):
    """``MISSION_STATE`` of ``MISSION_CURRENT``."""

    UNKNOWN = mavlink.MISSION_STATE_UNKNOWN
    NO_MISSION = mavlink.MISSION_STATE_NO_MISSION
    NOT_STARTED = mavlink.MISSION_STATE_NOT_STARTED
    ACTIVE = mavlink.MISSION_STATE_ACTIVE
    PAUSED = mavlink.MISSION_STATE_PAUSED
    COMPLETE = mavlink.MISSION_STATE_COMPLETE


def item_from_message(msg) -> MissionItem:
    """A ``MISSION_ITEM_INT`` or ``MISSION_ITEM`` as a ``MissionItem`` (the one decoder, used by
    the vehicle and the ground client): global x/y in degE7, local-frame x/y in metres, other
    frames' x/y as the integers MISSION_ITEM_INT carries (a non-finite float becomes 0, as
    MAVSDK and QGroundControl send it)."""
    mission_type = getattr(msg, "mission_type", MISSION_TYPE_MISSION)
    if msg.get_type() == "MISSION_ITEM_INT":
        return MissionItem.from_wire(msg.seq, msg.frame, msg.command, msg.current, msg.autocontinue, msg.param1,
                                     msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z, mission_type)
    x, y = float(msg.x), float(msg.y)
    if msg.frame in LOCAL_FRAMES:
        pass  # metres, as the item holds them
    elif msg.frame in GLOBAL_FRAMES:
        x, y = (deg_to_e7(v) if math.isfinite(v) else 0 for v in (x, y))
    else:
        x, y = _int_or_zero(x), _int_or_zero(y)
    return MissionItem(int(msg.seq), int(msg.frame), int(msg.command), int(msg.current), int(msg.autocontinue),
                       float(msg.param1), float(msg.param2), float(msg.param3), float(msg.param4), x, y,
                       float(msg.z), int(mission_type))


def _int_or_zero(v: float) -> int:
    return int(round(v)) if math.isfinite(v) else 0


def item_to_message(item: MissionItem, target_system: int, target_component: int, as_int: bool = True,
                    seq: int | None = None, mission_type: int | None = None):
    """The item as ``MISSION_ITEM_INT`` (``as_int``) or the old float ``MISSION_ITEM`` (the one
    encoder); ``seq`` / ``mission_type`` override the item's own."""
    common = (target_system, target_component, item.seq if seq is None else seq, item.frame, item.command,
              item.current, item.autocontinue, item.param1, item.param2, item.param3, item.param4)
    kind = item.mission_type if mission_type is None else mission_type
    if as_int:
        x, y = item.to_wire()
        return mavlink.MAVLink_mission_item_int_message(*common, x, y, item.z, kind)
    if item.frame in GLOBAL_FRAMES:
        x, y = e7_to_deg(item.x), e7_to_deg(item.y)
    else:
        x, y = float(item.x), float(item.y)
    return mavlink.MAVLink_mission_item_message(*common, x, y, item.z, kind)
