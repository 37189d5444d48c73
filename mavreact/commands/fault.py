"""``mavreact fault inject UNIT TYPE [--instance N]``: MAV_CMD_INJECT_FAILURE from the ground.

As MAVSDK's ``failure.inject`` and PX4's ``failure`` shell command: UNIT is gyro, accel, mag,
baro or gps, TYPE is ok (clear), off or stuck (PX4's other types are accepted on the wire and
answered UNSUPPORTED by the vehicle). The vehicle denies it unless its parameter
``SYS_FAILURE_EN`` is 1 (``--enable`` sets it first, as a test script does with MAVSDK's
``param.set_param_int``). Exit status 0 only when the vehicle answers ACCEPTED.
"""
from __future__ import annotations

UNITS = {"gyro": 0, "accel": 1, "mag": 2, "baro": 3, "gps": 4}
TYPES = {"ok": 0, "off": 1, "stuck": 2, "garbage": 3, "wrong": 4, "slow": 5, "delayed": 6, "intermittent": 7}


def register(sub) -> None:
    from mavreact.ground.connection import add_connect_arguments

    p = sub.add_parser("fault", help="inject a sensor failure into a vehicle (MAV_CMD_INJECT_FAILURE)",
                       description=__doc__.split("\n\n", 1)[1])
    verbs = p.add_subparsers(dest="verb", metavar="inject", required=True)
    q = verbs.add_parser("inject", help="inject UNIT TYPE (gps off, gyro stuck, ..., UNIT ok clears it)")
    q.add_argument("unit", choices=list(UNITS), metavar="UNIT", help="gyro, accel, mag, baro or gps")
    q.add_argument("type", choices=list(TYPES), metavar="TYPE", help="ok (clear), off or stuck")
    q.add_argument("--sensor-instance", type=int, default=0, metavar="N",
                   help="the sensor's instance (param3; 0 = all, the default)")
    q.add_argument("--enable", action="store_true",
                   help="first set the vehicle's SYS_FAILURE_EN to 1 (failure injection is off by default, as PX4)")
    add_connect_arguments(q)
    q.set_defaults(func=run)


def run(args) -> int:
    from pymavlink.dialects.v20 import common as mavlink

    from mavreact.errors import OperationFailed, UserError
    from mavreact.ground import command_client
    from mavreact.ground.connection import connect_from_args

    if not 0 <= args.sensor_instance <= 255:
        raise UserError(f"--sensor-instance must be in [0, 255], got {args.sensor_instance}")
    conn = connect_from_args(args)
    try:
        if args.enable:
            _set_failure_enable(conn)
        outcome = command_client.send_command(conn, mavlink.MAV_CMD_INJECT_FAILURE,
                                        (UNITS[args.unit], TYPES[args.type], args.sensor_instance))
    finally:
        conn.close()
    if not outcome.ok:
        raise OperationFailed(outcome.message())
    print(f"vehicle {conn.target_system}: {args.unit} {args.type}: {outcome.message()}")
    return 0


def _set_failure_enable(conn, timeout_s: float = 2.0) -> None:
    """PARAM_SET SYS_FAILURE_EN = 1 and wait for the PARAM_VALUE that confirms it."""
    import time

    from pymavlink.dialects.v20 import common as mavlink

    from mavreact.errors import OperationFailed
    from mavreact.protocol.param_wire import decode_wire_value, encode_wire_value

    int32 = mavlink.MAV_PARAM_TYPE_INT32
    for _ in range(3):
        conn.mav.param_set_send(conn.target_system, conn.target_component, b"SYS_FAILURE_EN",
                                encode_wire_value(1, int32), int32)
        deadline = time.monotonic() + timeout_s / 2
        while time.monotonic() < deadline:
            msg = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.1)
            if msg is not None and str(msg.param_id).split("\x00")[0] == "SYS_FAILURE_EN":
                if round(decode_wire_value(msg.param_value, msg.param_type)) == 1:
                    return
    raise OperationFailed("SYS_FAILURE_EN: the vehicle did not confirm the value 1")

