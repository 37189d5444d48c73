"""``mavreact fault inject UNIT TYPE`` / ``fault inject motor N TYPE [PCT]``: MAV_CMD_INJECT_FAILURE.

As MAVSDK's ``failure.inject`` and PX4's ``failure`` shell command: UNIT is gyro, accel, mag,
baro or gps, TYPE is ok (clear), off or stuck (PX4's other types are accepted on the wire and
answered UNSUPPORTED by the vehicle). ``motor N`` (1..4, 0 all; PX4's FAILURE_UNIT_SYSTEM_MOTOR
with the motor as param3) takes ok, off, stuck (held at its present speed) or thrust PCT (the
motor gives PCT % of the thrust it is commanded: FAILURE_TYPE_WRONG with param4 = PCT, this
project's, as ArduPilot's SIM_ENGINE_MUL); the simulator applies it, the controller forwarding
it over the sim link. The vehicle denies it unless its parameter ``SYS_FAILURE_EN`` is 1
(``--enable`` sets it first, as a test script does with MAVSDK's ``param.set_param_int``). Exit
status 0 only when the vehicle answers ACCEPTED.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

UNITS = {"gyro": 0, "accel": 1, "mag": 2, "baro": 3, "gps": 4, "motor": 101}
TYPES = {"ok": 0, "off": 1, "stuck": 2, "garbage": 3, "wrong": 4, "slow": 5, "delayed": 6, "intermittent": 7}
MOTOR_TYPES = {"ok": 0, "off": 1, "stuck": 2, "thrust": 4}
N_MOTORS = 4


def register(sub) -> None:
    from mavreact.ground.connection import add_connect_arguments

    p = sub.add_parser("fault", help="inject a sensor failure into a vehicle (MAV_CMD_INJECT_FAILURE)",
                       description=__doc__.split("\n\n", 1)[1])
    verbs = p.add_subparsers(dest="verb", metavar="inject", required=True)
    q = verbs.add_parser("inject", help="inject UNIT TYPE (gps off, gyro stuck, ..., UNIT ok clears it) or "
                                        "motor N off|stuck|thrust PCT|ok")
    q.add_argument("unit", choices=list(UNITS), metavar="UNIT", help="gyro, accel, mag, baro, gps or motor")
    q.add_argument("what", nargs="+", metavar="TYPE",
                   help="a sensor's TYPE: ok (clear), off or stuck; a motor's N TYPE: N 1..4 (0 all), then ok, off, "
                        "stuck or thrust PCT (0 < PCT < 100)")
    q.add_argument("--sensor-instance", type=int, default=0, metavar="N",
                   help="the sensor's instance (param3; 0 = all, the default)")
    q.add_argument("--enable", action="store_true",
                   help="first set the vehicle's SYS_FAILURE_EN to 1 (failure injection is off by default, as PX4)")
    add_connect_arguments(q)
    q.set_defaults(func=run)


def run(args) -> int:
    from pymavlink.dialects.v20 import common as mavlink

    from mavreact.errors import OperationFailed
    from mavreact.ground import command_client
    from mavreact.ground.connection import connect_from_args

    params, said = failure_params(args)
    conn = connect_from_args(args)
    try:
        if args.enable:
            _set_failure_enable(conn)
        outcome = command_client.send_command(conn, mavlink.MAV_CMD_INJECT_FAILURE, params)
    finally:
        conn.close()
    if not outcome.ok:
        raise OperationFailed(outcome.message())
    print(f"vehicle {conn.target_system}: {said}: {outcome.message()}")
    return 0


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


def _set_failure_enable(conn, timeout_s: float = 2.0) -> None:
    """PARAM_SET SYS_FAILURE_EN = 1 and wait for the PARAM_VALUE that confirms it."""
    from mavreact.ground.param_client import set_param

    set_param(conn, "SYS_FAILURE_EN", 1, integer=True, timeout_s=timeout_s)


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
