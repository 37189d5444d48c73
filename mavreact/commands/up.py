"""``mavreact up``: simulators and controllers for a fleet on this machine, supervised."""
from __future__ import annotations

from mavreact.errors import UserError

GCS_PEER_PORT = 14550
API_PEER_BASE = 14540


def register(sub) -> None:
    p = sub.add_parser("up", help="start a simulator and a controller per vehicle and supervise them")
    p.add_argument("--vehicles", type=int, default=1, help="number of vehicles (default 1)")
    p.add_argument("--speed", default="1", metavar="X|max", help="sim pacing: X times real time or max (default 1)")
    p.add_argument("--instance", type=int, default=0, help="instance of the first vehicle (default 0)")
    p.add_argument("--spacing", type=float, default=3.0, help="east spacing of the spawn points, m (default 3)")
    p.add_argument("--gcs-port", type=int, default=GCS_PEER_PORT,
                   help=f"UDP port the vehicles send GCS traffic to (default {GCS_PEER_PORT}, QGroundControl's)")
    p.add_argument("--airframe", metavar="FILE", help="airframe TOML for every simulator")
    p.add_argument("--bus", action="store_true", help="start a zenoh router and put every vehicle on the bus")
    p.add_argument("--log-dir", metavar="DIR", help="children's logs (default a new temporary directory)")
    p.set_defaults(func=run)


def plan(args) -> list[tuple[str, list[str], bool]]:
    """(name, argv, restart) of every child, in start order."""
    import sys

    if not 1 <= args.vehicles <= 200:
        raise UserError(f"--vehicles must be in [1, 200], got {args.vehicles}")
    if args.instance < 0 or args.instance + args.vehicles > 10000:
        raise UserError(f"--instance {args.instance} with {args.vehicles} vehicles is out of [0, 10000]")
    if args.speed != "max":
        try:
            if not float(args.speed) > 0:
                raise ValueError
        except ValueError:
            raise UserError(f"--speed must be a number > 0 or 'max', got {args.speed!r}") from None
    if not 0 < args.gcs_port < 65536:
        raise UserError(f"--gcs-port must be a UDP port, got {args.gcs_port}")
    py = [sys.executable, "-m", "mavreact"]
    children = []
    if args.bus:
        children.append(("router", py + ["router"], True))
    for k in range(args.vehicles):
        i = args.instance + k
        sitl = py + ["sitl", "--instance", str(i), "--speed", args.speed,
                     "--initial-position", f"0,{k * args.spacing:g},0"]
        if args.airframe:
            sitl += ["--airframe", args.airframe]
        ctl = py + ["controller", "--instance", str(i), "--gcs", f"0.0.0.0:{18570 + i},127.0.0.1:{args.gcs_port}"]
        if args.bus:
            ctl += ["--zenoh"]
        children.append((f"sitl {i}", sitl, False))
        children.append((f"controller {i}", ctl, True))
    return children


def connection_help(args) -> str:
    from mavreact.vehicle.vehicle import sysid_for_instance
    lines = []
    for k in range(args.vehicles):
        i = args.instance + k
        lines.append(f"  vehicle {i}: sysid {sysid_for_instance(i)}, spawn 0,{k * args.spacing:g},0 m NED; sim tcp "
                     f"127.0.0.1:{4560 + i}; GCS udp :{18570 + i} -> 127.0.0.1:{args.gcs_port}; offboard API udp "
                     f":{14580 + i} -> 127.0.0.1:{API_PEER_BASE + i}")
    i0 = args.instance
    lines += [
        "connect with:",
        f"  QGroundControl: connects by itself (it listens on UDP {args.gcs_port})" if args.gcs_port == GCS_PEER_PORT
        else f"  QGroundControl: add a UDP link listening on port {args.gcs_port}",
        f"  MAVProxy: mavproxy.py --master=udpin:0.0.0.0:{args.gcs_port}   "
        f"(or one vehicle: --master=udpout:127.0.0.1:{18570 + i0})",
        f"  MAVSDK: await System().connect(system_address=\"udpin://0.0.0.0:{API_PEER_BASE + i0}\")"
        f"   (vehicle i: port {API_PEER_BASE}+i)",
        f"  pymavlink / mavreact tools: udpout:127.0.0.1:{18570 + i0}",
        "Ctrl-C stops everything.",
    ]
    return "\n".join(lines)


def run(args) -> int:
    import signal
    import tempfile
    import time
    from pathlib import Path

    from mavreact.vehicle.launcher import Launcher

    children = plan(args)
    log_dir = Path(args.log_dir) if args.log_dir else Path(tempfile.mkdtemp(prefix="mavreact-up-"))
    launcher = Launcher(log_dir)
    for name, argv, restart in children:
        launcher.add(name, argv, restart)
    stopping = []

    def on_signal(signum, _frame):
        stopping.append(signum)

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    launcher.say(f"mavreact up: {args.vehicles} vehicle(s), speed {args.speed}, logs in {log_dir}")
    try:
        launcher.start_all()
        launcher.say(connection_help(args))
        while not stopping:
            launcher.supervise_once(time.monotonic())
            time.sleep(0.1)
    finally:
        launcher.say("stopping all processes")
        launcher.stop()
        launcher.say("all processes stopped")
    return 0
