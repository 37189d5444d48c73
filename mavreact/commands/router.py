"""``mavreact router [--listen ENDPOINT ...] [--connect ENDPOINT ...] [--config FILE]``."""
from __future__ import annotations

from mavreact.contract import DEFAULT_ZENOH_ENDPOINT, ZENOH_PORT


def register(sub) -> None:
    p = sub.add_parser("router", help="run a zenoh router (the fleet bus) in this process until Ctrl-C",
                       description="Run a zenoh router (mode router) in this Python process. Vehicles and ground "
                                   "tools are its clients; routers on other machines connect to each other. "
                                   "Multicast scouting is off unless --config turns it on.")
    p.add_argument("--listen", action="append", default=[], metavar="ENDPOINT",
                   help=f"endpoint to listen on, repeatable (default {DEFAULT_ZENOH_ENDPOINT})")
    p.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                   help=f"another router to connect to, repeatable (e.g. tcp/10.0.0.2:{ZENOH_PORT})")
    p.add_argument("--config", default=None, metavar="FILE",
                   help="zenoh JSON5 config: TLS, user/password, access control (see mavreact/bus/security.md)")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from mavreact.bus.router import run_router

    return run_router(listen=args.listen, connect=args.connect, config_file=args.config)
