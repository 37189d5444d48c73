"""``mavreact up``: simulators and controllers for a fleet on this machine, supervised.

A simulator or controller that exits is restarted (``launcher.MAX_RESTARTS`` in
``launcher.RESTART_WINDOW_S``); when one keeps dying ``up`` gives up: it stops every process
and exits 1 with a line naming it, rather than run on with half a vehicle. A restarted
simulator starts a new simulation, which the controller notices (``mavreact.vehicle.simlink.watch``).

Every controller is also on the zenoh bus (``--zenoh``, default ``tcp/127.0.0.1:7447``): when no
router answers there, ``up`` starts one (``mavreact router``) before the controllers and stops
it with them; a router already running is used and left alone. ``--no-bus`` keeps the fleet on
UDP only.
"""
from __future__ import annotations

import argparse

from mavreact.contract import (
    API_PEER_BASE,
    DEFAULT_ZENOH_ENDPOINT,
    GCS_PEER_PORT,
    LOCALHOST,
    SIM_HOST,
    api_peer_port,
    api_port,
    gcs_port,
    gcs_url,
    sim_port,
    vehicle_sysid,
)
from mavreact.errors import UserError


def register(sub) -> None:
    p = sub.add_parser("up", help="start a simulator and a controller per vehicle and supervise them")
    p.add_argument("--vehicles", type=int, default=1, help="number of vehicles (default 1)")
    p.add_argument("--speed", default="1", metavar="X|max", help="sim pacing: X times real time or max (default 1)")
    p.add_argument("--no-realtime", action="store_true",
                   help="leave the vehicle processes at the ordinary priority. By default, at --speed 1 or "
                        "slower, each simulator/controller pair gets SCHED_FIFO (when this user may: root or "
                        "CAP_SYS_NICE), as PX4 gives its tasks: a fleet then runs in real time whatever the "
                        "dashboard and the rest of the machine do")
    p.add_argument("--instance", type=int, default=0, help="instance of the first vehicle (default 0)")
    p.add_argument("--spacing", type=float, default=3.0, help="east spacing of the spawn points, m (default 3)")
    p.add_argument("--gcs-port", type=int, default=GCS_PEER_PORT,
                   help=f"UDP port the vehicles send GCS traffic to (default {GCS_PEER_PORT}, QGroundControl's)")
    p.add_argument("--airframe", metavar="FILE",
                   help="airframe TOML for every simulator (and its [battery] table for every controller)")
    p.add_argument("--no-bus", action="store_true",
                   help="keep the vehicles off the zenoh bus (UDP links only; no router started)")
    p.add_argument("--bus", action="store_true", help=argparse.SUPPRESS)  # the default; accepted from scripts that pass it
    p.add_argument("--log-dir", metavar="DIR", help="children's logs (default a new temporary directory)")
    p.add_argument("--storage", metavar="DIR",
                   help="persistent storage of the vehicles: DIR/vehicle-<instance> each (missions, home, parameters, "
                        "signing timestamps, current item; a restarted controller takes its flight back). "
                        "Default: LOG_DIR/storage")
    p.add_argument("--flight-logs", metavar="DIR",
                   help="the vehicles' on-board flight logs (ULog, one per arming; what 'mavreact log' and MAVSDK's "
                        "log_files download): DIR/vehicle-<sysid> (default: log/ in each vehicle's --storage "
                        "directory when --storage is given, else flight-logs/ in the --log-dir)")
    p.add_argument("--truth-dir", metavar="DIR",
                   help="the simulators' ground-truth CSV (100 Hz of sim time, as 'sitl --truth-csv'): "
                        "DIR/truth-<instance>.csv each (a restarted simulator starts its file again)")
    p.add_argument("--signing-key", metavar="FILE",
                   help="MAVLink 2 signing key for every controller (32 raw bytes, 64 hex digits or a passphrase "
                        "line): they sign what they send and refuse unsigned commands and writes")
    from mavreact.mission.terrain import add_terrain_argument
    add_terrain_argument(p, "SRTM .hgt tile (or a directory of them) for every controller: what GLOBAL_TERRAIN_ALT "
                            "mission items stand on and TERRAIN_REPORT reads (repeatable; default: flat ground at "
                            "each home's altitude)")
    from mavreact.estimation.options import add_arguments as add_estimation_arguments
    add_estimation_arguments(p, sensors="realistic", estimator="ekf")
    from sitl.cli import add_weather_arguments
    add_weather_arguments(p)  # every simulator flies in the same air
    from mavreact.controller_option import add_controller_argument
    add_controller_argument(p)
    from mavreact.bus.session import add_bus_arguments, add_bus_profile_argument
    add_bus_arguments(p)  # the router the controllers are clients of (started if none answers)
    add_bus_profile_argument(p)
    p.set_defaults(func=run)


def plan(args) -> list[tuple[str, list[str], bool, int]]:
    """(name, argv, restart, cpu) of every child, in start order. ``launcher.vehicle_groups``
    spreads the vehicles: one simulator/controller process pair per CPU at most, each serving
    a block of vehicles (``--and``) and pinned to its CPU (a lone vehicle at max speed is not)."""
    import sys

    from mavreact.bus.launch import bus_arguments
    from mavreact.launcher import gps_offset_argv, group_name, joined_argv, vehicle_groups

    if not 1 <= args.vehicles <= 200:
        raise UserError(f"--vehicles must be in [1, 200], got {args.vehicles}")
    if args.instance < 0 or args.instance + args.vehicles > 10000:
        raise UserError(f"--instance {args.instance} with {args.vehicles} vehicles is out of [0, 10000]")
    from mavreact.fly.options import parse_speed
    args.speed = parse_speed(args.speed)
    if not 0 < args.gcs_port < 65536:
        raise UserError(f"--gcs-port must be a UDP port, got {args.gcs_port}")
    from mavreact.fly.options import check_spacing
    check_spacing(args.spacing)
    import os
    if args.airframe:  # refused here, not by children restarted until the supervisor gives up
        from mavreact.vehicle.services.battery import airframe_defaults
        from mavreact.vehicle.services.params import SPECS_BY_NAME
        from sitl.airframe import load_airframe
        try:
            load_airframe(args.airframe)  # the simulator's reading of it
        except ValueError as exc:
            raise UserError(f"--airframe: {exc}") from None
        airframe_defaults(args.airframe, SPECS_BY_NAME)  # the controller's ([battery])
    from sitl.cli import weather_argv, weather_from_args
    try:
        weather_from_args(args)  # refused here, not by simulators restarted until the supervisor gives up
    except ValueError as exc:
        raise UserError(str(exc)) from None
    weather = weather_argv(args)
    from mavreact.out_dir import writable_dir
    for option, directory in (("--log-dir", args.log_dir), ("--storage", getattr(args, "storage", None)),
                              ("--truth-dir", getattr(args, "truth_dir", None)),
                              ("--flight-logs", getattr(args, "flight_logs", None))):
        if directory:
            writable_dir(directory, option)
    signing = []
    if getattr(args, "signing_key", None):
        from mavreact.protocol.signing import load_key
        load_key(args.signing_key)  # refused here, before any process starts
        signing = ["--signing-key", os.path.abspath(args.signing_key)]
    bus = bus_arguments(args)
    from mavreact.controller_option import controller_argv
    from mavreact.mission.terrain import terrain_argv
    bus = bus + controller_argv(args) + terrain_argv(args)
    py = [sys.executable, "-m", "mavreact"]
    children = []
    for cpu, block in vehicle_groups(args.vehicles, args.speed):
        sims, ctls = [], []
        for k in block:
            i = args.instance + k
            sitl = py + ["sitl", "--instance", str(i), "--speed", args.speed,
                         "--initial-position", f"0,{k * args.spacing:g},0"]
            if args.airframe:
                sitl += ["--airframe", args.airframe]
            sitl += ["--sensors", getattr(args, "sensors", "realistic"), "--seed", str(k), *gps_offset_argv(k)] + weather
            if getattr(args, "truth_dir", None):
                sitl += ["--truth-csv", os.path.join(os.path.abspath(args.truth_dir), f"truth-{i}.csv")]
            sims.append(sitl)
            onboard = []
            if getattr(args, "flight_logs", None):
                onboard = ["--log-dir", os.path.join(os.path.abspath(args.flight_logs), f"vehicle-{vehicle_sysid(i)}")]
            if getattr(args, "storage", None):
                onboard += ["--storage", os.path.join(os.path.abspath(args.storage), f"vehicle-{i}")]
            if args.airframe:
                onboard += ["--airframe", os.path.abspath(args.airframe)]
            ctls.append(py + ["controller", "--instance", str(i),
                              "--gcs", f"0.0.0.0:{gcs_port(i)},{LOCALHOST}:{args.gcs_port}",
                              "--estimator", getattr(args, "estimator", "ekf")] + bus + signing + onboard)
        instances = [args.instance + k for k in block]
        children.append((group_name("sitl", instances), joined_argv(sims), True, cpu))
        children.append((group_name("controller", instances), joined_argv(ctls), True, cpu))
    return children


def router_endpoint(args) -> str | None:
    """The endpoint ``up`` must start a router on, or ``None`` (no bus, a router answers
    there, or the endpoints come from ``--zenoh-config``: that router is the user's)."""
    from mavreact.bus.keys import DEFAULT_ENDPOINT
    from mavreact.bus.launch import need_router
    if getattr(args, "no_bus", False) or (args.zenoh_config and not args.zenoh):
        return None
    endpoint = args.zenoh or DEFAULT_ENDPOINT
    return endpoint if need_router(endpoint) else None


def connection_help(args) -> str:
    from mavreact.bus.launch import bus_arguments
    lines = []
    for k in range(args.vehicles):
        i = args.instance + k
        lines.append(f"  vehicle {i}: sysid {vehicle_sysid(i)}, spawn 0,{k * args.spacing:g},0 m NED; sim tcp "
                     f"{SIM_HOST}:{sim_port(i)}; GCS udp :{gcs_port(i)} -> {LOCALHOST}:{args.gcs_port}; offboard API udp "
                     f":{api_port(i)} -> {LOCALHOST}:{api_peer_port(i)}")
    i0 = args.instance
    lines += [
        "connect with:",
        f"  QGroundControl: connects by itself (it listens on UDP {args.gcs_port})" if args.gcs_port == GCS_PEER_PORT
        else f"  QGroundControl: add a UDP link listening on port {args.gcs_port}",
        f"  MAVProxy: mavproxy.py --master=udpin:0.0.0.0:{args.gcs_port}   "
        f"(or one vehicle: --master={gcs_url(i0)})",
        f"  MAVSDK: await System().connect(system_address=\"udpin://0.0.0.0:{api_peer_port(i0)}\")"
        f"   (vehicle i: port {API_PEER_BASE}+i)",
        f"  pymavlink / mavreact tools: {gcs_url(i0)}",
        "Ctrl-C stops everything.",
    ]
    bus = bus_arguments(args)
    if bus:
        where = " ".join(bus)
        lines.insert(-1, f"  zenoh bus: mavreact dashboard {where}   (the fleet); mavreact arm {where} --sysid "
                         f"{vehicle_sysid(i0)}; QGC/MAVProxy elsewhere: mavreact bridge {where} --udp URL "
                         "--sysid N")
    if getattr(args, "signing_key", None):
        lines.insert(-1, f"  signing is on: mavreact tools take --signing-key {args.signing_key}; MAVProxy: "
                         "'signing key PASSPHRASE' (a passphrase file) or a key file loaded in its signing module")
    return "\n".join(lines)


def run(args) -> int:
    import os
    import signal
    import sys
    import tempfile
    import time
    from pathlib import Path

    from mavreact.bus.launch import bus_arguments, router_argv, wait_ready
    from mavreact.launcher import Launcher, realtime_pacing

    children = plan(args)
    router_at = router_endpoint(args)
    log_dir = Path(args.log_dir) if args.log_dir else Path(tempfile.mkdtemp(prefix="mavreact-up-"))
    if not getattr(args, "flight_logs", None) or not getattr(args, "storage", None):
        user_storage = getattr(args, "storage", None)
        if not getattr(args, "flight_logs", None) and not user_storage:
            args.flight_logs = str(log_dir / "flight-logs")  # else beside the storage: <storage>/vehicle-<i>/log
        args.storage = user_storage or str(log_dir / "storage")
        children = plan(args)
    launcher = Launcher(log_dir)
    router = launcher.add("router", router_argv(router_at), True) if router_at else None
    paced = realtime_pacing(args.speed) and not args.no_realtime
    for name, argv, restart, cpu in children:
        launcher.add(name, argv, restart, cpu=cpu, realtime=paced and cpu is not None)
    stopping = []

    def on_signal(signum, _frame):
        stopping.append(signum)

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGHUP, on_signal)  # a closed terminal stops the fleet too
    onboard_logs = args.flight_logs or os.path.join(args.storage, "vehicle-<i>", "log")
    launcher.say(f"mavreact up: {args.vehicles} vehicle(s), speed {args.speed}, logs in {log_dir}, "
                 f"on-board flight logs in {onboard_logs}")
    try:
        if router is not None:  # the controllers connect to it as they start: it must listen first
            launcher.start(router)
            wait_ready(router.proc, router.log_path, router_at)
            launcher.say(f"zenoh router listening on {router_at} (stopped with the fleet)")
        elif bus_arguments(args):
            where = args.zenoh or ("the --zenoh-config endpoints" if args.zenoh_config else DEFAULT_ZENOH_ENDPOINT)
            launcher.say(f"zenoh bus: using the router already at {where} (left running at exit)")
        for child in launcher.children:
            if child.proc is None:
                launcher.start(child)
        launcher.say(connection_help(args))
        gave_up = []
        while not stopping and not gave_up:
            launcher.supervise_once(time.monotonic())
            gave_up = [c for c in launcher.children if c.given_up]
            if not gave_up:
                time.sleep(0.1)
    finally:
        launcher.say("stopping all processes")
        launcher.stop()
        launcher.say("all processes stopped")
    if gave_up:
        names = ", ".join(c.name for c in gave_up)
        print(f"mavreact up: error: gave up restarting {names} (see {gave_up[0].log_path}); "
              "stopped the rest rather than run without it", file=sys.stderr, flush=True)
        return 1
    return 0
