"""``mavreact fly [MISSION] [--vehicles N] [--speed X|max] [--no-dashboard] [--out DIR] [--instance I]
[--zenoh [E]] [--zenoh-config FILE] [--fleet NAME] [--no-bus] [--signing-key FILE]``."""
from __future__ import annotations

from mavreact.contract import API_PORT_BASE, DEFAULT_ZENOH_ENDPOINT, GCS_PEER_PORT, GCS_PORT_BASE, SIM_PORT_BASE
from mavreact.fly.progress import STALL_SIM_S, STALL_WALL_S


def register(sub) -> None:
    p = sub.add_parser(
        "fly", help="fly a mission file: start the simulator and controller, upload, arm, watch, log, report",
        description="One command from a mission file to a flown mission: starts a simulator and a controller "
                    "per vehicle, uploads the mission, starts it, arms, shows the live dashboard and ends when "
                    "the mission is complete (landed and disarmed, or the last item reached and held). "
                    f"It fails when the file is refused, the upload is rejected, arming is refused, a process "
                    f"dies, or there is no progress (no new item reached, no movement) for {STALL_SIM_S:g} s "
                    f"of sim time or {STALL_WALL_S:g} s of wall time. Writes flight.tlog, truth.csv, "
                    "mission.waypoints, the report's figures and summary.json into --out. Every controller is a "
                    f"client of the zenoh router at --zenoh (default {DEFAULT_ZENOH_ENDPOINT}; started when none "
                    "answers there and stopped at the end); fly itself talks to the vehicles over UDP.")
    p.add_argument("mission", nargs="?", metavar="MISSION",
                   help="mission file (.waypoints, .plan) or the name of a sample in mission_files/ "
                        "(default: demo.waypoints)")
    p.add_argument("--vehicles", type=int, default=1, metavar="N",
                   help="fly N vehicles, 3 m apart east, each the same mission from its spawn point (default 1)")
    p.add_argument("--mission-per-vehicle", metavar="DIR",
                   help="one mission file per vehicle: the .waypoints/.plan files of DIR in name order, each "
                        "flown as written by one vehicle (sets --vehicles to their number)")
    p.add_argument("--speed", default=None, metavar="X|max",
                   help="sim pacing: X times real time or max (default 1 with the dashboard, else max)")
    p.add_argument("--no-realtime", action="store_true",
                   help="leave the vehicle processes at the ordinary priority (by default, at --speed 1 or slower, "
                        "each simulator/controller pair gets SCHED_FIFO where this user may, as in `mavreact up`)")
    p.add_argument("--no-dashboard", action="store_true",
                   help="plain progress lines instead of the live view (also when stdout is not a terminal)")
    p.add_argument("--no-figures", action="store_true",
                   help="write the report's summary.json without its figures (the same numbers, seconds sooner)")
    p.add_argument("--out", metavar="DIR", help="flight directory (default ./flights/<YYYYmmdd-HHMMSS>/)")
    p.add_argument("--gcs-port", type=int, default=GCS_PEER_PORT, metavar="PORT",
                   help=f"UDP port the vehicles send GCS telemetry to (default {GCS_PEER_PORT}, QGroundControl's), "
                        "as 'mavreact up --gcs-port'")
    p.add_argument("--instance", type=int, default=0, metavar="I",
                   help=f"instance of the first vehicle: ports {SIM_PORT_BASE}+I, {GCS_PORT_BASE}+I, {API_PORT_BASE}+I, "
                        "sysid 1+I (default 0)")
    p.add_argument("--seed", type=int, default=0, metavar="N",
                   help="seed of the simulators' sensor noise (vehicle k: N + k; default 0), as a campaign varies it")
    p.add_argument("--spacing", type=float, default=3.0, metavar="M", help="east spacing of the vehicles, m (default 3)")
    p.add_argument("--no-bus", action="store_true",
                   help="keep the vehicles off the zenoh bus (UDP links only; no router started)")
    p.add_argument("--signing-key", metavar="FILE",
                   help="MAVLink 2 signing key for every controller and fly's own links (32 raw bytes, 64 hex "
                        "digits or a passphrase line)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="set the vehicle parameter NAME (mavreact/vehicle/services/params.py) on every vehicle over "
                        "MAVLink before the mission starts, checked against its range first (repeatable)")
    p.add_argument("--fault", action="append", default=[], metavar="AT_S:UNIT:TYPE",
                   help="inject a failure (MAV_CMD_INJECT_FAILURE, as 'mavreact fault inject') into every vehicle "
                        "AT_S seconds of its sim time after its mission started: AT_S:gps:off, AT_S:gyro:stuck, "
                        "AT_S:motor:N:off, AT_S:motor:N:thrust:PCT, AT_S:gps:ok (clears it); sets SYS_FAILURE_EN=1 "
                        "(repeatable)")
    from mavreact.mission.terrain import add_terrain_argument
    add_terrain_argument(p, "SRTM .hgt tile (or a directory of them) for every vehicle: what GLOBAL_TERRAIN_ALT "
                            "mission items stand on and TERRAIN_REPORT reads (repeatable; default: flat ground at "
                            "each home's altitude)")
    from mavreact.estimation.options import add_arguments as add_estimation_arguments
    add_estimation_arguments(p, sensors="realistic", estimator="ekf")
    from sitl.cli import add_weather_arguments
    add_weather_arguments(p)  # every simulator flies in the same air (seeded by each vehicle's --seed)
    from mavreact.controller_option import add_controller_argument
    add_controller_argument(p)
    from mavreact.bus.session import add_bus_arguments, add_bus_profile_argument
    add_bus_arguments(p)  # the router the controllers are clients of (started if none answers, stopped at the end)
    add_bus_profile_argument(p)
    p.set_defaults(func=run)


def run(args) -> int:
    import sys

    from mavreact.fly.options import plan_from_args
    from mavreact.fly.orchestrator import fly
    from mavreact.fly.summary import Outcome, summary_lines

    plan = plan_from_args(args)  # every bad input is refused here, before any process starts
    result = fly(plan)
    lines = summary_lines(result)
    if result.outcome is Outcome.COMPLETE:
        print("\n".join(lines), flush=True)
    else:
        print("\n".join(lines[1:]), flush=True)
        print(f"mavreact fly: {lines[0]}", file=sys.stderr, flush=True)
    return result.exit_code
