"""Flight commands: ``COMMAND_LONG`` with retries, ``COMMAND_ACK`` read into words.

Each command is sent, and sent again with ``confirmation`` counting up (as the command
protocol asks) when no ``COMMAND_ACK`` for it arrives within ``timeout_s``, up to
``retries`` times; ``IN_PROGRESS`` extends the wait. PX4 conventions: takeoff altitude is
AMSL (we add the vehicle's home altitude to the height the user gives), modes are set with
``DO_SET_MODE`` (base mode CUSTOM, PX4 main and sub mode as ``mavreact.protocol.modes``
encodes them).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink

from mavreact.errors import UserError
from mavreact.protocol.enums import MavResult, with_timeout
from mavreact.protocol.modes import MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, AutoSubMode, FlightMode, MainMode
from mavreact.protocol.statustext import reassemble
from sitl.geodesy import Home
from sitl.units import e7_to_deg, mm_to_m

NAN = math.nan
FORCE_MAGIC = 21196  # param2 of ARM_DISARM: arm/disarm whatever the checks say
REASON_WAIT_S = 0.3  # how long a refused command waits for the STATUSTEXT saying why


CommandResult = with_timeout("CommandResult", MavResult, "FAILED", __name__)
"""``MAV_RESULT`` values, plus ``TIMEOUT`` (no COMMAND_ACK after the retries)."""


WORDS = {
    CommandResult.ACCEPTED: "accepted",
    CommandResult.TEMPORARILY_REJECTED: "refused for now (the vehicle is not ready: try again shortly)",
    CommandResult.DENIED: "refused (not allowed in the vehicle's present state or with these values)",
    CommandResult.UNSUPPORTED: "the vehicle does not know this command",
    CommandResult.FAILED: "accepted but it failed",
    CommandResult.IN_PROGRESS: "still in progress",
    CommandResult.CANCELLED: "cancelled",
    CommandResult.COMMAND_LONG_ONLY: "the vehicle takes this command only as COMMAND_LONG",
    CommandResult.COMMAND_INT_ONLY: "the vehicle takes this command only as COMMAND_INT",
    CommandResult.UNSUPPORTED_MAV_FRAME: "the vehicle does not support the command's frame",
    CommandResult.TIMEOUT: "no answer from the vehicle (no COMMAND_ACK after 5 retries)",
}


@dataclass
class CommandOutcome:
    command: int
    result: CommandResult
    vehicle_says: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.result == CommandResult.ACCEPTED

    def message(self) -> str:
        name = mavlink.enums["MAV_CMD"][self.command].name.removeprefix("MAV_CMD_") \
            if self.command in mavlink.enums["MAV_CMD"] else str(self.command)
        text = f"{name}: {self.result.name}: {WORDS[self.result]}"
        if self.vehicle_says:
            text += "; vehicle says: " + " | ".join(self.vehicle_says[-3:])
        return text


def send_command(conn, command: int, params: tuple = (0, 0, 0, 0, 0, 0, 0), *, retries: int = 5,
                 timeout_s: float = 1.0, in_progress_timeout_s: float = 30.0,
                 reason_wait_s: float = REASON_WAIT_S) -> CommandOutcome:
    """Send ``command`` with up to 7 params to ``conn.target_system`` and read its ACK (and, after
    a refusal, the STATUSTEXT saying why, for up to ``reason_wait_s``)."""
    p = (tuple(params) + (0.0,) * 7)[:7]
    says: list[str] = []
    parts: dict[int, dict[int, str]] = {}  # long STATUSTEXTs being reassembled
    confirmation = 0
    ts, tc = conn.target_system, conn.target_component
    conn.mav.command_long_send(ts, tc, command, confirmation, *p)
    deadline = time.monotonic() + timeout_s
    while True:
        left = deadline - time.monotonic()
        msg = conn.recv_match(type=["COMMAND_ACK", "STATUSTEXT"], blocking=True, timeout=max(left, 0.0)) \
            if left > 0 else None
        if msg is None:
            if confirmation >= retries:
                return CommandOutcome(command, CommandResult.TIMEOUT, says)
            confirmation += 1
            conn.mav.command_long_send(ts, tc, command, confirmation, *p)
            deadline = time.monotonic() + timeout_s
            continue
        if msg.get_srcSystem() != ts:
            continue
        if msg.get_type() == "STATUSTEXT":
            text = reassemble(parts, msg)
            if text is not None:
                says.append(text)
            continue
        if msg.command != command or getattr(msg, "target_system", 0) not in (0, conn.mav.srcSystem):
            continue
        result = CommandResult.from_wire(msg.result)
        if result == CommandResult.IN_PROGRESS:
            deadline = time.monotonic() + in_progress_timeout_s
            continue
        if result != CommandResult.ACCEPTED:
            says += _reason_after_ack(conn, ts, parts, reason_wait_s)
        return CommandOutcome(command, result, says)


def _reason_after_ack(conn, sysid: int, parts: dict, wait_s: float = REASON_WAIT_S) -> list[str]:
    """The STATUSTEXT a vehicle sends right after refusing a command (PX4 and this vehicle say
    why after the COMMAND_ACK): the first whole one within ``wait_s``, or none."""
    end = time.monotonic() + wait_s
    while (left := end - time.monotonic()) > 0:
        msg = conn.recv_match(type="STATUSTEXT", blocking=True, timeout=left)
        if msg is not None and msg.get_srcSystem() == sysid and (text := reassemble(parts, msg)) is not None:
            return [text]
    return []


def arm(conn, force: bool = False) -> CommandOutcome:
    return send_command(conn, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (1, FORCE_MAGIC if force else 0))


def disarm(conn, force: bool = False) -> CommandOutcome:
    return send_command(conn, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (0, FORCE_MAGIC if force else 0))


def request_home(conn, timeout_s: float = 1.5, retries: int = 2) -> Home | None:
    """The vehicle's home (HOME_POSITION), asked for with MAV_CMD_REQUEST_MESSAGE; None if none."""
    for _ in range(retries + 1):
        conn.mav.command_long_send(conn.target_system, conn.target_component, mavlink.MAV_CMD_REQUEST_MESSAGE, 0,
                                   mavlink.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0)
        deadline = time.monotonic() + timeout_s
        while (left := deadline - time.monotonic()) > 0:
            msg = conn.recv_match(type="HOME_POSITION", blocking=True, timeout=left)
            if msg is not None and msg.get_srcSystem() == conn.target_system:
                return Home(e7_to_deg(msg.latitude), e7_to_deg(msg.longitude), mm_to_m(msg.altitude))
    return None


def takeoff(conn, height_m: float | None = None) -> CommandOutcome:
    """Take off to ``height_m`` above home (None: the vehicle's MIS_TAKEOFF_ALT)."""
    if height_m is None:
        return send_command(conn, mavlink.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, NAN, NAN, NAN, NAN))
    if not (math.isfinite(height_m) and 0 < height_m <= 10000):
        raise UserError(f"takeoff height must be a number of metres in (0, 10000], got {height_m!r}")
    home = request_home(conn)
    if home is None:
        return CommandOutcome(mavlink.MAV_CMD_NAV_TAKEOFF, CommandResult.TEMPORARILY_REJECTED,
                              ["no HOME_POSITION from the vehicle yet, so no altitude to climb to"])
    return send_command(conn, mavlink.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, NAN, NAN, NAN, home.alt_m + height_m))


def start_mission(conn, first: int = 0, last: int = 0) -> CommandOutcome:
    return send_command(conn, mavlink.MAV_CMD_MISSION_START, (first, last))


def land(conn) -> CommandOutcome:
    return send_command(conn, mavlink.MAV_CMD_NAV_LAND, (0, 0, 0, NAN, NAN, NAN, NAN))


def return_to_launch(conn) -> CommandOutcome:
    return send_command(conn, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH)


# Mode names a user may type -> PX4 (main, sub). The vehicle's own modes first, with the
# names PX4 users know them by; then PX4's other main modes, for real PX4 vehicles.
MODE_NAMES: dict[str, tuple[int, int]] = {
    "hold": FlightMode.HOLD.value, "loiter": FlightMode.HOLD.value,
    "takeoff": FlightMode.TAKEOFF.value, "land": FlightMode.LAND.value,
    "return": FlightMode.RETURN.value, "rtl": FlightMode.RETURN.value,
    "mission": FlightMode.MISSION.value, "auto": FlightMode.MISSION.value,
    "offboard": FlightMode.OFFBOARD.value, "orbit": FlightMode.ORBIT.value,
    "follow": FlightMode.FOLLOW.value, "followme": FlightMode.FOLLOW.value,
    "manual": (MainMode.MANUAL, 0), "altctl": (MainMode.ALTCTL, 0), "altitude": (MainMode.ALTCTL, 0),
    "posctl": (MainMode.POSCTL, 0), "position": (MainMode.POSCTL, 0), "acro": (MainMode.ACRO, 0),
    "stabilized": (MainMode.STABILIZED, 0), "precland": (MainMode.AUTO, AutoSubMode.PRECLAND),
}


def parse_mode(name: str) -> tuple[int, int]:
    """PX4 (main mode, sub mode) of a mode name (case-insensitive); UserError if unknown."""
    key = name.strip().lower()
    if key not in MODE_NAMES:
        raise UserError(f"unknown mode {name!r}; modes are: {', '.join(MODE_NAMES)}")
    main, sub = MODE_NAMES[key]
    return int(main), int(sub)


def set_mode(conn, name: str) -> CommandOutcome:
    main, sub = parse_mode(name)
    return send_command(conn, mavlink.MAV_CMD_DO_SET_MODE, (MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub))


def set_mission_current(conn, seq: int) -> CommandOutcome:
    """Make item ``seq`` current: MAV_CMD_DO_SET_MISSION_CURRENT; if the vehicle does not know
    it, the older MISSION_SET_CURRENT message, confirmed by a MISSION_CURRENT with that seq."""
    outcome = send_command(conn, mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, (seq, 0))
    if outcome.result != CommandResult.UNSUPPORTED:
        return outcome
    for _ in range(6):
        conn.mav.mission_set_current_send(conn.target_system, conn.target_component, seq)
        deadline = time.monotonic() + 1.5
        while (left := deadline - time.monotonic()) > 0:
            msg = conn.recv_match(type="MISSION_CURRENT", blocking=True, timeout=left)
            if msg is not None and msg.get_srcSystem() == conn.target_system and msg.seq == seq:
                return CommandOutcome(mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, CommandResult.ACCEPTED)
    return CommandOutcome(mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, CommandResult.TIMEOUT)
