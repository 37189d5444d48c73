"""``mavreact rig``: the simulator's calibration fixture (``sitl.rig``): put the resting vehicle on
a side, turn it about a body axis, let it go; what a user's hands do during PX4's accelerometer
and magnetometer calibrations."""
from __future__ import annotations

import argparse

from mavreact.contract import SIM_HOST, SIM_PORT_BASE, sim_port


def register(sub) -> None:
    p = sub.add_parser("rig", help="hold or turn the simulated vehicle for sensor calibration",
                       description="Commands to the simulator's calibration fixture (the vehicle must be "
                                   "disarmed; the fixture lets go when the motors spin up). Sides are PX4's "
                                   "calibration sides: down (level), up, left, right, front (nose down), back.")
    _add_target_arguments(p, 0, None)
    rsub = p.add_subparsers(dest="rig_command", metavar="ACTION", required=True)
    hold = rsub.add_parser("hold", help="hold the vehicle still on SIDE, or at ROLL,PITCH,YAW degrees")
    hold.add_argument("where", metavar="SIDE|ROLL,PITCH,YAW")
    turn = rsub.add_parser("turn", help="turn the vehicle about a body axis (a magnetometer calibration's motion)")
    turn.add_argument("axis", choices=("x", "y", "z"), help="body axis (FRD)")
    turn.add_argument("rate", type=float, metavar="DEG_S", help="turn rate, degrees per second")
    actions = [hold, turn]
    for name, text in (("release", "let the vehicle go (it drops back on the ground)"),
                       ("status", "print what the fixture does")):
        actions.append(rsub.add_parser(name, help=text))
    for a in actions:  # --instance / --sim after the action too (mavreact rig hold left --instance 3)
        _add_target_arguments(a, argparse.SUPPRESS, argparse.SUPPRESS)
        a.set_defaults(func=run)


def _add_target_arguments(parser, instance_default, sim_default) -> None:
    parser.add_argument("--instance", type=int, default=instance_default,
                        help=f"the simulator's instance (UDP {SIM_HOST}:{SIM_PORT_BASE}+I)")
    parser.add_argument("--sim", metavar="HOST:PORT", default=sim_default,
                        help="the simulator's address instead of the instance's")


def command_text(args) -> str:
    from mavreact.errors import UserError
    from sitl.rig import SIDE_ATTITUDE_DEG, refusal
    if args.rig_command == "hold":
        if args.where in SIDE_ATTITUDE_DEG:
            r, p, y = SIDE_ATTITUDE_DEG[args.where]
        else:
            try:
                r, p, y = (float(v) for v in args.where.split(","))
            except ValueError:
                raise UserError(f"rig hold: {args.where!r} is neither a side ({', '.join(SIDE_ATTITUDE_DEG)}) "
                                "nor ROLL,PITCH,YAW degrees") from None
        why = refusal((r, p, y))
        if why:
            raise UserError(f"rig hold {args.where}: {why}")
        return f"hold {r:g} {p:g} {y:g}"
    if args.rig_command == "turn":
        rates = [0.0, 0.0, 0.0]
        rates["xyz".index(args.axis)] = args.rate
        why = refusal(rates)
        if why:
            raise UserError(f"rig turn {args.axis} {args.rate:g}: {why}")
        return "turn " + " ".join(f"{v:g}" for v in rates)
    return args.rig_command


def run(args) -> int:
    from mavreact.errors import OperationFailed, UserError
    from mavreact.vehicle.link.transport import parse_endpoint
    from sitl.rig import send
    if args.sim:
        try:
            host, port = parse_endpoint(args.sim, "--sim")
        except ValueError as exc:
            raise UserError(str(exc)) from None
    else:
        if not 0 <= args.instance <= 10000:
            raise UserError(f"--instance must be in [0, 10000], got {args.instance}")
        host, port = SIM_HOST, sim_port(args.instance)
    text = command_text(args)
    try:
        reply = send(host, port, text)
    except (OSError, TimeoutError) as exc:
        raise OperationFailed(f"no answer from the simulator's fixture at udp {host}:{port} ({exc}); is "
                              "'mavreact sitl' running with a controller connected?") from None
    if not reply.startswith("ok"):
        raise OperationFailed(f"the simulator's fixture at udp {host}:{port} refused {text!r}: "
                              f"{reply.removeprefix('error: ')}")
    print(reply)
    return 0
