"""Is the mission done, still going, or stuck? Decided from the vehicle's telemetry alone.

``MissionProgress`` is fed pymavlink messages of one vehicle with the wall time they arrived
(``feed(msg, wall_s)``) and told when the mission was started (``mark_started``); ``verdict(wall_s)``
says where the flight stands. No IO: the orchestrator does the reading, this decides.

- **complete**: the last item reached and held (``MISSION_ITEM_REACHED`` of the last item and
  ``MISSION_CURRENT.mission_state`` COMPLETE, or no mission state reported at all; not while
  disarmed in the air, coming down under a parachute), or the
  vehicle landed and disarmed at the end of the mission (on its last item, or on a LAND /
  RETURN_TO_LAUNCH item, which end a flight wherever they stand).
- **failed**:
  - *landed early*: disarmed on the ground before the end, and the end did not follow within
    ``DISARM_GRACE_S`` of wall time (the COMPLETE report may trail the disarm by a few frames);
  - *no progress*: no new item reached and less than ``MOVE_M`` of movement for
    ``stall_sim_s`` of sim time or ``stall_wall_s`` of wall time (a frozen sim clock is caught by
    the wall limit), plus the hold time of the item being flown (a long hold is not a stall);
  - *link lost*: nothing from the vehicle for ``link_lost_s`` of wall time;
  - *crashed*: the vehicle said ``crash: ...`` (the simulator's STATUSTEXT of a ground impact,
    forwarded by the controller, ``sitl.motor_faults``).
  The vehicle's last warning (``STATUSTEXT`` of severity WARNING or worse) is kept as the reason.

``FleetProgress`` combines vehicles: complete when all are, failed as soon as one fails.
"""
from __future__ import annotations

import enum
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from mavreact.contract import is_vehicle_heartbeat
from mavreact.protocol.statustext import reassemble

# MAVLink values used here (common.xml)
MAV_MODE_FLAG_SAFETY_ARMED = 128
MISSION_STATE_UNKNOWN = 0
MISSION_STATE_COMPLETE = 5
LANDED_STATE_UNDEFINED = 0
LANDED_STATE_ON_GROUND = 1
LANDED_STATE_IN_AIR = 2
MAV_SEVERITY_WARNING = 4
NAV_WAYPOINT, NAV_LOITER_TIME, NAV_RETURN_TO_LAUNCH, NAV_LAND = 16, 19, 20, 21
ENDING_COMMANDS = frozenset({NAV_LAND, NAV_RETURN_TO_LAUNCH})

STALL_SIM_S = 30.0
STALL_WALL_S = 60.0
LINK_LOST_S = 10.0
MOVE_M = 1.0
DISARM_GRACE_S = 2.0


class State(enum.Enum):
    RUNNING = "running"
    COMPLETE = "complete"
    FAILED = "failed"


class Reason(enum.Enum):
    """Why a flight ended (or ``NONE`` while it runs)."""

    NONE = "none"
    LAST_ITEM_HELD = "last item reached and held"
    LANDED = "landed and disarmed"
    LANDED_EARLY = "landed and disarmed before the end of the mission"
    NO_PROGRESS = "no progress"
    LINK_LOST = "link lost"
    CRASHED = "crashed"


CRASH_PREFIX = "crash:"  # the simulator's STATUSTEXT of a ground impact (sitl.motor_faults)


@dataclass(frozen=True)
class Verdict:
    state: State
    reason: Reason = Reason.NONE
    text: str = ""

    @property
    def done(self) -> bool:
        return self.state is not State.RUNNING


RUNNING = Verdict(State.RUNNING)


@dataclass(frozen=True)
class Limits:
    """When a flight counts as stuck: seconds of sim time / wall time without progress,
    metres of movement that count as progress, wall seconds of silence that mean a lost link."""

    stall_sim_s: float = STALL_SIM_S
    stall_wall_s: float = STALL_WALL_S
    move_m: float = MOVE_M
    link_lost_s: float = LINK_LOST_S
    disarm_grace_s: float = DISARM_GRACE_S

    def __post_init__(self) -> None:
        for name in ("stall_sim_s", "stall_wall_s", "move_m", "link_lost_s", "disarm_grace_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"progress limit {name} must be a number > 0, got {value!r}")


def hold_time_s(item: Any) -> float:
    """Seconds an item asks the vehicle to stay (waypoint hold, loiter time); 0 otherwise."""
    if item is None or item.command not in (NAV_WAYPOINT, NAV_LOITER_TIME):
        return 0.0
    p1 = float(item.param1)
    return p1 if math.isfinite(p1) and p1 > 0 else 0.0


class MissionProgress:
    """Progress of one vehicle (``sysid``) through a mission of ``total`` items.

    ``items``: the mission (for hold times and LAND/RTL items; optional). Times: ``wall_s`` is
    any monotonic wall clock in seconds; sim time comes from the messages' ``time_boot_ms``.
    """

    def __init__(self, sysid: int, total: int, items: Sequence[Any] = (), limits: Limits = Limits()) -> None:
        if total < 1:
            raise ValueError(f"a mission needs at least one item, got {total}")
        self.sysid = sysid
        self.total = total
        self.items = list(items)
        self.limits = limits
        self.started_wall_s: float | None = None
        self.started_sim_s: float | None = None
        self.sim_s: float | None = None
        self.last_wall_s: float | None = None
        self.armed: bool | None = None
        self.armed_since_start = False
        self.landed_state = LANDED_STATE_UNDEFINED
        self.current_seq: int | None = None
        self.mission_state: int | None = None
        self.reached: list[int] = []  # in the order first reached
        self.reached_sim_s: dict[int, float] = {}
        self.pos_ned_m: tuple[float, float, float] | None = None
        self.last_warning = ""
        self.crash_text: str | None = None  # the vehicle's "crash: ..." STATUSTEXT, once heard
        self._statustext_parts: dict[int, dict[int, str]] = {}  # long texts being joined
        self._anchor: tuple[float | None, float, tuple[float, float, float] | None] | None = None
        self._down_since_wall_s: float | None = None
        self._ended: Verdict | None = None
        self._handlers = {
            "HEARTBEAT": self._heartbeat, "EXTENDED_SYS_STATE": self._extended_sys_state,
            "MISSION_CURRENT": self._mission_current, "MISSION_ITEM_REACHED": self._item_reached,
            "LOCAL_POSITION_NED": self._local_position, "STATUSTEXT": self._statustext,
        }

    # ---- input ------------------------------------------------------------------------
    def mark_started(self, wall_s: float) -> None:
        """The mission was started (MISSION_START accepted) at ``wall_s``."""
        self.started_wall_s = wall_s
        self.started_sim_s = self.sim_s
        self.armed_since_start = bool(self.armed)
        self._anchor = (self.sim_s, wall_s, self.pos_ned_m)

    def feed(self, msg: Any, wall_s: float) -> None:
        """One message received at ``wall_s``; messages of other systems are ignored."""
        if msg.get_srcSystem() != self.sysid:
            return
        handler = self._handlers.get(msg.get_type())
        if handler is None and not hasattr(msg, "time_boot_ms"):
            self.last_wall_s = wall_s
            return
        if msg.get_type() == "HEARTBEAT" and not is_vehicle_heartbeat(msg):
            return
        self.last_wall_s = wall_s
        t_ms = getattr(msg, "time_boot_ms", None)
        if isinstance(t_ms, int) and t_ms > 0:
            self.sim_s = t_ms / 1000.0
            if self._anchor is not None and self._anchor[0] is None:
                self._anchor = (self.sim_s, self._anchor[1], self._anchor[2])
        if handler is not None:
            handler(msg, wall_s)

    def _heartbeat(self, msg: Any, wall_s: float) -> None:
        self.armed = bool(msg.base_mode & MAV_MODE_FLAG_SAFETY_ARMED)
        if self.armed and self.started_wall_s is not None:
            self.armed_since_start = True

    def _extended_sys_state(self, msg: Any, wall_s: float) -> None:
        self.landed_state = int(msg.landed_state)

    def _mission_current(self, msg: Any, wall_s: float) -> None:
        if self.current_seq is not None and msg.seq != self.current_seq:
            self._progressed(wall_s)
        self.current_seq = int(msg.seq)
        self.mission_state = int(getattr(msg, "mission_state", MISSION_STATE_UNKNOWN))

    def _item_reached(self, msg: Any, wall_s: float) -> None:
        seq = int(msg.seq)
        if seq not in self.reached_sim_s:
            self.reached.append(seq)
            self.reached_sim_s[seq] = self.sim_s if self.sim_s is not None else math.nan
            self._progressed(wall_s)

    def _local_position(self, msg: Any, wall_s: float) -> None:
        self.pos_ned_m = (float(msg.x), float(msg.y), float(msg.z))
        if self._anchor is not None and self._anchor[2] is None:
            self._anchor = (self._anchor[0], self._anchor[1], self.pos_ned_m)
        elif self._anchor is not None and math.dist(self._anchor[2], self.pos_ned_m) >= self.limits.move_m:
            self._progressed(wall_s)

    def _statustext(self, msg: Any, wall_s: float) -> None:
        text = reassemble(self._statustext_parts, msg)  # a long warning is kept whole, not its last chunk
        if text is not None and msg.severity <= MAV_SEVERITY_WARNING:
            self.last_warning = text.strip()
            if self.crash_text is None and self.last_warning.startswith(CRASH_PREFIX):
                self.crash_text = self.last_warning

    def _progressed(self, wall_s: float) -> None:
        if self._anchor is not None:
            self._anchor = (self.sim_s, wall_s, self.pos_ned_m)

    # ---- output -----------------------------------------------------------------------
    @property
    def items_reached(self) -> int:
        return len(self.reached)

    @property
    def flown_sim_s(self) -> float | None:
        """Sim seconds from the start of the mission to the last telemetry."""
        if self.started_sim_s is None or self.sim_s is None:
            return None
        return self.sim_s - self.started_sim_s

    def where(self) -> str:
        """``item k of N`` (1-based, as a pilot counts) for messages."""
        if self.current_seq is None:
            return f"before item 1 of {self.total}"
        return f"at item {self.current_seq + 1} of {self.total}"

    def _item(self, seq: int | None) -> Any:
        return self.items[seq] if seq is not None and 0 <= seq < len(self.items) else None

    def verdict(self, wall_s: float) -> Verdict:
        """Where the flight stands at ``wall_s``; once complete or failed it stays so."""
        if self._ended is None and self.started_wall_s is not None:
            v = self._decide(wall_s)
            if v.done:
                self._ended = v
            return v
        return self._ended or RUNNING

    def _decide(self, wall_s: float) -> Verdict:
        lim = self.limits
        last = self.total - 1
        v = f"vehicle {self.sysid}"
        if self.crash_text is not None:
            return Verdict(State.FAILED, Reason.CRASHED, f"{v} crashed ({self.crash_text}) {self.where()}")
        landed = self.armed is False and self.armed_since_start and self.landed_state in (
            LANDED_STATE_ON_GROUND, LANDED_STATE_UNDEFINED)
        falling = self.armed is False and self.landed_state == LANDED_STATE_IN_AIR  # under a parachute: not held
        if (last in self.reached_sim_s and self.mission_state in (MISSION_STATE_COMPLETE, MISSION_STATE_UNKNOWN, None)
                and not falling and not (landed and self.landed_state == LANDED_STATE_ON_GROUND)):
            return Verdict(State.COMPLETE, Reason.LAST_ITEM_HELD,
                           f"{v}: item {self.total} of {self.total} reached and held")
        if landed:
            at_end = (self.mission_state == MISSION_STATE_COMPLETE or self.current_seq == last
                      or getattr(self._item(self.current_seq), "command", None) in ENDING_COMMANDS)
            if at_end:
                return Verdict(State.COMPLETE, Reason.LANDED, f"{v}: landed and disarmed {self.where()}")
            if self._down_since_wall_s is None:
                self._down_since_wall_s = wall_s
            elif wall_s - self._down_since_wall_s >= lim.disarm_grace_s:
                return Verdict(State.FAILED, Reason.LANDED_EARLY,
                               f"{v}: landed and disarmed {self.where()}, before the end of the mission"
                               + self._says())
        else:
            self._down_since_wall_s = None
        heard = self.last_wall_s if self.last_wall_s is not None else self.started_wall_s
        if wall_s - heard >= lim.link_lost_s:
            return Verdict(State.FAILED, Reason.LINK_LOST,
                           f"{v}: nothing heard for {wall_s - heard:.0f} s (link lost) {self.where()}" + self._says())
        anchor_sim, anchor_wall, _ = self._anchor
        hold = hold_time_s(self._item(self.current_seq))
        if anchor_sim is not None and self.sim_s is not None and self.sim_s - anchor_sim >= lim.stall_sim_s + hold:
            return self._stalled(f"{self.sim_s - anchor_sim:.0f} s of sim time")
        if wall_s - anchor_wall >= lim.stall_wall_s + hold:
            return self._stalled(f"{wall_s - anchor_wall:.0f} s of wall time")
        return RUNNING

    def _stalled(self, how_long: str) -> Verdict:
        return Verdict(State.FAILED, Reason.NO_PROGRESS,
                       f"vehicle {self.sysid}: no progress for {how_long} (no new item reached, moved less than "
                       f"{self.limits.move_m:g} m) {self.where()}" + self._says())

    def _says(self) -> str:
        return f"; vehicle says: {self.last_warning}" if self.last_warning else ""


class FleetProgress:
    """Several vehicles flying at once: complete when every one is, failed when any one is."""

    def __init__(self, vehicles: Iterable[MissionProgress]) -> None:
        self.vehicles = list(vehicles)
        self._by_sysid = {p.sysid: p for p in self.vehicles}

    def feed(self, msg: Any, wall_s: float) -> None:
        p = self._by_sysid.get(msg.get_srcSystem())
        if p is not None:
            p.feed(msg, wall_s)

    def mark_started(self, wall_s: float) -> None:
        for p in self.vehicles:
            p.mark_started(wall_s)

    def verdict(self, wall_s: float) -> Verdict:
        verdicts = [p.verdict(wall_s) for p in self.vehicles]
        failed = [v for v in verdicts if v.state is State.FAILED]
        if failed:
            return failed[0]
        if all(v.state is State.COMPLETE for v in verdicts):
            if len(verdicts) == 1:
                return verdicts[0]
            return Verdict(State.COMPLETE, verdicts[0].reason, f"all {len(verdicts)} vehicles completed the mission")
        return RUNNING
