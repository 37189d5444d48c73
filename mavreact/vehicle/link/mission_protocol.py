"""The vehicle end of MAVLink's mission microservice, and the mission mode's reference.

Upload (mavlink.io): ``MISSION_COUNT`` -> the vehicle requests each item in turn with
``MISSION_REQUEST_INT`` -> ``MISSION_ITEM_INT`` (or the old ``MISSION_ITEM``) -> ...
-> ``MISSION_ACK``. Items land in a ``mavreact.mission.store.Upload`` and the stored mission
changes only when the last one has arrived and the whole mission is valid; a timeout (an item
re-requested every ``ITEM_TIMEOUT_S`` of wall time for ``STALL_S`` without a new item: an upload
goes on while it makes progress, however lossy the link), a cancel
(``MISSION_ACK`` from the uploader, which must pass ``write_allowed`` too), an invalid item, or a new ``MISSION_COUNT``
from the uploader drop the upload and keep the old mission, flying; another sender's ``MISSION_COUNT`` is
refused with ``MAV_MISSION_ERROR`` and the upload goes on (as PX4). An uploader that answers
``MISSION_REQUEST_INT`` with ``MISSION_ACK`` UNSUPPORTED, or sends the old ``MISSION_ITEM``, is asked
with ``MISSION_REQUEST`` (as PX4's ``_int_mode``). Download answers ``MISSION_REQUEST_LIST`` and every
(possibly parallel, possibly repeated) ``MISSION_REQUEST_INT`` / ``MISSION_REQUEST`` from the
store, so items come back exactly as uploaded. All of it works for the three mission types
(``MAV_MISSION_TYPE_MISSION``, ``FENCE``, ``RALLY``), each with its own store
(``mavreact.mission.store.MissionStores``) and checks (``mavreact.mission.fence_items``); one
transfer at a time, as PX4; ``MISSION_CLEAR_ALL`` clears one type or, with
``MAV_MISSION_TYPE_ALL``, all three. Another type is answered ``MAV_MISSION_UNSUPPORTED``.
Writes need ``ctx.write_allowed`` (signing), else ``DENIED``.

Flying: ``reference(t_s, state)`` runs a ``mavreact.mission.executor.MissionExecutor`` on the
stored mission; its progress goes out as ``MISSION_CURRENT`` (on every change and at
``CURRENT_PERIOD_S`` from ``tick``) and ``MISSION_ITEM_REACHED``. A NAV_RETURN_TO_LAUNCH item
ends the mission's reference there and asks for Return mode (``take_return_request``, which the
autopilot polls), as PX4's navigator hands the item to commander as a vehicle command; Return
mode's flight along the mission (``reference(..., as_return=True)``) passes such items.
"""
from __future__ import annotations

import math
from typing import Any, Protocol

from pymavlink.dialects.v20 import common as mavlink

from mavreact.mission import checks as mission_checks
from mavreact.mission import commands as mission_commands
from mavreact.mission import flight as mission_flight
from mavreact.mission.executor import Event, MissionExecutor
from mavreact.mission.items import (
    DO_CHANGE_SPEED,
    FRAME_MISSION,
    MISSION_TYPE_ALL,
    MISSION_TYPE_FENCE,
    MISSION_TYPE_MISSION,
    MISSION_TYPE_NAMES,
    MISSION_TYPES,
    MissionItem,
)
from mavreact.mission.limits import Limits
from mavreact.mission.store import MissionStore, MissionStores, Upload
from mavreact.mission.validate import MissionResult, Verdict, flight_problem, result_name
from mavreact.mission.wire import MissionState, item_from_message, item_to_message
from mavreact.protocol.enums import MavResult
from mavreact.protocol.modes import FlightMode
from mavreact.vehicle.link.registry import ANSWERED, Inbound


class MissionContext(Protocol):
    """What the mission service uses of the vehicle: ``context.VehicleContext``, or a test's own.
    ``autopilot`` None: no flight modes (the service keeps its own idea of whether the mission
    is flown); ``run_command`` runs a mission's DO item as COMMAND_LONG would: (MavResult, reason)."""

    @property
    def sysid(self) -> int: ...

    @property
    def home(self) -> Any: ...

    @property
    def origin(self) -> Any: ...

    @property
    def params(self) -> Any: ...

    @property
    def terrain(self) -> Any: ...

    @property
    def autopilot(self) -> Any: ...

    def send(self, msg: Any, link: Any = None, to: Inbound | None = None) -> None: ...

    def requester(self) -> Inbound | None: ...

    def statustext(self, text: str, severity: int = 6) -> None: ...

    def write_allowed(self, inbound: Inbound) -> bool: ...

    def set_mode(self, mode: FlightMode) -> tuple[MavResult, str]: ...

    def run_command(self, cmd: Any) -> tuple[MavResult, str]: ...

ITEM_TIMEOUT_S = 0.25
STALL_S = 5.0  # an upload is given up after this long without a new item (not after a count per item)
MAX_RETRIES = int(STALL_S / ITEM_TIMEOUT_S)  # re-requests of one item; the count restarts at every new item
CURRENT_PERIOD_S = 1.0
RESUME_GAP_S = 0.5  # sim time without a reference call: the mode was left and re-entered

SEV_ERROR, SEV_WARNING, SEV_INFO = 3, 4, 6
MAV_CMD_DO_SET_MISSION_CURRENT = 224
MAV_CMD_MISSION_START = 300


class _Transfer:
    """One upload in progress: of which type, into which store, who sends it, over which link,
    and its retry clock; ``requester``: its MISSION_COUNT, whose sender gets the re-requests and
    the ACK of a timeout (``send(to=)``: admitted or not)."""

    def __init__(self, upload: Upload, link, peer: tuple[int, int], store: MissionStore, requester=None) -> None:
        self.upload = upload
        self.store = store
        self.mission_type = store.mission_type
        self.link = link
        self.peer = peer
        self.requester = requester
        self.retries = 0
        self.last_activity_s: float | None = None  # wall time; None: set by the next tick
        self.int_requests = True  # MISSION_REQUEST_INT; False: the old MISSION_REQUEST, as the uploader speaks


class MissionService:
    """See the module docstring. ``ctx`` is ``mavreact.vehicle.context.VehicleContext``."""

    def __init__(self, ctx: MissionContext, limit_items: int | None = None, stream_current: bool = False) -> None:
        self.ctx = ctx
        self.stores = MissionStores(limit_items) if limit_items else MissionStores()
        self.store = self.stores.mission  # the mission flown (type MISSION)
        self.stream_current = stream_current  # True: tick sends MISSION_CURRENT (the vehicle's streams do not)
        self._transfer: _Transfer | None = None
        self._last_upload: tuple | None = None  # (peer, count, type) of the last accepted upload, to re-ACK
        self._executor: MissionExecutor | None = None
        self._executor_generation = -1
        self._current_seq = 0
        self._state = MissionState.NO_MISSION
        self._last_ref_t_s: float | None = None
        self._next_current_s: float | None = None
        self._in_mission_mode = False
        self._return_requested = False
        self._executor_as_return = False
        self._handlers = {
            "MISSION_COUNT": self._on_count, "MISSION_ITEM_INT": self._on_item, "MISSION_ITEM": self._on_item,
            "MISSION_REQUEST_LIST": self._on_request_list, "MISSION_REQUEST_INT": self._on_request,
            "MISSION_REQUEST": self._on_request, "MISSION_ACK": self._on_ack,
            "MISSION_CLEAR_ALL": self._on_clear, "MISSION_SET_CURRENT": self._on_set_current,
            "MISSION_WRITE_PARTIAL_LIST": self._on_partial, "MISSION_REQUEST_PARTIAL_LIST": self._on_partial,
        }
        # what this service declares to the vehicle's registry (``mavreact.vehicle.link.registry``)
        self.messages = dict.fromkeys(self._handlers, self.on_message)
        self.commands = {MAV_CMD_MISSION_START: self.mission_start, MAV_CMD_DO_SET_MISSION_CURRENT: self.set_current,
                         mavlink.MAV_CMD_DO_CHANGE_SPEED: self.change_speed}

    # ------------------------------------------------------------------ public
    @property
    def current_seq(self) -> int:
        return self._current_seq

    @property
    def mission_state(self) -> MissionState:
        return self._state

    @property
    def uploading(self) -> bool:
        return self._transfer is not None

    def on_message(self, ctx, inbound) -> None:
        """One mission-protocol message (``messages``): for this system (or broadcast), to its handler."""
        if self._for_us(inbound.msg):
            self._handlers[inbound.name](inbound)

    def handle(self, msg, link) -> bool:
        """``on_message`` without a vehicle (tests): True if ``msg`` is a mission-protocol message."""
        if msg.get_type() not in self._handlers:
            return False
        self.on_message(self.ctx, Inbound(msg, link))
        return True

    def tick(self, wall_s: float) -> None:
        """Transfer timeouts and retries (wall time) and the periodic ``MISSION_CURRENT``."""
        tr = self._transfer
        if tr is not None:
            if tr.last_activity_s is None:
                tr.last_activity_s = wall_s
            elif wall_s - tr.last_activity_s >= ITEM_TIMEOUT_S:
                tr.retries += 1
                if tr.retries > MAX_RETRIES:
                    self._abort(MissionResult.OPERATION_CANCELLED,
                                f"mission upload timed out at item {tr.upload.next_seq} of {tr.upload.count}; "
                                "old mission kept")
                else:
                    tr.last_activity_s = wall_s
                    self._request(tr)
        if self.stream_current:
            if self._next_current_s is None or wall_s >= self._next_current_s:
                self._next_current_s = wall_s + CURRENT_PERIOD_S
                self.ctx.send(self.mission_current_message())

    def mission_current(self) -> tuple[int, int, int, int]:
        """``MISSION_CURRENT``'s fields now: seq, total, mission_state, mission_mode (1: in
        mission mode, 2: suspended, 0: not started)."""
        self._refresh_state()
        state = self._state
        mode = 1 if self._in_mission_mode else 2 if state in (MissionState.ACTIVE, MissionState.PAUSED) else 0
        if state is MissionState.PAUSED and not self._pausing_mode():
            # PX4 (``MavlinkMissionManager::get_mission_state``): a started, unfinished mission is
            # ACTIVE in Mission, PAUSED in Hold (AUTO_LOITER) and UNKNOWN in any other mode (Return,
            # Land, Position, Offboard ...); ours is also PAUSED in Mission mode when stopped there
            state = MissionState.UNKNOWN
        return (self._current_seq, self.store.count, int(state), mode)

    def _pausing_mode(self) -> bool:
        """In Hold or Mission mode, or no flight modes known (a service without an autopilot)."""
        autopilot = self.ctx.autopilot
        return autopilot is None or autopilot.mode in (FlightMode.HOLD, FlightMode.MISSION)

    def mission_current_message(self):
        return mavlink.MAVLink_mission_current_message(*self.mission_current())

    def reference(self, t_s: float, state, as_return: bool = False):
        """The mission mode's desired motion now, or None (no mission, finished, or a return
        item reached: ``take_return_request``). ``as_return``: Return mode flies the mission."""
        resumed = self._last_ref_t_s is None or t_s - self._last_ref_t_s > RESUME_GAP_S
        if self._executor is not None and self._executor_as_return != as_return:
            self._executor = None  # the mission flown by another mode: a new run from the current item
        self._executor_as_return = as_return
        self._last_ref_t_s = t_s
        self._in_mission_mode = True
        if not self.store.count:
            self._executor = None
            return None
        ex = self._executor
        if ex is None or self._executor_generation != self.store.generation:
            ex = self._new_executor(self._current_seq)
        elif resumed and (ex.finished or ex.home != self.ctx.home):
            ex = self._new_executor(0 if ex.finished else self._current_seq)
        elif resumed:
            ex.set_current(self._current_seq)
        pos, vel = _pos_vel(state)
        q = getattr(state, "q", None)
        if q is not None and len(q) == 4:
            w, x, y, z = q
            ex.yaw_rad = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        ref = ex.reference(t_s, pos, vel)
        self._publish(ex.drain_events())
        if ref is None:
            self._in_mission_mode = False
        return ref

    def on_new_simulation(self) -> None:
        """A new simulation (``mavreact.vehicle.simlink.watch``): the items and the current item stay;
        the executor of the old flight (its home, its sim times) is forgotten and the mission is
        not flown until started again."""
        self._executor = None
        self._last_ref_t_s = None
        self._in_mission_mode = False
        if self._state is MissionState.ACTIVE:
            self._state = MissionState.PAUSED

    def take_return_request(self) -> bool:
        """True once after the mission reached a NAV_RETURN_TO_LAUNCH item (switch to Return)."""
        asked, self._return_requested = self._return_requested, False
        return asked

    def start_from(self, seq: int) -> None:
        """Fly from item ``seq`` at the next ``reference`` (Return mode along the mission)."""
        if 0 <= seq < self.store.count:
            self._current_seq = seq
        self._executor = None
        self._last_ref_t_s = None

    def goal_ned_m(self):
        """The point the mission flies to now (NED, m), or None outside a running mission."""
        ex = self._executor
        return ex.goal_ned_m() if ex is not None and self._in_mission_mode else None

    def wants_disarm(self) -> bool:
        """Whether a touchdown now is the mission's own landing (LAND / RTL item): disarm."""
        return self._executor is not None and self._executor.wants_disarm

    # ------------------------------------------------------------------ upload
    def _on_count(self, inbound) -> None:
        msg, link = inbound.msg, inbound.link
        mission_type = getattr(msg, "mission_type", MISSION_TYPE_MISSION)
        store = self.stores.get(mission_type)
        if store is None:
            self._ack(msg, link, MissionResult.UNSUPPORTED, mission_type,
                      f"mission type {mission_type} is not supported (0 mission, 1 fence, 2 rally)")
            return
        what = MISSION_TYPE_NAMES[mission_type]
        if not self.ctx.write_allowed(inbound):
            self._ack(msg, link, MissionResult.DENIED, mission_type, f"{what} upload denied: unsigned message")
            return
        if self._transfer is not None:
            tr = self._transfer
            if tr.peer != _peer(msg):  # as PX4: another uploader is refused, the upload goes on
                self._ack(msg, link, MissionResult.ERROR, mission_type,
                          f"{what} upload refused: busy with an upload from {tr.peer[0]}/{tr.peer[1]}")
                return
            same = tr.upload.count == msg.count and tr.mission_type == mission_type
            if same and tr.upload.next_seq == 0:  # a repeated MISSION_COUNT: request again
                tr.last_activity_s = None
                self._request(tr)
                return
            old = MISSION_TYPE_NAMES[tr.mission_type]
            self.ctx.statustext(f"{old} upload restarted by a new MISSION_COUNT; old {old} kept", SEV_WARNING)
            self._transfer = None
        begun = store.begin_upload(int(msg.count), self.ctx.home)
        if isinstance(begun, Verdict):
            self._ack(msg, link, begun.result, mission_type, f"{what} upload refused: {begun.reason}")
            return
        if begun.count == 0:
            self._clear(mission_type)
            self._ack(msg, link, MissionResult.ACCEPTED, mission_type)
            return
        self._last_upload = None
        self._transfer = _Transfer(begun, link, _peer(msg), store, self.ctx.requester())
        self._request(self._transfer)

    def _on_item(self, inbound) -> None:
        msg, link = inbound.msg, inbound.link
        tr = self._transfer
        mission_type = getattr(msg, "mission_type", MISSION_TYPE_MISSION)
        if tr is None or tr.peer != _peer(msg):
            last = self._last_upload
            if last is not None and last == (_peer(msg), msg.seq + 1, mission_type):
                self._ack(msg, link, MissionResult.ACCEPTED, mission_type)  # our ACK was lost: the uploader repeats its last item
            return
        what = MISSION_TYPE_NAMES[tr.mission_type]
        if mission_type != tr.mission_type:  # as PX4: an item of another type ends the transfer with an error
            self._abort(MissionResult.ERROR, f"{what} upload refused: item {msg.seq} is of mission type {mission_type}, "
                        f"the upload of type {tr.mission_type}; old {what} kept")
            return
        if not self.ctx.write_allowed(inbound):
            self._abort(MissionResult.DENIED, f"{what} upload denied: unsigned message")
            return
        if msg.seq != tr.upload.next_seq:
            # as PX4 (mavlink_mission.cpp): an item not asked for is ignored, a duplicate of one we
            # have (our request was repeated) or one ahead of it (reordered, or sent unasked); the
            # re-request of the awaited item follows on its timeout
            return
        tr.int_requests = msg.get_type() == "MISSION_ITEM_INT"  # as PX4: ask in the form the uploader answers
        verdict = tr.upload.add(item_from_message(msg))
        if not verdict.ok:
            self._abort(verdict.result, f"{what} upload refused: {verdict.reason}; old {what} kept")
            return
        tr.retries = 0
        tr.last_activity_s = None
        if not tr.upload.complete:
            self._request(tr)
            return
        self._transfer = None
        verdict = tr.store.commit(tr.upload)
        if not verdict.ok:
            self._ack(msg, link, verdict.result, tr.mission_type,
                      f"{what} upload refused: {verdict.reason}; old {what} kept")
            return
        self._last_upload = (tr.peer, tr.upload.count, tr.mission_type)
        self._ack(msg, link, MissionResult.ACCEPTED, tr.mission_type)
        if tr.mission_type == MISSION_TYPE_MISSION:
            self._on_new_mission()
            self.ctx.statustext(f"mission accepted: {self.store.count} items", SEV_INFO)
        else:
            label = "geofence" if tr.mission_type == MISSION_TYPE_FENCE else "rally points"
            self.ctx.statustext(f"{label} accepted: {tr.store.count} items", SEV_INFO)

    def _on_ack(self, inbound) -> None:
        msg = inbound.msg
        tr = self._transfer
        if (tr is not None and tr.peer == _peer(msg) and getattr(msg, "mission_type", 0) == tr.mission_type
                and self.ctx.write_allowed(inbound)):  # with signing on, a forged ACK must not cancel it
            if msg.type == MissionResult.UNSUPPORTED and tr.int_requests:
                # an uploader without MISSION_REQUEST_INT says so: ask again with MISSION_REQUEST, as PX4
                tr.int_requests = False
                self._request(tr)
                return
            self._transfer = None
            what = MISSION_TYPE_NAMES[tr.mission_type]
            self.ctx.statustext(f"{what} upload cancelled by the ground station ({result_name(msg.type)}); "
                                f"old {what} kept", SEV_WARNING)

    def _request(self, tr: _Transfer) -> None:
        request = mavlink.MAVLink_mission_request_int_message if tr.int_requests else mavlink.MAVLink_mission_request_message
        self.ctx.send(request(tr.peer[0], tr.peer[1], tr.upload.next_seq, tr.mission_type), tr.link, to=tr.requester)

    def _abort(self, result: MissionResult, reason: str) -> None:
        tr, self._transfer = self._transfer, None
        if tr is not None:
            self.ctx.send(mavlink.MAVLink_mission_ack_message(tr.peer[0], tr.peer[1], int(result), tr.mission_type),
                          tr.link, to=tr.requester)
        self.ctx.statustext(reason, SEV_WARNING)

    # ------------------------------------------------------------------ download, clear, current
    def _on_request_list(self, inbound) -> None:
        msg, link = inbound.msg, inbound.link
        mission_type = getattr(msg, "mission_type", MISSION_TYPE_MISSION)
        store = self.stores.get(mission_type)
        if store is None:
            self._ack(msg, link, MissionResult.UNSUPPORTED, mission_type)
            return
        sysid, compid = _peer(msg)
        self.ctx.send(mavlink.MAVLink_mission_count_message(sysid, compid, store.count, mission_type), link)

    def _on_request(self, inbound) -> None:
        msg, link = inbound.msg, inbound.link
        mission_type = getattr(msg, "mission_type", MISSION_TYPE_MISSION)
        store = self.stores.get(mission_type)
        if store is None:
            self._ack(msg, link, MissionResult.UNSUPPORTED, mission_type)
            return
        if not 0 <= msg.seq < store.count:
            what = MISSION_TYPE_NAMES[mission_type]
            self._ack(msg, link, MissionResult.INVALID_SEQUENCE, mission_type,
                      f"{what} download: no item {msg.seq} (the {what} has {store.count})")
            return
        sysid, compid = _peer(msg)
        item = store.items[msg.seq]
        self.ctx.send(item_to_message(item, sysid, compid, as_int=msg.get_type() == "MISSION_REQUEST_INT"), link)

    def _on_clear(self, inbound) -> None:
        msg, link = inbound.msg, inbound.link
        mission_type = getattr(msg, "mission_type", MISSION_TYPE_MISSION)
        if mission_type not in MISSION_TYPES and mission_type != MISSION_TYPE_ALL:
            self._ack(msg, link, MissionResult.UNSUPPORTED, mission_type)
            return
        if not self.ctx.write_allowed(inbound):
            self._ack(msg, link, MissionResult.DENIED, mission_type, "mission clear denied: unsigned message")
            return
        for t in (MISSION_TYPES if mission_type == MISSION_TYPE_ALL else (mission_type,)):
            self._clear(t)
        self._ack(msg, link, MissionResult.ACCEPTED, mission_type)

    def _on_partial(self, inbound) -> None:
        msg, link = inbound.msg, inbound.link
        self._ack(msg, link, MissionResult.UNSUPPORTED, getattr(msg, "mission_type", MISSION_TYPE_MISSION),
                  "partial mission lists are not supported: upload the whole mission")

    def mission_start(self, ctx, cmd, link):
        """``MAV_CMD_MISSION_START`` from the ground: refused without a mission; else the first item
        (param1, if given) becomes current and the vehicle switches to mission mode."""
        if link is not None:  # (a mission's own item is flown as it is)
            if not self.store.count:
                self._command_ack(cmd, link, MavResult.DENIED)
                self.ctx.statustext("mission start denied: no mission uploaded", SEV_WARNING)
                return ANSWERED
            problem = flight_problem(self.store.items, self.ctx.home)
            if problem:
                self._command_ack(cmd, link, MavResult.DENIED)
                self.ctx.statustext(f"mission start denied: {problem}", SEV_WARNING)
                return ANSWERED
            first = cmd.params[0]
            if math.isfinite(first) and first == int(first) and 0 <= first < self.store.count:
                self._set_current(int(first), False)
        return self.ctx.set_mode(FlightMode.MISSION)

    def _on_set_current(self, inbound) -> None:
        msg = inbound.msg
        if not self.ctx.write_allowed(inbound):
            self.ctx.statustext("set current item denied: unsigned message", SEV_WARNING)
            return
        reason = self._set_current(int(msg.seq), False)
        if reason:
            self.ctx.statustext(reason, SEV_WARNING)

    def set_current(self, ctx, cmd, link):
        """``MAV_CMD_DO_SET_MISSION_CURRENT`` from the ground (the write gate passed): the item
        ``param1`` (-1: the current one) becomes current; ``param2`` 1 resets the mission."""
        if link is None:  # a mission's own DO_SET_MISSION_CURRENT item: not flown
            return MavResult.UNSUPPORTED, ""
        seq = cmd.params[0]
        reset = cmd.params[1] == 1
        if not math.isfinite(seq) or seq != int(seq):
            self._command_ack(cmd, link, MavResult.FAILED)
            self.ctx.statustext(f"set current item: {seq!r} is not an item number", SEV_WARNING)
            return ANSWERED
        reason = self._set_current(self._current_seq if seq == -1 else int(seq), reset)
        self._command_ack(cmd, link, MavResult.FAILED if reason else MavResult.ACCEPTED)
        if reason:
            self.ctx.statustext(reason, SEV_WARNING)
        return ANSWERED

    def change_speed(self, ctx, cmd, link):
        """``MAV_CMD_DO_CHANGE_SPEED`` from the ground, as PX4's navigator takes it: the speed
        (param1 its kind: 0/1 horizontal, 2 climb, 3 descent; param2 m/s, -1 unchanged, -2 the
        default) is checked as the mission item's is and set as the flying mission's cruise speed,
        what the mission's own DO_CHANGE_SPEED item sets (it shapes the legs planned from then on).
        PX4 resets the cruising speed whenever a mode starts, so in another mode it changes
        nothing, and PX4 answers ACCEPTED all the same."""
        item = MissionItem(0, FRAME_MISSION, DO_CHANGE_SPEED, param1=cmd.params[0], param2=cmd.params[1],
                           param3=cmd.params[2])
        verdict = mission_checks.change_speed(item, 1, self.ctx.home)
        if verdict is not None:
            return MavResult.DENIED, "change speed: " + verdict.reason.split(": ", 1)[-1]
        ex = self._executor
        if ex is not None and self._in_mission_mode and self._executor_generation == self.store.generation:
            mission_flight.change_speed(ex, item)
        return MavResult.ACCEPTED, ""

    def _set_current(self, seq: int, reset: bool) -> str:
        if not 0 <= seq < self.store.count:
            return f"set current item: no item {seq} (the mission has {self.store.count})"
        self._current_seq = seq
        if self._executor is not None and self._executor_generation == self.store.generation:
            self._executor.set_current(seq, reset_jumps=reset)
        if self._state is MissionState.COMPLETE:
            self._state = MissionState.PAUSED
        self.ctx.send(self.mission_current_message())
        return ""

    # ------------------------------------------------------------------ mission changes, progress
    def _clear(self, mission_type: int) -> None:
        """Empty the store of ``mission_type``."""
        self.stores.by_type[mission_type].clear()
        if mission_type == MISSION_TYPE_MISSION:
            self._on_new_mission()

    def _on_new_mission(self) -> None:
        flagged = [it.seq for it in self.store.items if it.current]
        self._current_seq = flagged[0] if flagged else 0
        self._state = MissionState.NOT_STARTED if self.store.count else MissionState.NO_MISSION
        if self._in_mission_mode and self._executor is not None and not self._executor.finished:
            self._last_ref_t_s = None  # flying a mission: the next reference starts the new one
        self._executor = None
        self.ctx.send(self.mission_current_message())

    def _new_executor(self, start_seq: int) -> MissionExecutor:
        try:
            limits = Limits.from_params(self.ctx.params)
        except (KeyError, TypeError, ValueError):
            limits = Limits()
        self._executor = MissionExecutor(self.store.items, self.ctx.home, limits, start_seq, self.ctx.origin,
                                         command_handler=self._hand_over, terrain=self.ctx.terrain,
                                         returns_by_mode=True, flying_return=self._executor_as_return)
        self._executor_generation = self.store.generation
        return self._executor

    def _hand_over(self, item) -> None:
        """A DO item of the flying mission to the vehicle's command handler (PX4's navigator
        publishes a ``vehicle_command``); the mission goes on whatever the answer."""
        from mavreact.vehicle.link.commands import from_mission_item
        name = mission_commands.command_name(item.command)
        try:
            result, reason = self.ctx.run_command(from_mission_item(item))
        except Exception as exc:  # a payload handler's bug must not stop the mission
            self.ctx.statustext(f"mission item {item.seq} {name}: failed ({exc}); mission continues", SEV_WARNING)
            return
        ex = self._executor
        if ex is not None and ex.home != self.ctx.home:  # a DO_SET_HOME: the items after it read the new home
            ex.home = self.ctx.home
        if result is MavResult.UNSUPPORTED:
            self.ctx.statustext(f"mission item {item.seq} {name}: not implemented by this vehicle yet; "
                                "mission continues", SEV_INFO)
        elif result not in (MavResult.ACCEPTED, MavResult.IN_PROGRESS):
            self.ctx.statustext(f"mission item {item.seq} {name}: {reason or result.name}; mission continues",
                                SEV_WARNING)

    def _publish(self, events) -> None:
        for ev in events:
            if ev.event is Event.CURRENT:
                self._current_seq = ev.seq
                self._state = MissionState.ACTIVE
                self.ctx.send(self.mission_current_message())
            elif ev.event is Event.REACHED:
                self.ctx.send(mavlink.MAVLink_mission_item_reached_message(ev.seq))
            elif ev.event is Event.COMPLETE:
                self._current_seq = ev.seq
                self._state = MissionState.COMPLETE
                self._in_mission_mode = False
                self.ctx.send(self.mission_current_message())
                self.ctx.statustext("mission complete", SEV_INFO)
            elif ev.event is Event.RETURN:
                self._current_seq = ev.seq
                self._return_requested = True
                self._in_mission_mode = False
                if ev.seq == self.store.count - 1:
                    # the last item handed to Return mode: every item has been executed, and PX4's
                    # navigator ends the mission there (``setEndOfMissionItems``: finished, which
                    # ``get_mission_state`` reports as MISSION_STATE_COMPLETE; MAVSDK 3.x reads its
                    # mission as finished from that)
                    self._state = MissionState.COMPLETE
                    self.ctx.send(self.mission_current_message())
            elif ev.event is Event.ERROR:
                self._state = MissionState.PAUSED
                self.ctx.statustext(f"mission stopped at item {ev.seq}: {ev.text}", SEV_ERROR)
            elif ev.event is Event.WARNING:  # PX4's feasibility warnings at start ("Waypoint 3 below home"), a hold
                self.ctx.statustext(ev.text, SEV_WARNING)

    def _refresh_state(self) -> None:
        if not self.store.count:
            self._state = MissionState.NO_MISSION
        elif self._state is MissionState.ACTIVE and not self._mission_mode_now():
            self._state = MissionState.PAUSED
        elif self._state is MissionState.PAUSED and self._mission_mode_now():
            self._state = MissionState.ACTIVE

    def _mission_mode_now(self) -> bool:
        autopilot = self.ctx.autopilot
        if autopilot is not None:
            self._in_mission_mode = autopilot.mode is FlightMode.MISSION and bool(autopilot.armed)
        return self._in_mission_mode

    # ------------------------------------------------------------------ replies
    def _for_us(self, msg) -> bool:
        target = getattr(msg, "target_system", 0)
        return target in (0, self.ctx.sysid)

    def _ack(self, msg, link, result: MissionResult, mission_type: int = MISSION_TYPE_MISSION, reason: str = "") -> None:
        sysid, compid = _peer(msg)
        self.ctx.send(mavlink.MAVLink_mission_ack_message(sysid, compid, int(result), mission_type), link)
        if reason:
            self.ctx.statustext(reason, SEV_WARNING if result is not MissionResult.ACCEPTED else SEV_INFO)

    def _command_ack(self, cmd, link, result: int) -> None:
        sysid, compid = cmd.source
        self.ctx.send(mavlink.MAVLink_command_ack_message(cmd.command, result, 0, 0, sysid, compid), link)


def _peer(msg) -> tuple[int, int]:
    return (msg.get_srcSystem(), msg.get_srcComponent())


def _pos_vel(state):
    """Position and velocity (NED) of a ``VehicleState`` or of a ``px py pz qw.. vx vy vz ..`` row."""
    pos = getattr(state, "pos_ned_m", None)
    if pos is not None:
        return tuple(pos), tuple(state.vel_ned_m_s)
    return tuple(state[0:3]), tuple(state[7:10])

