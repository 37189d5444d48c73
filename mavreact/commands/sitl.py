"""``mavreact sitl``: the vehicle simulator process (same options as ``python -m sitl``)."""
from __future__ import annotations

from sitl.contract import SIM_PORT_BASE


def register(sub) -> None:
    from sitl import cli as sitl_cli  # light: argparse only; the server is imported on run

    p = sub.add_parser("sitl", help=f"run the quadrotor simulator (PX4 simulator MAVLink API, TCP {SIM_PORT_BASE}+I)",
                       description="Quadrotor simulator speaking the PX4 simulator MAVLink API in lockstep.")
    sitl_cli.add_arguments(p)
    p.set_defaults(func=_run)


def _run(args) -> int:
    from sitl import cli as sitl_cli

    return sitl_cli.run(args)  # SitlError is a ValueError: the CLI prints it as one line, exit 2
