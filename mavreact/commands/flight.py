"""``mavreact arm|disarm|takeoff [ALT]|start|land|rtl|mode NAME``: one command, one COMMAND_ACK.

Exit status 0 only when the vehicle answers ACCEPTED; otherwise 1 with the result in words
(and what the vehicle said about it in STATUSTEXT).
"""
from __future__ import annotations


def register(sub) -> None:
    from mavreact.ground.connection import add_connect_arguments

    def add(name: str, help_text: str, action):
        p = sub.add_parser(name, help=help_text, description=help_text)
        add_connect_arguments(p)
        p.set_defaults(func=_runner(action))
        return p

    p = add("arm", "arm the motors (pre-arm checks apply unless --force)", _arm)
    p.add_argument("--force", action="store_true", help="arm even if pre-arm checks fail (param2 = 21196)")
    p = add("disarm", "disarm the motors (refused in flight unless --force)", _disarm)
    p.add_argument("--force", action="store_true", help="disarm even in flight: the vehicle falls")
    p = add("takeoff", "take off to ALT metres above home (default: the vehicle's MIS_TAKEOFF_ALT)", _takeoff)
    p.add_argument("alt", type=float, nargs="?", metavar="ALT")
    add("start", "start the uploaded mission (MAV_CMD_MISSION_START)", _start)
    add("land", "land where the vehicle is", _land)
    add("rtl", "return to home and land", _rtl)
    p = add("mode", "switch flight mode (PX4 names: hold, mission, takeoff, land, return, offboard, ...)", _mode)
    p.add_argument("name", metavar="NAME")


def _runner(action):
    def run(args) -> int:
        from mavreact.errors import OperationFailed
        from mavreact.ground.connection import connect_from_args

        prepare = getattr(action, "prepare", None)
        if prepare:
            prepare(args)  # bad arguments are refused before a link is opened
        conn = connect_from_args(args)
        try:
            outcome = action(conn, args)
        finally:
            conn.close()
        if not outcome.ok:
            raise OperationFailed(outcome.message())
        print(f"vehicle {conn.target_system}: {outcome.message()}")
        return 0
    return run


def _arm(conn, args):
    from mavreact.ground import command_client
    return command_client.arm(conn, args.force)


def _disarm(conn, args):
    from mavreact.ground import command_client
    return command_client.disarm(conn, args.force)


def _takeoff(conn, args):
    from mavreact.ground import command_client
    return command_client.takeoff(conn, args.alt)


def _check_takeoff(args) -> None:
    import math

    from mavreact.errors import UserError
    if args.alt is not None and not (math.isfinite(args.alt) and 0 < args.alt <= 10000):
        raise UserError(f"takeoff ALT must be metres above home in (0, 10000], got {args.alt}")


_takeoff.prepare = _check_takeoff  # type: ignore[attr-defined]


def _start(conn, args):
    from mavreact.ground import command_client
    return command_client.start_mission(conn)


def _land(conn, args):
    from mavreact.ground import command_client
    return command_client.land(conn)


def _rtl(conn, args):
    from mavreact.ground import command_client
    return command_client.return_to_launch(conn)


def _mode(conn, args):
    from mavreact.ground import command_client
    return command_client.set_mode(conn, args.name)


def _check_mode(args) -> None:
    from mavreact.ground import command_client
    command_client.parse_mode(args.name)


_mode.prepare = _check_mode  # type: ignore[attr-defined]
