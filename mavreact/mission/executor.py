"""Runs a stored mission from sim time and the vehicle's state: the desired trajectory for the
tracking law (34), and the progress events the mission service turns into MAVLink.

Each item is looked up in the command table (``mavreact.mission.commands``): a navigation or
condition item becomes a short list of stages (``mavreact.mission.stages``, built by its
``fly`` entry in ``mavreact.mission.flight`` one after the other as the previous ends); an
item that takes no time (DO_JUMP, DO_CHANGE_SPEED, markers, ...) is ``run`` at once; a
camera/gimbal/ROI/actuator/parachute DO item is handed to the vehicle's command handler
(``command_handler(item)``, the function COMMAND_LONG/COMMAND_INT reach, as PX4's navigator
publishes a ``vehicle_command``) and the mission goes on. The home row of QGC WPL files
(item 0, ``current`` = 1, frame ``GLOBAL``) is passed at once: MAVProxy and Mission Planner
upload it as item 0, where it means "home", not "fly here".

Every item becomes current (``Event.CURRENT``) and then reached (``Event.REACHED``) in order;
an item with autocontinue 0 is reached and then held (``holding``), as PX4's navigator holds,
until the mission is continued by a new current item (``set_current``);
the end of the mission is ``Event.COMPLETE``; ``Event.WARNING`` carries what PX4's feasibility
check warns about at mission start (``validate.start_warnings``) and an item that holds; a mission that cannot be flown from here (an
item too far from home: PX4's feasibility check) stops with ``Event.ERROR``. With
``returns_by_mode`` (the vehicle) a NAV_RETURN_TO_LAUNCH item ends the run with
``Event.RETURN``: the vehicle switches to Return mode there, as PX4 does.
"""
from __future__ import annotations

import datetime
import enum
import math
from collections.abc import Callable
from typing import NamedTuple

from mavreact.control.law import Reference
from sitl.geodesy import Home

from . import commands, geo
from .commands import next_position_item
from .gates import Gate, Gates
from .items import FRAME_GLOBAL, NAV_WAYPOINT, MissionItem
from .limits import Limits
from .stages import ZERO, Descend, Hold
from .validate import flight_problem, start_warnings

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
    RETURN = "return"  # a NAV_RETURN_TO_LAUNCH item: the vehicle switches to Return mode
    WARNING = "warning"  # said at mission start (PX4's feasibility warnings) and when an item holds


class Progress(NamedTuple):
    event: Event
    seq: int
    text: str = ""


class MissionExecutor:
    """Flies ``items`` (already validated) around ``home``; ``reference`` once per control step.

    ``command_handler(item)`` gets the DO items the command table hands over; ``terrain`` (an
    object with ``height_amsl_m(lat_deg, lon_deg)``, None: flat at home's altitude) places the
    items of the terrain frames. ``returns_by_mode``: a NAV_RETURN_TO_LAUNCH item hands over
    to the vehicle's Return mode (``Event.RETURN``) instead of flying home itself;
    ``flying_return``: this run is Return mode's flight along the mission (it passes them)."""

    def __init__(self, items, home: Home | None, limits: Limits | None = None, start_seq: int = 0,
                 origin: Home | None = None, command_handler: Callable[[MissionItem], None] | None = None,
                 terrain=None, returns_by_mode: bool = False, flying_return: bool = False) -> None:
        self.returns_by_mode = returns_by_mode
        self.flying_return = flying_return
        self._return_seq: int | None = None
        self.gates = Gates()  # DO items held by CONDITION_DELAY / CONDITION_DISTANCE
        self.items: tuple[MissionItem, ...] = tuple(items)
        self.home = home
        self.origin = origin  # the local NED origin the state is measured from (None: home)
        self.terrain = terrain
        self.command_handler = command_handler
        self.default_limits = limits or Limits()
        self.limits = self.default_limits
        self.current_seq = min(max(int(start_seq), 0), max(len(self.items) - 1, 0))
        self.finished = not self.items
        self.landed_by_mission = False  # a LAND/RTL item touched down
        self.events: list[Progress] = []
        self.jumps_left: dict[int, int] = {}
        self.yaw_rad = 0.0  # the vehicle's heading, set by the caller (relative CONDITION_YAW turns from it)
        self._heading: tuple | None = None
        self._stages: list = []  # factories still to build for the current item
        self._stage = None
        self._started = False
        self.holding = False  # at an item with autocontinue 0, until continued (set_current)
        self._warned = False
        self._ref_point: Vec3 | None = None  # where the desired trajectory stands
        self.ref_vel: Vec3 = ZERO  # and how fast it moves (the end of the last stage)

    # --- control --------------------------------------------------------------------------
    def set_current(self, seq: int, reset_jumps: bool = False) -> None:
        """Continue from item ``seq`` (the vehicle flies there from where it is)."""
        if not 0 <= seq < len(self.items):
            raise ValueError(f"item {seq} is not in this {len(self.items)}-item mission")
        if reset_jumps:
            self.jumps_left.clear()
        self.gates.clear()  # the held DO items of the leg left behind are dropped
        self.current_seq = seq
        self.finished = False
        self.holding = False
        self._started = False
        self._stage = None
        self._ref_point = None
        self.ref_vel = ZERO

    @property
    def wants_disarm(self) -> bool:
        """True while a LAND/RTL item descends to touchdown, and once one has touched down."""
        return self.landed_by_mission or (isinstance(self._stage, Descend) and self._stage.lands)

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
            problem = flight_problem(self.items, self.home)
            if problem:
                return self._fail(problem)
            if not self._warned and not self.flying_return:
                self._warned = True  # once per run: a continue (set_current) says nothing again
                for text in start_warnings(self.items, self.home, self.limits.acceptance_radius_m):
                    seq = int(text.split()[1].rstrip(":")) if text.startswith("item ") else 0
                    self._emit(Event.WARNING, seq, text)
            if not self._begin_item(t_s, pos):
                return None
        self._run_gates(t_s, pos)
        for _ in range(MAX_INSTANT_ITEMS):
            if not self._stage.done(t_s, pos, vel):
                break
            self._ref_point = self._stage.end_ned_m
            self.ref_vel = tuple(self._stage.end_vel)
            if self._stages:
                self._stage = self._stages.pop(0)(t_s, self._ref_point)
                continue
            self._emit(Event.REACHED, self.current_seq)
            self.gates.reached(self.current_seq)
            self._run_gates(t_s, pos)
            if self.items[self.current_seq].autocontinue == 0:
                # PX4's navigator (Mission::on_active): an item reached without autocontinue is
                # not advanced from; the vehicle holds there until the mission is continued
                # (a new current item: MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT)
                self.holding = True
                self._stage = Hold(self._ref_point)
                self._emit(Event.WARNING, self.current_seq, f"holding at item {self.current_seq} (autocontinue 0): "
                           f"set item {self.current_seq + 1} current to continue")
                break
            if not self._advance(t_s, self.current_seq + 1, pos):
                return None
        else:
            return self._fail("the mission loops without flying (DO_JUMP chain)")
        p, v, a = self._stage.sample(t_s)
        j, s = self._stage.jerk_snap(t_s)
        return Reference(p, v, a, self._heading, 0.0, j, s)

    # --- what the flight functions use ------------------------------------------------------
    def target(self, item: MissionItem, from_ned: Vec3) -> Vec3:
        """Where an item goes (NED from the origin); a position it leaves open is ``from_ned``'s."""
        h = geo.horizontal_ned(item, self.home, self.origin)
        d = geo.down_m(item, self.home, self.origin, self.terrain)
        n, e = h if h is not None else (from_ned[0], from_ned[1])
        return (n, e, from_ned[2] if d is None else d)

    def radius(self, item: MissionItem) -> float:
        return item.param2 if item.command == NAV_WAYPOINT and item.param2 > 0 else self.limits.acceptance_radius_m

    def home_ned(self) -> Vec3:
        return geo.home_ned(self.home, self.origin) if self.home is not None else (0.0, 0.0, 0.0)

    def set_heading_rad(self, yaw_rad: float) -> None:
        self._heading = (math.cos(yaw_rad), math.sin(yaw_rad))

    def heading_rad(self) -> float:
        """The heading the mission asks for (the vehicle's when it has asked none yet)."""
        if self._heading is None:
            return self.yaw_rad
        return math.atan2(self._heading[1], self._heading[0])

    def next_position_item(self, seq: int) -> MissionItem | None:
        """The next item after ``seq`` that flies to a point (None: there is none)."""
        return next_position_item(self.items, seq, geo.has_horizontal)

    def defer(self, condition: MissionItem, delay_s: float | None = None, distance_m: float | None = None) -> int:
        """Hold the deferrable DO items right after ``condition`` behind a gate
        (``mavreact.mission.gates``); the number of the item the mission goes on with."""
        seq = condition.seq + 1
        held = []
        while seq < len(self.items):
            spec = commands.get(self.items[seq].command)
            if spec is None or not spec.deferrable:
                break
            held.append(self.items[seq])
            seq += 1
        target_ne = target_seq = None
        if distance_m is not None:
            nav = self.next_position_item(seq - 1)
            if nav is not None:
                here = self._ref_point if self._ref_point is not None else ZERO
                target_ne, target_seq = self.target(nav, here)[:2], nav.seq
        self.gates.add(Gate(condition.seq, tuple(held), delay_s, distance_m, target_ne, target_seq))
        return seq

    def _run_gates(self, t_s: float, pos: Vec3, everything: bool = False) -> None:
        opened = self.gates.take_all() if everything else self.gates.take_open(t_s, pos)
        for gate in opened:
            for item in gate.items:
                spec = commands.get(item.command)
                spec.run(self, item)
                self._emit(Event.REACHED, item.seq)

    def request_return(self, seq: int) -> None:
        """Item ``seq`` asks for Return mode: the run ends there with ``Event.RETURN``."""
        self._return_seq = seq

    def hand_over(self, item: MissionItem) -> None:
        if self.command_handler is not None:
            self.command_handler(item)

    @staticmethod
    def seconds_until_time_of_day(hour: float, minute: float, second: float) -> float:
        """Seconds from now (UTC) to the next hour:minute:second (-1 / NaN fields: any)."""
        now = datetime.datetime.now(datetime.UTC)

        def part(v, current):
            return current if not math.isfinite(v) or v < 0 else int(v)
        target = now.replace(hour=part(hour, now.hour), minute=part(minute, now.minute),
                             second=part(second, now.second), microsecond=0)
        if target < now:
            target += datetime.timedelta(days=1)
        return (target - now).total_seconds()

    def descend_then_disarm(self, t, p0):
        stage = Descend(p0, t, self.limits.land_speed_m_s)
        done = stage.done

        def done_and_disarm(t_s, pos, vel):
            if done(t_s, pos, vel):
                self.landed_by_mission = True
                return True
            return False
        stage.done = done_and_disarm
        return stage

    # --- items ----------------------------------------------------------------------------
    def _advance(self, t_s: float, seq: int, pos: Vec3) -> bool:
        if seq >= len(self.items):
            self._run_gates(t_s, pos, everything=True)  # what is still held runs at the end
            self.finished = True
            self.current_seq = len(self.items) - 1
            self._stage = None
            self._emit(Event.COMPLETE, self.current_seq)
            return False
        self.current_seq = seq
        return self._begin_item(t_s, pos)

    def _begin_item(self, t_s: float, pos: Vec3) -> bool:
        """Make ``current_seq`` current; run instant items at once. False when the mission ended."""
        for _ in range(MAX_INSTANT_ITEMS):
            item = self.items[self.current_seq]
            self._emit(Event.CURRENT, item.seq)
            spec = commands.get(item.command)
            if is_home_row(item):
                nxt = item.seq + 1
            elif spec is not None and spec.run is not None:
                nxt = spec.run(self, item)
                nxt = item.seq + 1 if nxt is None else nxt
            elif spec is not None and spec.fly is not None:
                try:
                    factories = spec.fly(self, item)
                    if self._return_seq is not None:
                        # handed to Return mode; as PX4 ("switch to RTL mode and give up") the item is
                        # neither reached nor the mission complete (MAVSDK counts on that); held DO items run
                        self._run_gates(t_s, pos, everything=True)
                        self.finished = True
                        self._stage = None
                        self._emit(Event.RETURN, item.seq)
                        self._return_seq = None
                        return False
                    if not factories:  # nothing to fly here (a return passed by Return's own flight)
                        nxt = item.seq + 1
                    else:
                        self._stage = factories[0](t_s, self._ref_point)
                        self._stages = factories[1:]
                        return True
                except ValueError as exc:
                    self._fail(str(exc))
                    return False
            else:
                self._fail(f"item {item.seq}: command {item.command} cannot be flown")
                return False
            self._emit(Event.REACHED, item.seq)
            if nxt >= len(self.items):
                return self._advance(t_s, nxt, pos)
            self.current_seq = nxt
        self._fail("the mission loops without flying (DO_JUMP chain)")
        return False

    # --- events ---------------------------------------------------------------------------
    def _emit(self, event: Event, seq: int, text: str = "") -> None:
        self.events.append(Progress(event, seq, text))

    def _fail(self, text: str):
        self.finished = True
        self._stage = None
        self._emit(Event.ERROR, self.current_seq, text)
        return None
