"""The one table of mission commands: for every ``MAV_CMD`` a mission may hold, its name, what
its parameters mean, how it is checked, flown, summarised and drawn, and what this vehicle (a
PX4-style multicopter) does with it. Adding a command is one ``_add`` here.

Names and numbers come from pymavlink's enums (``common`` and the ``ardupilotmega`` dialect,
which includes common): a command only ArduPilot defines is named as such ("216 DO_SPRAYER,
ArduPilot only: not flown by this vehicle"), never "not a MAVLink value".

What happens to an item (``Support``):

- ``FLOWN``: the executor flies it (``fly``: stage factories) or runs it at once (``run``).
- ``PARTLY``: flown, but not all of its meaning is (``note`` says what is left out).
- ``HANDLER``: a DO/camera/gimbal/actuator item, handed as it is to the vehicle's command
  handler, the same function COMMAND_LONG/COMMAND_INT reach (PX4's navigator publishes a
  ``vehicle_command`` for them); where the handler has none yet the mission goes on.
- ``REFUSED``: the whole file/upload is refused, with ``note`` as the reason.

Commands missing from the table are refused as "not a mission command this vehicle flies".
"""
from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import ardupilotmega as apm
from pymavlink.dialects.v20 import common as mavlink

from . import checks as ck
from . import flight
from .items import MissionItem


class Kind(enum.Enum):
    NAV = "navigation"
    DO = "do"
    CONDITION = "condition"
    FENCE = "fence/rally"


class Support(enum.Enum):
    FLOWN = "flown"
    PARTLY = "partly flown"
    HANDLER = "handed to the command handler"
    REFUSED = "refused"


class Position(enum.Enum):
    """How an item uses x/y/z: not at all, a point it may leave open (lat = lon = 0: here),
    or a point it needs."""

    NONE = "none"
    OPTIONAL = "optional"
    REQUIRED = "required"


@dataclass(frozen=True)
class CommandSpec:
    """One command. ``params``: short labels of param1..4 the vehicle reads ("" = not read);
    ``nan_ok``: the param numbers (1..4) that may be NaN among those it reads (MAVLink's
    "NaN: keep/default"); ``draw``: ``"point"``, ``"circle"``, ``"home"`` or ``""``."""

    command: int
    kind: Kind
    support: Support
    params: tuple[str, str, str, str] = ("", "", "", "")
    position: Position = Position.NONE
    check: Callable | None = None  # (item, count) -> Verdict | None
    fly: Callable | None = None  # (executor, item) -> list of stage factories
    run: Callable | None = None  # (executor, item) -> next seq (None: the next item)
    describe: Callable | None = None  # (item) -> str
    note: str = ""
    nan_ok: frozenset[int] = field(default_factory=frozenset)
    draw: str = ""
    deferrable: bool = False  # a DO item a CONDITION_DELAY/DISTANCE may hold (no flight time, no jump)

    @property
    def name(self) -> str:
        return command_name(self.command)

    @property
    def loadable(self) -> bool:
        return self.support is not Support.REFUSED


def command_name(command: int) -> str:
    """``NAV_WAYPOINT``-style short name (``MAV_CMD_`` removed); ``"not a MAVLink value"``."""
    entry = apm.enums["MAV_CMD"].get(int(command))
    if entry is None or entry.name.endswith("_ENUM_END"):
        return "not a MAVLink value"
    return entry.name.removeprefix("MAV_CMD_")


def ardupilot_only(command: int) -> bool:
    return int(command) in apm.enums["MAV_CMD"] and int(command) not in mavlink.enums["MAV_CMD"]


TABLE: dict[int, CommandSpec] = {}


def _add(command: int, kind: Kind, support: Support, **kw) -> None:
    assert command not in TABLE, command
    TABLE[command] = CommandSpec(command, kind, support, **kw)


def get(command: int) -> CommandSpec | None:
    return TABLE.get(int(command))


def next_position_item(items, seq: int, has_horizontal) -> MissionItem | None:
    """The next navigation item after ``seq``, when it flies to a point (None: there is none)."""
    for item in items[seq + 1:]:
        spec = get(item.command)
        if spec is not None and spec.kind is Kind.NAV:
            return item if has_horizontal(item) else None
    return None


REMEDY = "remove the item to load the rest"


def refusal(command: int) -> str:
    """Why an item of ``command`` cannot be loaded ("" when it can)."""
    spec = get(command)
    name = command_name(command)
    if spec is not None:
        if spec.loadable:
            return ""
        return f"{command} {name}: {spec.note}" + (f"; {REMEDY}" if "quadrotor" in spec.note else "")
    if ardupilot_only(command):
        return f"{command} {name}, ArduPilot only: not flown by this vehicle (PX4 refuses it too); {REMEDY}"
    if name == "not a MAVLink value":
        return f"{command} is not a MAVLink command; {REMEDY}"
    return f"{command} {name}: not a mission command this vehicle flies; {REMEDY}"


def _yaw(p4: float) -> str:
    return "" if math.isnan(p4) else f"yaw {p4:g} deg"


def _join(*parts: str) -> str:
    return ", ".join(p for p in parts if p)


# ----------------------------------------------------------------------- navigation
NAV, DO, COND = Kind.NAV, Kind.DO, Kind.CONDITION
FLOWN, PARTLY, HANDLER, REFUSED = Support.FLOWN, Support.PARTLY, Support.HANDLER, Support.REFUSED
OPT, REQ = Position.OPTIONAL, Position.REQUIRED

_add(mavlink.MAV_CMD_NAV_WAYPOINT, NAV, FLOWN, params=("hold time (s)", "acceptance radius (m)", "", "yaw (deg)"), position=OPT,
     check=ck.waypoint, fly=flight.waypoint, nan_ok=frozenset({4}), draw="point",
     describe=lambda i: _join(f"hold {i.param1:g} s" if i.param1 else "", f"accept {i.param2:g} m" if i.param2 else "",
                              _yaw(i.param4) if i.param4 else ""),
     note="a minimum-jerk leg to the point (lat/lon 0, 0: here, as ArduPilot reads it), held param1 s; "
          "param3 (pass-by radius) is not flown")
_add(mavlink.MAV_CMD_NAV_LOITER_UNLIM, NAV, FLOWN, params=("", "", "radius (m)", "yaw (deg)"), position=OPT,
     check=ck.loiter_unlim, fly=flight.loiter_unlim, nan_ok=frozenset({4}), draw="point",
     describe=lambda i: "hold until moved on", note="flies there and holds until the mission is moved on")
_add(mavlink.MAV_CMD_NAV_LOITER_TURNS, NAV, FLOWN, params=("turns", "", "radius (m)", ""), position=OPT,
     check=ck.loiter_turns, fly=flight.loiter_turns, draw="circle",
     describe=lambda i: f"{i.param1:g} turns, radius {abs(i.param3):g} m "
                        f"{'counter-clockwise' if i.param3 < 0 else 'clockwise'}",
     note="param1 turns of radius |param3| (sign: direction) at the cruise speed")
_add(mavlink.MAV_CMD_NAV_LOITER_TIME, NAV, FLOWN, params=("loiter time (s)", "", "", ""), position=OPT,
     check=ck.loiter_time, fly=flight.loiter_time, draw="point",
     describe=lambda i: f"{i.param1:g} s, radius {i.param3:g} m" if i.param3 else f"{i.param1:g} s",
     note="flies there and holds param1 s (a multicopter hovers: the radius is not flown)")
_add(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, NAV, FLOWN, check=ck.nothing, fly=flight.rtl, draw="home",
     note="switches to Return mode, as PX4 does: RTL_TYPE picks home, a rally point or the mission landing "
          "(from its DO_LAND_START); Return's own flight along the mission passes the item")
_add(mavlink.MAV_CMD_NAV_LAND, NAV, FLOWN, params=("", "", "", "yaw (deg)"), position=OPT, check=ck.land,
     fly=flight.land, nan_ok=frozenset({1, 2, 4}), draw="point", describe=lambda i: _yaw(i.param4) if i.param4 else "",
     note="over the point (or here), descends to touchdown, disarms")
_add(mavlink.MAV_CMD_NAV_TAKEOFF, NAV, FLOWN, params=("", "", "", "yaw (deg)"), position=OPT, check=ck.takeoff,
     fly=flight.takeoff, nan_ok=frozenset({1, 4}), draw="point",
     describe=lambda i: _yaw(i.param4) if i.param4 else "", note="climbs at MPC_TKO_SPEED to the altitude")
_add(mavlink.MAV_CMD_NAV_LOITER_TO_ALT, NAV, FLOWN, params=("", "radius (m)", "", ""), position=OPT,
     check=ck.loiter_to_alt, fly=flight.loiter_to_alt, draw="point", describe=lambda i: f"to {i.z:g} m",
     note="flies to the point at its present altitude, then climbs or descends there to the item's altitude")
_add(mavlink.MAV_CMD_NAV_SPLINE_WAYPOINT, NAV, FLOWN, params=("hold time (s)", "", "", ""), position=REQ,
     check=ck.spline, fly=flight.spline, draw="point",
     describe=lambda i: _join("spline", f"hold {i.param1:g} s" if i.param1 else ""),
     note="a smooth curve (Catmull-Rom tangents) through consecutive spline points, not straight legs; the report "
          "draws the same curve (mission.spline serves both)")
_add(mavlink.MAV_CMD_NAV_DELAY, NAV, FLOWN, params=("delay (s)", "hour", "minute", "second"), check=ck.delay,
     fly=flight.delay, nan_ok=frozenset({2, 3, 4}),
     describe=lambda i: f"wait {i.param1:g} s" if i.param1 >= 0 else "wait for the time of day",
     note="holds where it is param1 s (or until the UTC time of day param2:param3:param4 when param1 < 0)")
_add(mavlink.MAV_CMD_NAV_PAYLOAD_PLACE, NAV, PARTLY, params=("maximum descent (m)", "", "", ""), position=OPT,
     check=ck.payload_place, fly=flight.payload_place, draw="point", describe=lambda i: f"descend at most {i.param1:g} m",
     note="over the point, descends to touch the ground (at most param1 m), releases the gripper "
          "(DO_GRIPPER to the command handler), climbs back; no load sensing")
_add(mavlink.MAV_CMD_NAV_VTOL_TAKEOFF, NAV, PARTLY, params=("", "", "", "yaw (deg)"), position=OPT, check=ck.takeoff,
     fly=flight.takeoff, nan_ok=frozenset({1, 2, 3, 4}), draw="point",
     note="a multicopter flies it as NAV_TAKEOFF, as PX4 does (no transition)")
_add(mavlink.MAV_CMD_NAV_VTOL_LAND, NAV, PARTLY, params=("", "", "", "yaw (deg)"), position=OPT, check=ck.land,
     fly=flight.land, nan_ok=frozenset({1, 2, 3, 4}), draw="point",
     note="a multicopter flies it as NAV_LAND, as PX4 does (no transition)")

# ----------------------------------------------------------------------- conditions
_add(mavlink.MAV_CMD_CONDITION_YAW, COND, FLOWN, params=("angle (deg)", "rate (deg/s)", "direction", "relative"),
     check=ck.condition_yaw, fly=flight.condition_yaw,
     describe=lambda i: f"{'turn by' if i.param4 else 'turn to'} {i.param1:g} deg",
     note="turns to the heading (param4 = 1: by the angle, param3 -1/1 its sense) where it is, then goes on")
_add(mavlink.MAV_CMD_CONDITION_DELAY, COND, FLOWN, params=("delay (s)", "", "", ""), check=ck.condition_delay,
     run=flight.condition_delay, describe=lambda i: f"DO items after it {i.param1:g} s later",
     note="as ArduPilot (PX4 refuses it): the DO items right after it run param1 s later, while the vehicle "
          "flies on")
_add(mavlink.MAV_CMD_CONDITION_DISTANCE, COND, FLOWN, params=("distance (m)", "", "", ""),
     check=ck.condition_distance, run=flight.condition_distance,
     describe=lambda i: f"DO items after it within {i.param1:g} m of the next waypoint",
     note="as ArduPilot (PX4 refuses it): the DO items right after it run once the vehicle is within param1 m "
          "(horizontal) of the next waypoint, at the latest when it is reached")

# ----------------------------------------------------------------------- sequencing
_add(mavlink.MAV_CMD_DO_JUMP, DO, FLOWN, params=("item", "repeat", "", ""), check=ck.jump, run=flight.jump,
     describe=lambda i: f"to item {i.param1:g}, {'for ever' if i.param2 < 0 else f'{i.param2:g} times'}",
     note="jumps to item param1, param2 times (-1: for ever)")
_add(mavlink.MAV_CMD_DO_CHANGE_SPEED, DO, FLOWN, params=("speed type", "speed (m/s)", "", ""),
     check=ck.change_speed, run=flight.change_speed, nan_ok=frozenset({3, 4}), deferrable=True,
     describe=lambda i: ({0: "airspeed", 1: "ground speed", 2: "climb speed", 3: "descent speed"}.get(
         int(i.param1) if math.isfinite(i.param1) else -1, f"type {i.param1:g}") + f" {i.param2:g} m/s")
     if i.param2 > 0 else "speed unchanged",
     note="new cruise (type 0/1), climb (2) or descent (3) speed; -1 no change, -2 the default")
_add(mavlink.MAV_CMD_DO_LAND_START, DO, FLOWN, check=ck.nothing, run=flight.nothing,
     describe=lambda i: "the landing sequence starts here",
     note="marks the start of the landing sequence (a return with a mission landing goes there)")
_add(mavlink.MAV_CMD_JUMP_TAG, DO, FLOWN, params=("tag", "", "", ""), check=ck.jump_tag, run=flight.nothing,
     describe=lambda i: f"tag {i.param1:g}", note="marks a place DO_JUMP_TAG jumps to")
_add(mavlink.MAV_CMD_DO_JUMP_TAG, DO, FLOWN, params=("tag", "repeat", "", ""), check=ck.do_jump_tag,
     run=flight.jump_tag, describe=lambda i: f"to tag {i.param1:g}, "
                                               f"{'for ever' if i.param2 < 0 else f'{i.param2:g} times'}",
     note="jumps to the JUMP_TAG with tag param1, param2 times")
_add(mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, DO, FLOWN, params=("item", "reset", "", ""),
     check=ck.set_mission_current, run=flight.set_mission_current,
     describe=lambda i: f"continue at item {i.param1:g}" + (", jump counters reset" if i.param2 == 1 else ""),
     note="the mission continues at item param1 (param2 = 1: jump counters reset)")

# ----------------------------------------------------------------------- handed to the command handler
_HANDLED = {
    mavlink.MAV_CMD_DO_SET_ROI_LOCATION: ("", "", "", ""),
    mavlink.MAV_CMD_DO_SET_ROI_NONE: ("", "", "", ""),
    mavlink.MAV_CMD_DO_SET_ROI: ("mode", "wp index", "roi index", ""),
    mavlink.MAV_CMD_DO_MOUNT_CONTROL: ("pitch deg", "roll deg", "yaw (deg)", ""),
    mavlink.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW: ("pitch deg", "yaw (deg)", "pitch rate", "yaw rate"),
    mavlink.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE: ("sysid primary", "compid primary", "sysid secondary",
                                                  "compid secondary"),
    mavlink.MAV_CMD_SET_CAMERA_MODE: ("", "mode", "", ""),
    mavlink.MAV_CMD_IMAGE_START_CAPTURE: ("camera", "interval s", "count", "sequence"),
    mavlink.MAV_CMD_IMAGE_STOP_CAPTURE: ("camera", "", "", ""),
    mavlink.MAV_CMD_DO_DIGICAM_CONTROL: ("session", "zoom", "zoom step", "focus lock"),
    mavlink.MAV_CMD_DO_SET_CAM_TRIGG_DIST: ("distance (m)", "shutter ms", "trigger now", ""),
    mavlink.MAV_CMD_DO_SET_CAM_TRIGG_INTERVAL: ("interval ms", "shutter ms", "", ""),
    mavlink.MAV_CMD_VIDEO_START_CAPTURE: ("stream", "status Hz", "", ""),
    mavlink.MAV_CMD_VIDEO_STOP_CAPTURE: ("stream", "", "", ""),
    mavlink.MAV_CMD_DO_GRIPPER: ("gripper", "action", "", ""),
    mavlink.MAV_CMD_DO_WINCH: ("winch", "action", "length m", "rate m/s"),
    mavlink.MAV_CMD_DO_SET_SERVO: ("servo", "pwm us", "", ""),
    mavlink.MAV_CMD_DO_SET_RELAY: ("relay", "on", "", ""),
    mavlink.MAV_CMD_DO_REPEAT_RELAY: ("relay", "count", "period s", ""),
    mavlink.MAV_CMD_DO_REPEAT_SERVO: ("servo", "pwm us", "count", "period s"),
    mavlink.MAV_CMD_DO_PARACHUTE: ("action", "", "", ""),
    mavlink.MAV_CMD_DO_SET_HOME: ("use current", "", "", "yaw (deg)"),
    mavlink.MAV_CMD_DO_SET_ROI_WPNEXT_OFFSET: ("", "", "", ""),
}
_HANDLED_POSITION = {mavlink.MAV_CMD_DO_SET_ROI_LOCATION: REQ, mavlink.MAV_CMD_DO_SET_ROI: OPT}
_HANDLED_CHECK = {mavlink.MAV_CMD_DO_SET_ROI_LOCATION: ck.roi, mavlink.MAV_CMD_DO_SET_ROI: ck.roi,
                  mavlink.MAV_CMD_DO_SET_HOME: ck.set_home}
_HANDLED_NOTE = {mavlink.MAV_CMD_DO_SET_ROI_WPNEXT_OFFSET: "looks at the mission's next waypoint, the heading "
                 "turned by the yaw offset (param7); the gimbal's pitch and roll offsets are not applied",
                 mavlink.MAV_CMD_DO_SET_HOME: "home becomes here (param1 = 1) or the item's point, as PX4's "
                 "commander sets it; the items after it read relative altitudes from the new home, a return "
                 "goes there"}
for _cmd, _labels in _HANDLED.items():
    _add(_cmd, DO, HANDLER, params=_labels, position=_HANDLED_POSITION.get(_cmd, Position.NONE),
         check=_HANDLED_CHECK.get(_cmd, ck.nothing), run=flight.hand_over, nan_ok=frozenset({1, 2, 3, 4}),
         draw="", deferrable=True, describe=lambda i: "",
         note=_HANDLED_NOTE.get(_cmd, "handed to the vehicle's command handler as COMMAND_LONG would be"))

# ----------------------------------------------------------------------- refused, with the reason
for _cmd in (mavlink.MAV_CMD_NAV_FENCE_RETURN_POINT, mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
             mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
             mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, mavlink.MAV_CMD_NAV_RALLY_POINT):
    _add(_cmd, Kind.FENCE, REFUSED, note="a geofence or rally item, not a mission item (a fence/rally list)")
_add(mavlink.MAV_CMD_DO_VTOL_TRANSITION, DO, PARTLY, params=("state", "", "", ""), check=ck.vtol_transition,
     run=flight.nothing, describe=lambda i: "transition to multicopter (already one)",
     note="a quadrotor is always in multicopter state: a transition to it (param1 = 3) passes at once, as on "
          "PX4; one to fixed-wing (4) is refused")
_add(mavlink.MAV_CMD_NAV_CONTINUE_AND_CHANGE_ALT, NAV, REFUSED,
     note="fixed-wing only (continue and change altitude): this vehicle is a quadrotor")
_add(mavlink.MAV_CMD_NAV_ARC_WAYPOINT, NAV, REFUSED, note="an arc waypoint (fixed-wing): this vehicle is a quadrotor")

ALL_NAV = frozenset(c for c, s in TABLE.items() if s.kind is NAV and s.loadable)
