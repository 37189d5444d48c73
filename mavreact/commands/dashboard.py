"""``mavreact dashboard [--connect URL ... | --zenoh [ENDPOINT]] [--sysid N] [--tlog FILE] [--duration S] [--nice N]``."""
from __future__ import annotations

import os
import sys

from mavreact.contract import DEFAULT_GCS_URL, GCS_COMPID, GCS_PEER_PORT, GCS_SYSID

DEFAULT_URL = DEFAULT_GCS_URL


def register(sub) -> None:
    p = sub.add_parser("dashboard", help="live terminal view of one vehicle or a fleet",
                       description="Live telemetry: mode, attitude, rates against the paper's bounds, "
                                   "motors, mission progress, tracking error and link health. "
                                   "Press q to quit.")
    p.add_argument("--connect", action="append", metavar="URL",
                   help=f"MAVLink connection (repeat for several vehicles); default {DEFAULT_URL}; "
                        f"udpin:0.0.0.0:{GCS_PEER_PORT} listens to every vehicle")
    p.add_argument("--sysid", type=int, action="append", metavar="N", help="show only this vehicle (repeatable)")
    p.add_argument("--tlog", metavar="FILE", help="also write every frame received and sent to this .tlog")
    p.add_argument("--duration", type=float, metavar="S", help="quit after S seconds (default: run until q)")
    from mavreact.dashboard.priority import DEFAULT_NICE, MAX_NICE
    p.add_argument("--nice", type=int, default=DEFAULT_NICE, metavar="N",
                   help=f"run at niceness N (0-{MAX_NICE}, default {DEFAULT_NICE}), and on Linux lower the "
                        "session's autogroup as much (a terminal's only while running): the vehicles' "
                        "control loops come first; 0 keeps the priority as it is")
    from mavreact.bus.session import add_bus_arguments
    add_bus_arguments(p)  # --zenoh [ENDPOINT]: every vehicle of the fleet on the bus, found by liveliness
    p.set_defaults(func=run)


def open_connection(url: str):
    """A pymavlink connection speaking MAVLink 2 as a ground station; a bad URL is a UserError."""
    import os
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil

    from mavreact.errors import UserError
    kind = url.split(":", 1)[0]
    if kind not in ("udpout", "udpin", "udp", "tcp", "tcpin", "udpbcast"):
        raise UserError(f"--connect {url!r}: expected udpout:HOST:PORT, udpin:HOST:PORT or tcp:HOST:PORT")
    from mavreact.ground.connection import check_host_port
    check_host_port(url)
    try:
        return mavutil.mavlink_connection(url, source_system=GCS_SYSID, source_component=GCS_COMPID,
                                          autoreconnect=True, dialect="common")
    except (OSError, ValueError) as exc:
        raise UserError(f"--connect {url!r}: {exc}") from None


def run(args) -> int:
    from mavreact.errors import UserError

    if args.duration is not None and not args.duration > 0:
        raise UserError(f"--duration must be > 0 seconds, got {args.duration}")
    for s in args.sysid or ():
        if not 1 <= s <= 255:
            raise UserError(f"--sysid must be in 1..255, got {s}")
    from mavreact.dashboard.priority import MAX_NICE, yield_cpu
    if not 0 <= args.nice <= MAX_NICE:
        raise UserError(f"--nice must be in 0..{MAX_NICE}, got {args.nice}")
    from mavreact.bus.session import bus_requested
    bus = bus_requested(args)
    if bus and args.connect:
        raise UserError("--connect and --zenoh are two ways to reach the vehicles: give one")
    # before the bus's threads start (they inherit it); a shared session only for a terminal's user
    from mavreact.dashboard.live import is_terminal
    restore_priority = yield_cpu(args.nice, share_session=is_terminal(sys.stdout) and is_terminal(sys.stdin))
    try:
        return _run(args, bus)
    finally:
        restore_priority()


def _run(args, bus: bool) -> int:
    from mavreact.dashboard.live import LiveDashboard
    from mavreact.errors import UserError

    connections = [] if bus else [open_connection(url) for url in (args.connect or [DEFAULT_URL])]
    tlog = None
    if args.tlog:
        from mavreact.flightlog.tlog import TlogWriter
        from mavreact.out_dir import writable_dir
        writable_dir(os.path.dirname(args.tlog) or ".", "--tlog")
        try:
            tlog = TlogWriter(args.tlog)
        except OSError as exc:
            raise UserError(f"--tlog {args.tlog}: {exc.strerror}") from None
    try:
        if bus:
            from mavreact.bus.fleet_dashboard import run_bus_dashboard
            return run_bus_dashboard(args, tlog)
        return LiveDashboard(connections, sysids=args.sysid, tlog=tlog).run(args.duration)
    finally:
        for c in connections:
            c.close()
        if tlog is not None:
            tlog.close()
