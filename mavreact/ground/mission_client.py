"""The ground end of MAVLink's mission microservice (mavlink.io/en/services/mission.html).

Upload: ``MISSION_COUNT`` -> the vehicle requests each item (``MISSION_REQUEST_INT``, or the
old ``MISSION_REQUEST``) -> we answer ``MISSION_ITEM_INT`` (``MISSION_ITEM`` to the old
request) -> the vehicle ends with ``MISSION_ACK``. Download: ``MISSION_REQUEST_LIST`` ->
``MISSION_COUNT`` -> we request each item -> ``MISSION_ACK`` from us. Clear:
``MISSION_CLEAR_ALL`` -> ``MISSION_ACK``.

Timeouts as the spec gives them: 1500 ms for the answer to a COUNT / REQUEST_LIST /
CLEAR_ALL, 250 ms per item; each message is sent again up to 5 times, the count starting
over whenever the transfer makes progress. Results are :class:`MissionResult` (every
``MAV_MISSION_RESULT`` plus ``TIMEOUT``), each with a sentence a user understands, and the
vehicle's STATUSTEXT messages during the transfer are kept as the reason.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink

from mavreact.mission import items as mi
from mavreact.mission.items import MissionItem
from mavreact.mission.wire import item_from_message, item_to_message
from mavreact.protocol import enums as mavlink_enums

Progress = Callable[[int, int], None]  # (items done, items in all)


MissionResult = mavlink_enums.with_timeout("MissionResult", mavlink_enums.MissionResult, "ERROR", __name__)
"""``MAV_MISSION_RESULT`` values, plus ``TIMEOUT`` (the vehicle stopped answering)."""


WORDS = {
    MissionResult.ACCEPTED: "accepted",
    MissionResult.ERROR: "the vehicle reported an error",
    MissionResult.UNSUPPORTED_FRAME: "the vehicle does not support the coordinate frame of an item",
    MissionResult.UNSUPPORTED: "the vehicle does not support a command in the mission (or this mission type)",
    MissionResult.NO_SPACE: "the mission has more items than the vehicle can store",
    MissionResult.INVALID: "the vehicle found an item invalid",
    MissionResult.INVALID_PARAM1: "an item's param1 is invalid (hold time, turns, jump target, ...)",
    MissionResult.INVALID_PARAM2: "an item's param2 is invalid (acceptance radius, speed, repeat count, ...)",
    MissionResult.INVALID_PARAM3: "an item's param3 is invalid (loiter radius, ...)",
    MissionResult.INVALID_PARAM4: "an item's param4 is invalid (yaw, ...)",
    MissionResult.INVALID_PARAM5_X: "an item's latitude / x is invalid",
    MissionResult.INVALID_PARAM6_Y: "an item's longitude / y is invalid",
    MissionResult.INVALID_PARAM7: "an item's altitude / z is invalid",
    MissionResult.INVALID_SEQUENCE: "the items reached the vehicle out of sequence",
    MissionResult.DENIED: "the vehicle refused the request (unsigned while signing is required, or busy)",
    MissionResult.OPERATION_CANCELLED: "the transfer was cancelled",
    MissionResult.TIMEOUT: "the vehicle stopped answering (no progress despite retries)",
}


def describe(result: MissionResult) -> str:
    """``NAME: words`` for a result."""
    return f"{result.name}: {WORDS[result]}"


@dataclass(frozen=True)
class Timeouts:
    """Seconds to wait for an answer, and how often to send again before giving up."""

    answer_s: float = 1.5
    item_s: float = 0.25
    retries: int = 5
    stall_s: float = 5.0  # an upload gives up after this long without progress (resending all along)


@dataclass
class TransferOutcome:
    """What a transfer ended with: the result, the items (downloads), what the vehicle said."""

    result: MissionResult
    items: list[MissionItem] = field(default_factory=list)
    vehicle_says: list[str] = field(default_factory=list)
    elapsed_s: float = 0.0
    resent: int = 0

    @property
    def ok(self) -> bool:
        return self.result == MissionResult.ACCEPTED

    def message(self) -> str:
        text = describe(self.result)
        if self.vehicle_says:
            text += "; vehicle says: " + " | ".join(self.vehicle_says[-3:])
        return text


class _Session:
    """Receive loop of one transfer: filtered by sender, addressee and mission type."""

    def __init__(self, conn, mission_type: int, timeouts: Timeouts) -> None:
        self.conn = conn
        self.mission_type = mission_type
        self.timeouts = timeouts
        self.vehicle_says: list[str] = []
        self.start = time.monotonic()
        self.resent = 0

    def ours(self, msg) -> bool:
        if msg.get_srcSystem() != self.conn.target_system:
            return False
        target = getattr(msg, "target_system", 0)
        if target not in (0, self.conn.mav.srcSystem):
            return False
        return getattr(msg, "mission_type", self.mission_type) == self.mission_type

    def receive(self, types: list[str], deadline: float):
        """The next message of ``types`` meant for us before ``deadline`` (None on timeout)."""
        want = types + ["STATUSTEXT"]
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            msg = self.conn.recv_match(type=want, blocking=True, timeout=left)
            if msg is None:
                return None
            if msg.get_type() == "STATUSTEXT":
                if msg.get_srcSystem() == self.conn.target_system:
                    self.vehicle_says.append(msg.text)
                continue
            if self.ours(msg):
                return msg

    def outcome(self, result: MissionResult, items: list[MissionItem] | None = None) -> TransferOutcome:
        return TransferOutcome(result, items or [], self.vehicle_says, time.monotonic() - self.start, self.resent)


def _send_item(conn, item: MissionItem, seq: int, mission_type: int, as_int: bool) -> None:
    conn.mav.send(item_to_message(item, conn.target_system, conn.target_component, as_int, seq, mission_type))


def upload(conn, items: list[MissionItem], *, mission_type: int = mi.MISSION_TYPE_MISSION,
           progress: Progress | None = None, timeouts: Timeouts = Timeouts()) -> TransferOutcome:
    """Upload ``items`` (numbered 0..N-1) to the vehicle ``conn.target_system`` points at."""
    s = _Session(conn, mission_type, timeouts)
    n = len(items)
    ts, tc = conn.target_system, conn.target_component

    def send_count() -> None:
        conn.mav.mission_count_send(ts, tc, n, mission_type)

    resend: Callable[[], None] = send_count
    send_count()
    deadline = time.monotonic() + timeouts.answer_s
    progress_s = time.monotonic()  # when the last new item was asked for: retry while progress is made
    done = 0
    while True:
        msg = s.receive(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], deadline)
        if msg is None:
            if time.monotonic() - progress_s >= timeouts.stall_s:
                return s.outcome(MissionResult.TIMEOUT)
            s.resent += 1
            resend()
            deadline = time.monotonic() + (timeouts.answer_s if done == 0 else timeouts.item_s)
            continue
        if msg.get_type() == "MISSION_ACK":
            result = MissionResult.from_wire(msg.type)
            if result == MissionResult.ACCEPTED and done < n:
                continue  # not ours: an earlier transfer's ACK (another tool on this link, a late repeat)
            return s.outcome(result)
        seq = msg.seq
        if not 0 <= seq < n:
            continue  # a request for an item we never announced: ignore, the vehicle will time out
        as_int = msg.get_type() == "MISSION_REQUEST_INT"
        _send_item(conn, items[seq], seq, mission_type, as_int)
        def resend(k: int = seq, i: bool = as_int) -> None:
            _send_item(conn, items[k], k, mission_type, i)
        if seq + 1 > done:
            done = seq + 1
            progress_s = time.monotonic()
            if progress:
                progress(done, n)
        deadline = time.monotonic() + (timeouts.answer_s if seq == n - 1 else timeouts.item_s)


def download(conn, *, mission_type: int = mi.MISSION_TYPE_MISSION, progress: Progress | None = None,
             timeouts: Timeouts = Timeouts(), window: int = 1) -> TransferOutcome:
    """Download the vehicle's mission; ``outcome.items`` holds it when ``outcome.ok``.

    ``window`` > 1 keeps that many requests outstanding. The spec's (and PX4's) way is one at a
    time, and PX4 aborts a download on any request other than the next or a repeat, so use
    a window only with vehicles that answer requests in any order (mavreact's does).
    """
    s = _Session(conn, mission_type, timeouts)
    ts, tc = conn.target_system, conn.target_component
    count = None
    for attempt in range(timeouts.retries + 1):
        if attempt:
            s.resent += 1
        conn.mav.mission_request_list_send(ts, tc, mission_type)
        deadline = time.monotonic() + timeouts.answer_s
        while count is None:
            msg = s.receive(["MISSION_COUNT", "MISSION_ACK"], deadline)
            if msg is None:
                break
            if msg.get_type() == "MISSION_COUNT":
                count = msg.count
            elif msg.type != mavlink.MAV_MISSION_ACCEPTED:  # an ACCEPTED is an upload's (another tool's)
                return s.outcome(MissionResult.from_wire(msg.type))
        if count is not None:
            break
    if count is None:
        return s.outcome(MissionResult.TIMEOUT)
    if count == 0:
        conn.mav.mission_ack_send(ts, tc, mavlink.MAV_MISSION_ACCEPTED, mission_type)
        return s.outcome(MissionResult.ACCEPTED, [])
    got: dict[int, MissionItem] = {}
    low = high = 0  # items below ``low`` are in; requests were sent for all below ``high``
    tries = 0

    def request(seq: int) -> None:
        conn.mav.mission_request_int_send(ts, tc, seq, mission_type)

    def fill() -> int:
        nonlocal high
        while high < count and high - low < max(1, window):
            request(high)
            high += 1
        return high

    fill()
    deadline = time.monotonic() + timeouts.item_s
    while low < count:
        msg = s.receive(["MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_ACK"], deadline)
        if msg is None:
            if tries >= timeouts.retries:
                return s.outcome(MissionResult.TIMEOUT)
            tries += 1
            for seq in range(low, high):
                if seq not in got:
                    s.resent += 1
                    request(seq)
            deadline = time.monotonic() + timeouts.item_s
            continue
        if msg.get_type() == "MISSION_ACK":
            if msg.type == mavlink.MAV_MISSION_ACCEPTED:
                continue
            return s.outcome(MissionResult.from_wire(msg.type))
        if not 0 <= msg.seq < count or msg.seq in got:
            continue
        got[msg.seq] = item_from_message(msg)
        if msg.seq == low:
            while low in got:
                low += 1
            tries = 0
            if progress:
                progress(low, count)
            fill()
            deadline = time.monotonic() + timeouts.item_s
    conn.mav.mission_ack_send(ts, tc, mavlink.MAV_MISSION_ACCEPTED, mission_type)
    return s.outcome(MissionResult.ACCEPTED, [got[k] for k in range(count)])


def clear(conn, *, mission_type: int = mi.MISSION_TYPE_MISSION, timeouts: Timeouts = Timeouts()) -> TransferOutcome:
    """Clear the vehicle's mission (MISSION_CLEAR_ALL, answered by MISSION_ACK)."""
    s = _Session(conn, mission_type, timeouts)
    for attempt in range(timeouts.retries + 1):
        conn.mav.mission_clear_all_send(conn.target_system, conn.target_component, mission_type)
        msg = s.receive(["MISSION_ACK"], time.monotonic() + timeouts.answer_s)
        if msg is not None:
            return s.outcome(MissionResult.from_wire(msg.type))
        s.resent += attempt < timeouts.retries
    return s.outcome(MissionResult.TIMEOUT)
