"""MAV_CMD_INJECT_FAILURE as the ground tools write it: the units and types by name (MAVLink's
FAILURE_UNIT / FAILURE_TYPE), ``fault inject``'s words into the command's params, and ``fly
--fault AT_S:UNIT:TYPE`` (a fault at a sim time after the mission start). One place for the
encoding: ``fault inject``, ``fly`` and ``campaign`` read it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

UNITS = {"gyro": 0, "accel": 1, "mag": 2, "baro": 3, "gps": 4, "motor": 101}
TYPES = {"ok": 0, "off": 1, "stuck": 2, "garbage": 3, "wrong": 4, "slow": 5, "delayed": 6, "intermittent": 7}
MOTOR_TYPES = {"ok": 0, "off": 1, "stuck": 2, "thrust": 4}
N_MOTORS = 4


def failure_params(args) -> tuple[tuple, str]:
    """(the command's params, what it asks in words) of ``fault inject``; UserError names the problem."""
    from mavreact.errors import UserError

    what = list(args.what)
    if args.unit != "motor":
        if len(what) != 1 or what[0] not in TYPES:
            raise UserError(f"fault inject {args.unit}: expected one TYPE of {', '.join(TYPES)}, got {' '.join(what)!r}")
        if not 0 <= args.sensor_instance <= 255:
            raise UserError(f"--sensor-instance must be in [0, 255], got {args.sensor_instance}")
        return (UNITS[args.unit], TYPES[what[0]], args.sensor_instance), f"{args.unit} {what[0]}"
    usage = "fault inject motor N ok|off|stuck|thrust PCT"
    if len(what) < 2 or what[1] not in MOTOR_TYPES:
        raise UserError(f"{usage}: got 'motor {' '.join(what)}'")
    try:
        n = int(what[0])
    except ValueError:
        n = -1
    if not 0 <= n <= N_MOTORS:
        raise UserError(f"{usage}: N must be a motor 1..{N_MOTORS} (0 all), got {what[0]!r}")
    kind = what[1]
    if kind == "thrust":
        try:
            pct = float(what[2]) if len(what) == 3 else math.nan
        except ValueError:
            pct = math.nan
        if not (math.isfinite(pct) and 0.0 < pct < 100.0):
            raise UserError(f"{usage}: thrust takes one PCT in (0, 100), got {' '.join(what[2:])!r}")
        return (UNITS["motor"], MOTOR_TYPES[kind], n, pct), f"motor {n} at {pct:g} % thrust"
    if len(what) != 2:
        raise UserError(f"{usage}: {kind} takes nothing after it, got {' '.join(what[2:])!r}")
    return (UNITS["motor"], MOTOR_TYPES[kind], n), f"motor {n} {kind}"


@dataclass(frozen=True)
class TimedFault:
    """One ``fly --fault AT_S:UNIT:TYPE[:...]``: MAV_CMD_INJECT_FAILURE's params, sent ``at_s``
    seconds of the vehicle's sim time after its mission started."""

    at_s: float
    params: tuple
    said: str  # what it asks, in words ("gps off", "motor 1 at 60 % thrust")
    text: str  # as given


FAULT_FORM = "AT_S:UNIT:TYPE (gps:off, gyro:stuck, ...) or AT_S:motor:N:TYPE[:PCT]"


def parse_timed_fault(text: str) -> TimedFault:
    """``AT_S:UNIT:TYPE`` or ``AT_S:motor:N:ok|off|stuck|thrust:PCT`` (the words of ``fault inject``
    joined by colons, after the time); UserError naming the problem."""
    from types import SimpleNamespace

    from mavreact.errors import UserError

    parts = str(text).strip().split(":")
    try:
        at_s = float(parts[0])
    except ValueError:
        at_s = math.nan
    if len(parts) < 3 or not (math.isfinite(at_s) and 0.0 <= at_s <= 86400.0):
        raise UserError(f"--fault {text!r}: expected {FAULT_FORM}, AT_S in [0, 86400] s after the mission start")
    if parts[1] not in UNITS:
        raise UserError(f"--fault {text!r}: unknown unit {parts[1]!r}; choose one of {', '.join(UNITS)}")
    try:
        params, said = failure_params(SimpleNamespace(unit=parts[1], what=parts[2:], sensor_instance=0))
    except UserError as exc:
        raise UserError(f"--fault {text!r}: {str(exc).replace('fault inject ', '')}") from None
    return TimedFault(at_s, params, said, str(text))
