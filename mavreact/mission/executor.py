"""Runs a stored mission from sim time and the vehicle's state: the desired trajectory for the
tracking law (34), and the progress events the mission service turns into MAVLink.

Each item becomes a short list of stages (``mavreact.mission.stages``), built one after the
other as the previous ends:

- ``NAV_TAKEOFF``: climb straight up (or to the item's position if it gives one) to its altitude.
- ``NAV_WAYPOINT``: a minimum-jerk segment to it, within the cruise speed/acceleration/jerk
  limits; the vehicle comes to rest at every waypoint (segments are rest-to-rest), so each is
  reached within its acceptance radius (param2, 0 = the default), then held for param1 s.
  Yaw param4 (deg, NaN = keep) sets the heading the yaw law tracks.
- ``NAV_LOITER_TIME``: fly there, hold param1 s.
- ``NAV_LOITER_TURNS``: fly to the nearest point of the circle, then param1 turns of radius
  |param3| (positive: clockwise) in the paper's case 2 form at the cruise speed.
- ``NAV_LAND``: fly over the point (if given) and descend until touchdown; then ask to disarm.
- ``NAV_RETURN_TO_LAUNCH``: climb to the RTL altitude (or stay higher), fly home, land.
- ``DO_CHANGE_SPEED``: new cruise (types 0/1), climb (2) or descent (3) speed; -2 = default.
- ``DO_JUMP``: go to item param1, param2 times (-1: forever).
- The home row of QGC WPL files (item 0, ``current`` = 1, frame ``GLOBAL``) is passed at once:
  MAVProxy and Mission Planner upload it as item 0, where it means "home", not "fly here".

Every item, DO_ items included, becomes current (``Event.CURRENT``) and then reached
(``Event.REACHED``) in order; the end of the mission is ``Event.COMPLETE``.
"""
from __future__ import annotations

import dataclasses
import enum
import math
from typing import NamedTuple

from mavreact.control.law import Reference
from sitl.geodesy import Home

from . import geo
from .items import (
    DO_CHANGE_SPEED,
    DO_JUMP,
    FRAME_GLOBAL,
    NAV_LAND,
    NAV_LOITER_TIME,
    NAV_LOITER_TURNS,
    NAV_RETURN_TO_LAUNCH,
    NAV_TAKEOFF,
    NAV_WAYPOINT,
    MissionItem,
)
from .loiter import LoiterCircle, circle_point, clockwise, entry_phase_rad
from .stages import Circle, Descend, Goto, Hold, Limits

Vec3 = tuple[float, float, float]
MAX_INSTANT_ITEMS = 10_000  # DO_ items run in one control step before the mission is called a loop


def is_home_row(item: MissionItem) -> bool:
    """The home row of QGC WPL files (seq 0, a current NAV_WAYPOINT in the AMSL frame), which
    ArduPilot-style tools upload as item 0: it is passed at once, not flown to."""
    return item.seq == 0 and item.command == NAV_WAYPOINT and item.current == 1 and item.frame == FRAME_GLOBAL


class Event(enum.Enum):
    CURRENT = "current"
    REACHED = "reached"
    COMPLETE = "complete"
    ERROR = "error"


class Progress(NamedTuple):
    event: Event
    seq: int
    text: str = ""


class MissionExecutor:
    """Flies ``items`` (already validated) around ``home``; ``reference`` once per control step."""

    def __init__(self, items, home: Home | None, limits: Limits | None = None, start_seq: int = 0,
                 origin: Home | None = None) -> None:
        self.items: tuple[MissionItem, ...] = tuple(items)
        self.home = home
        self.origin = origin  # the local NED origin the state is measured from (None: home)
        self.default_limits = limits or Limits()
        self.limits = self.default_limits
        self.current_seq = min(max(int(start_seq), 0), max(len(self.items) - 1, 0))
        self.finished = not self.items
        self.landed_by_mission = False  # a LAND/RTL item touched down
        self.events: list[Progress] = []
        self._jumps_left: dict[int, int] = {}
        self._heading: tuple | None = None
        self._stages: list = []  # factories still to build for the current item
        self._stage = None
        self._started = False
        self._ref_point: Vec3 | None = None  # where the desired trajectory stands

    # --- control --------------------------------------------------------------------------
    def set_current(self, seq: int, reset_jumps: bool = False) -> None:
        """Continue from item ``seq`` (the vehicle flies there from where it is)."""
        if not 0 <= seq < len(self.items):
            raise ValueError(f"item {seq} is not in this {len(self.items)}-item mission")
        if reset_jumps:
            self._jumps_left.clear()
        self.current_seq = seq
        self.finished = False
        self._started = False
        self._stage = None
        self._ref_point = None

    @property
    def wants_disarm(self) -> bool:
        """True while a LAND/RTL item descends to touchdown, and once one has touched down."""
        return self.landed_by_mission or isinstance(self._stage, Descend)

    def goal_ned_m(self) -> Vec3 | None:
        """Where the current stage of the current item ends (NED, m), or None when done."""
        if self.finished or self._stage is None:
            return None
        return tuple(self._stage.end_ned_m)

    def drain_events(self) -> list[Progress]:
        events, self.events = self.events, []
        return events

    def reference(self, t_s: float, pos_ned_m: Vec3, vel_ned_m_s: Vec3) -> Reference | None:
        """The desired motion now, or None when the mission is over (or cannot fly)."""
        if self.finished:
            return None
        pos, vel = tuple(pos_ned_m), tuple(vel_ned_m_s)
        if self._ref_point is None:
            self._ref_point = pos
        if not self._started:
            self._started = True
            if not self._begin_item(t_s, pos):
                return None
        for _ in range(MAX_INSTANT_ITEMS):
            if not self._stage.done(t_s, pos, vel):
                break
            self._ref_point = self._stage.end_ned_m
            if self._stages:
                self._stage = self._stages.pop(0)(t_s, self._ref_point)
                continue
            self._emit(Event.REACHED, self.current_seq)
            if not self._advance(t_s, self.current_seq + 1, pos):
                return None
        else:
            return self._fail("the mission loops without flying (DO_JUMP chain)")
        p, v, a = self._stage.sample(t_s)
        j, s = self._stage.jerk_snap(t_s)
        return Reference(p, v, a, self._heading, 0.0, j, s)

    # --- items ----------------------------------------------------------------------------
    def _advance(self, t_s: float, seq: int, pos: Vec3) -> bool:
        if seq >= len(self.items):
            self.finished = True
            self.current_seq = len(self.items) - 1
            self._stage = None
            self._emit(Event.COMPLETE, self.current_seq)
            return False
        self.current_seq = seq
        return self._begin_item(t_s, pos)

    def _begin_item(self, t_s: float, pos: Vec3) -> bool:
        """Make ``current_seq`` current; run DO_ items at once. False when the mission ended."""
        for _ in range(MAX_INSTANT_ITEMS):
            item = self.items[self.current_seq]
            self._emit(Event.CURRENT, item.seq)
            if is_home_row(item):
                nxt = item.seq + 1
            elif item.command == DO_JUMP:
                nxt = self._jump(item)
            elif item.command == DO_CHANGE_SPEED:
                self._change_speed(item)
                nxt = item.seq + 1
            else:
                try:
                    factories = self._plan(item, pos)
                except ValueError as exc:
                    self._fail(str(exc))
                    return False
                self._stage = factories[0](t_s, self._ref_point)
                self._stages = factories[1:]
                return True
            self._emit(Event.REACHED, item.seq)
            if nxt >= len(self.items):
                return self._advance(t_s, nxt, pos)
            self.current_seq = nxt
        self._fail("the mission loops without flying (DO_JUMP chain)")
        return False

    def _jump(self, item: MissionItem) -> int:
        left = self._jumps_left.setdefault(item.seq, int(item.param2))
        if left == 0:
            self._jumps_left.pop(item.seq)  # an outer loop coming back here repeats it again
            return item.seq + 1
        if left > 0:
            self._jumps_left[item.seq] = left - 1
        return int(item.param1)

    def _change_speed(self, item: MissionItem) -> None:
        kind, speed = int(item.param1), item.param2
        name = {0: "cruise_speed_m_s", 1: "cruise_speed_m_s", 2: "climb_speed_m_s", 3: "descent_speed_m_s"}[kind]
        if speed == -1.0:
            return
        value = getattr(self.default_limits, name) if speed == -2.0 else speed
        self.limits = dataclasses.replace(self.limits, **{name: value})

    def _radius(self, item: MissionItem) -> float:
        return item.param2 if item.command == NAV_WAYPOINT and item.param2 > 0 else self.limits.acceptance_radius_m

    def _target(self, item: MissionItem, from_ned: Vec3) -> Vec3:
        h = geo.horizontal_ned(item, self.home, self.origin)
        d = geo.down_m(item, self.home, self.origin)
        n, e = h if h is not None else (from_ned[0], from_ned[1])
        return (n, e, from_ned[2] if d is None else d)

    def _plan(self, item: MissionItem, pos: Vec3) -> list:
        lim, cmd = self.limits, item.command
        if cmd in (NAV_WAYPOINT, NAV_TAKEOFF) and not math.isnan(item.param4):
            yaw = math.radians(item.param4)
            self._heading = (math.cos(yaw), math.sin(yaw))
        if cmd in (NAV_WAYPOINT, NAV_TAKEOFF, NAV_LOITER_TIME):
            radius, hold_s = self._radius(item), (item.param1 if cmd != NAV_TAKEOFF else 0.0)
            if cmd == NAV_TAKEOFF:
                lim = dataclasses.replace(lim, climb_speed_m_s=min(lim.climb_speed_m_s, lim.takeoff_speed_m_s))
            steps = [lambda t, p0: Goto(p0, self._target(item, p0), t, lim, radius)]
            if hold_s > 0:
                steps.append(lambda t, p0: Hold(p0, t + hold_s))
            return steps
        if cmd == NAV_LOITER_TURNS:
            return self._plan_loiter(item)
        if cmd == NAV_LAND:
            return self._plan_land(item)
        if cmd == NAV_RETURN_TO_LAUNCH:
            return self._plan_rtl()
        raise ValueError(f"item {item.seq}: command {cmd} cannot be flown")

    def _plan_loiter(self, item: MissionItem) -> list:
        lim, radius = self.limits, abs(item.param3)
        direction = -1 if clockwise(item.param3) else 1
        geom = {}

        def entry(t, p0):
            centre = self._target(item, p0)
            theta0 = entry_phase_rad(centre, p0)
            geom.update(centre=centre, theta0=theta0)
            return Goto(p0, circle_point(centre, radius, theta0), t, lim, lim.acceptance_radius_m)

        def circle(t, p0):
            return Circle(LoiterCircle(geom["centre"], radius, item.param1, t, lim.cruise_speed_m_s, lim.accel_m_s2,
                                       geom["theta0"], direction))
        return [entry, circle]

    def _plan_land(self, item: MissionItem) -> list:
        lim = self.limits
        steps = []
        if geo.has_horizontal(item):
            def over(t, p0):
                n, e, _ = self._target(item, p0)
                return Goto(p0, (n, e, p0[2]), t, lim, lim.acceptance_radius_m)
            steps.append(over)
        steps.append(self._descend_then_disarm)
        return steps

    def _descend_then_disarm(self, t, p0):
        stage = Descend(p0, t, self.limits.land_speed_m_s)
        done = stage.done

        def done_and_disarm(t_s, pos, vel):
            if done(t_s, pos, vel):
                self.landed_by_mission = True
                return True
            return False
        stage.done = done_and_disarm
        return stage

    def _plan_rtl(self) -> list:
        lim = self.limits
        hn, he, hd = geo.home_ned(self.home, self.origin) if self.home is not None else (0.0, 0.0, 0.0)

        def climb(t, p0):
            return Goto(p0, (p0[0], p0[1], min(p0[2], hd - lim.rtl_altitude_m)), t, lim, lim.acceptance_radius_m)

        def home(t, p0):
            return Goto(p0, (hn, he, p0[2]), t, lim, lim.acceptance_radius_m)
        return [climb, home, self._descend_then_disarm]

    # --- events ---------------------------------------------------------------------------
    def _emit(self, event: Event, seq: int, text: str = "") -> None:
        self.events.append(Progress(event, seq, text))

    def _fail(self, text: str):
        self.finished = True
        self._stage = None
        self._emit(Event.ERROR, self.current_seq, text)
        return None
