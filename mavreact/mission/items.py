"""The mission item: the fields of MAVLink's ``MISSION_ITEM_INT``, shared by the file
loaders, the ground client and the vehicle's mission store.

``x``/``y`` hold: for global frames latitude/longitude in degE7 integers; for local frames
(``MAV_FRAME_LOCAL_NED``, ...) metres as floats (MISSION_ITEM_INT carries them as ``int32``
metres x 1e4, see ``to_wire``/``from_wire``); for ``MAV_FRAME_MISSION`` the raw param5/param6
as integers (MISSION_ITEM_INT's int32). ``z`` is metres (altitude or
down, as the frame says).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

from sitl.units import e7_to_deg

# Frames
FRAME_GLOBAL = mavlink.MAV_FRAME_GLOBAL  # 0
FRAME_LOCAL_NED = mavlink.MAV_FRAME_LOCAL_NED  # 1
FRAME_MISSION = mavlink.MAV_FRAME_MISSION  # 2
FRAME_GLOBAL_RELATIVE_ALT = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT  # 3
FRAME_GLOBAL_INT = mavlink.MAV_FRAME_GLOBAL_INT  # 5
FRAME_GLOBAL_RELATIVE_ALT_INT = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT  # 6
FRAME_GLOBAL_TERRAIN_ALT = mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT  # 10
FRAME_GLOBAL_TERRAIN_ALT_INT = mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT  # 11

RELATIVE_ALT_FRAMES = frozenset({FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT})
TERRAIN_FRAMES = frozenset({FRAME_GLOBAL_TERRAIN_ALT, FRAME_GLOBAL_TERRAIN_ALT_INT})
AMSL_FRAMES = frozenset({FRAME_GLOBAL, FRAME_GLOBAL_INT})
GLOBAL_FRAMES = AMSL_FRAMES | RELATIVE_ALT_FRAMES | TERRAIN_FRAMES  # x/y: latitude/longitude degE7
POSITION_FRAMES = GLOBAL_FRAMES | {FRAME_LOCAL_NED}  # the frames a positional item may use
# MISSION_ITEM_INT carries local x/y as metres x 1e4 (MAVLink: "local: x position in meters * 1e4")
LOCAL_FRAMES = frozenset({mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_LOCAL_ENU, mavlink.MAV_FRAME_LOCAL_OFFSET_NED,
                          mavlink.MAV_FRAME_BODY_NED, mavlink.MAV_FRAME_BODY_OFFSET_NED, mavlink.MAV_FRAME_BODY_FRD,
                          mavlink.MAV_FRAME_LOCAL_FRD, mavlink.MAV_FRAME_LOCAL_FLU})
SUPPORTED_FRAMES = POSITION_FRAMES | {FRAME_MISSION}

# Commands used by name across the code (the table of every command: ``mavreact.mission.commands``)
NAV_WAYPOINT = mavlink.MAV_CMD_NAV_WAYPOINT  # 16
NAV_LOITER_UNLIM = mavlink.MAV_CMD_NAV_LOITER_UNLIM  # 17
NAV_LOITER_TURNS = mavlink.MAV_CMD_NAV_LOITER_TURNS  # 18
NAV_LOITER_TIME = mavlink.MAV_CMD_NAV_LOITER_TIME  # 19
NAV_RETURN_TO_LAUNCH = mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH  # 20
NAV_LAND = mavlink.MAV_CMD_NAV_LAND  # 21
NAV_TAKEOFF = mavlink.MAV_CMD_NAV_TAKEOFF  # 22
NAV_SPLINE_WAYPOINT = mavlink.MAV_CMD_NAV_SPLINE_WAYPOINT  # 82
DO_JUMP = mavlink.MAV_CMD_DO_JUMP  # 177
DO_CHANGE_SPEED = mavlink.MAV_CMD_DO_CHANGE_SPEED  # 178
DO_LAND_START = mavlink.MAV_CMD_DO_LAND_START  # 189
JUMP_TAG = mavlink.MAV_CMD_JUMP_TAG  # 600

MISSION_TYPE_MISSION = mavlink.MAV_MISSION_TYPE_MISSION  # 0
MISSION_TYPE_FENCE = mavlink.MAV_MISSION_TYPE_FENCE  # 1
MISSION_TYPE_RALLY = mavlink.MAV_MISSION_TYPE_RALLY  # 2
MISSION_TYPE_ALL = mavlink.MAV_MISSION_TYPE_ALL  # 255 (MISSION_CLEAR_ALL only)
MISSION_TYPES = (MISSION_TYPE_MISSION, MISSION_TYPE_FENCE, MISSION_TYPE_RALLY)
MISSION_TYPE_NAMES = {MISSION_TYPE_MISSION: "mission", MISSION_TYPE_FENCE: "fence", MISSION_TYPE_RALLY: "rally"}
LOCAL_SCALE = 1e4  # MISSION_ITEM_INT local x/y: metres * 1e4


@dataclass(frozen=True)
class MissionItem:
    """One mission item. For global frames ``x``/``y`` are degE7 ints; for local, metres."""

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: float = 0
    y: float = 0
    z: float = 0.0
    mission_type: int = MISSION_TYPE_MISSION

    @property
    def is_global(self) -> bool:
        return self.frame in GLOBAL_FRAMES

    @property
    def lat_deg(self) -> float:
        return e7_to_deg(self.x)

    @property
    def lon_deg(self) -> float:
        return e7_to_deg(self.y)

    def replace(self, **changes) -> MissionItem:
        return dataclasses.replace(self, **changes)

    def to_wire(self) -> tuple[int, int]:
        """x, y as MISSION_ITEM_INT carries them (int32)."""
        if self.frame in LOCAL_FRAMES:
            return int(round(self.x * LOCAL_SCALE)), int(round(self.y * LOCAL_SCALE))
        return int(self.x), int(self.y)

    @classmethod
    def from_wire(cls, seq, frame, command, current, autocontinue, p1, p2, p3, p4, x, y, z,
                  mission_type=MISSION_TYPE_MISSION) -> MissionItem:
        if frame in LOCAL_FRAMES:
            fx, fy = x / LOCAL_SCALE, y / LOCAL_SCALE
        else:
            fx, fy = int(x), int(y)
        return cls(int(seq), int(frame), int(command), int(current), int(autocontinue),
                   float(p1), float(p2), float(p3), float(p4), fx, fy, float(z), int(mission_type))
