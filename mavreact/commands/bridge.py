"""``mavreact bridge --zenoh ENDPOINT --udp URL [--sysid N]``: a bus vehicle as a UDP endpoint."""
from __future__ import annotations

from mavreact.contract import GCS_PEER_PORT


def register(sub) -> None:
    p = sub.add_parser("bridge", help="expose one vehicle of the zenoh bus as a plain MAVLink UDP endpoint",
                       description="Forward one vehicle's MAVLink frames between the zenoh bus and UDP, byte for "
                                   "byte (signing holds end to end), so QGroundControl or MAVProxy on a machine "
                                   f"without zenoh can fly it. Examples: --udp udpout:10.0.0.5:{GCS_PEER_PORT} (send to a "
                                   "QGC there), --udp udpin:0.0.0.0:14560 (MAVProxy --master=udpout:THIS:14560).")
    from mavreact.bus.session import add_bus_arguments

    add_bus_arguments(p)
    p.add_argument("--udp", required=True, metavar="URL",
                   help="udpout:HOST:PORT (send to a listening GCS) or udpin:HOST:PORT (listen; answer who sends)")
    p.add_argument("--sysid", type=int, default=None, metavar="N",
                   help="vehicle to expose (default: the only vehicle alive on the bus)")
    p.add_argument("--wait", type=float, default=10.0, metavar="SECONDS",
                   help="how long to wait for a vehicle to appear when --sysid is not given (default 10)")
    p.add_argument("--streams", choices=("normal", "fleet"), default="normal",
                   help="normal (default): ask the vehicle for a GCS link's stream rates on its bus link while the "
                        "bridge runs (SET_MESSAGE_INTERVAL), as a ground station on UDP expects them; fleet: forward "
                        "the bus link's fleet profile as it is (a few messages at a few Hz)")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from mavreact.bus.bridge import run_bridge
    from mavreact.bus.keys import check_fleet
    from mavreact.errors import UserError

    try:
        check_fleet(args.fleet)
    except ValueError as exc:
        raise UserError(f"--fleet: {exc}") from None
    return run_bridge(udp=args.udp, endpoint=args.zenoh, config_file=args.zenoh_config, fleet=args.fleet,
                      sysid=args.sysid, wait_s=args.wait, streams=args.streams)
