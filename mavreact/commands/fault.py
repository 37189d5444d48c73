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

from mavreact.ground.fault_spec import UNITS, failure_params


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


def _set_failure_enable(conn, timeout_s: float = 2.0) -> None:
    """PARAM_SET SYS_FAILURE_EN = 1 and wait for the PARAM_VALUE that confirms it."""
    from mavreact.ground.param_client import set_param

    set_param(conn, "SYS_FAILURE_EN", 1, integer=True, timeout_s=timeout_s)
