"""``mavreact fly``'s input, checked before any process starts: ``FlyPlan`` from the arguments.

Everything a user can get wrong is refused here with one line naming it: the mission file
(every problem of it, as ``mavreact mission show`` lists them), ``--vehicles``, ``--speed``,
``--instance``, ``--out`` (it must not already hold a flight), and the ports of the vehicles
(taken ports mean another vehicle runs there: pick another ``--instance``), the bus options
(``--zenoh``, ``--zenoh-config``, ``--fleet``, ``--no-bus``: as ``mavreact up`` takes them) and
``--signing-key`` (the key is read here).
"""
from __future__ import annotations

import argparse
import math
import os
import socket
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from mavreact.contract import GCS_PEER_PORT, api_port, gcs_port, sim_port
from mavreact.errors import UserError

DEFAULT_MISSION = "demo.waypoints"
MAX_VEHICLES = 50
FLIGHT_FILES = ("flight.tlog", "truth.csv", "law.csv", "captures.csv", "summary.json")


@dataclass(frozen=True)
class FlyPlan:
    """A checked ``mavreact fly``: what to fly, how many, how fast, where to write."""

    mission_path: Path
    mission: object  # mavreact.mission.files.MissionFile
    vehicles: int
    speed: str  # "max" or a number > 0, as the simulator takes it
    dashboard: bool  # the rich live view (else plain lines)
    out_dir: Path
    instance: int
    spacing_m: float
    controller_extra: tuple[str, ...] = ()  # bus and signing options every controller gets
    router_endpoint: str | None = None  # where fly makes sure a router runs (None: no bus, or the user's)
    signing_key: bytes | None = None  # fly's own ground links sign with it
    signing_key_path: str | None = None
    vehicle_missions: tuple = ()  # --mission-per-vehicle: one MissionFile per vehicle, flown as written
    sensors: str = "realistic"  # the simulators' --sensors
    estimator: str = "ekf"  # the controllers' --estimator
    weather_argv: tuple[str, ...] = ()  # the simulators' --wind/--turbulence/--gust/--drag
    seed: int = 0  # the simulators' sensor-noise seed: vehicle k gets seed + k
    figures: bool = True  # the report's figures (else summary.json alone, the same numbers)
    gcs_peer_port: int = GCS_PEER_PORT  # where the controllers send GCS telemetry (--gcs-port)
    params: tuple = ()  # --param: (name, value, integer) set on every vehicle before the mission starts
    faults: tuple = ()  # --fault: ground.fault_spec.TimedFault, injected after the mission started
    realtime: bool = True  # paced vehicle pairs get SCHED_FIFO where allowed (``launcher.realtime``; --no-realtime)


def bus_plan(args) -> tuple[list[str], str | None]:
    """(the controllers' bus options, the endpoint fly must make sure a router serves) from
    ``--zenoh``/``--zenoh-config``/``--fleet``/``--no-bus``, exactly as ``mavreact up`` reads them:
    on the bus by default (``tcp/127.0.0.1:7447``), nothing with ``--no-bus``; with
    ``--zenoh-config`` alone the router is the user's (none started).

    Pure (no probe): :func:`plan_from_args` then refuses a remote endpoint nothing answers at.

    :raises UserError: contradicting options, a bad endpoint or fleet, a missing config file.
    """
    from mavreact.bus.keys import DEFAULT_ENDPOINT
    from mavreact.bus.launch import bus_arguments

    ns = argparse.Namespace(no_bus=getattr(args, "no_bus", False), zenoh=getattr(args, "zenoh", None),
                            zenoh_config=getattr(args, "zenoh_config", None),
                            fleet=getattr(args, "fleet", None) or _default_fleet(),
                            bus_profile=getattr(args, "bus_profile", "fleet"))
    bus = bus_arguments(ns)
    if not bus or (ns.zenoh_config and not ns.zenoh):
        return bus, None
    return bus, ns.zenoh or DEFAULT_ENDPOINT


def _default_fleet() -> str:
    from mavreact.bus.keys import DEFAULT_FLEET
    return DEFAULT_FLEET


def signing_plan(args) -> tuple[list[str], bytes | None, str | None]:
    """(the controllers' signing options, the key, its absolute path) from ``--signing-key``."""
    path = getattr(args, "signing_key", None)
    if not path:
        return [], None, None
    from mavreact.protocol.signing import load_key
    key = load_key(path)  # UserError naming the file
    full = os.path.abspath(path)
    return ["--signing-key", full], key, full


def mission_files_dir() -> Path | None:
    """The sample missions: the repository's ``mission_files/`` next to the package (an
    editable install or a checkout), else the ``mission_files`` package data of a wheel."""
    here = Path(__file__).resolve().parent.parent.parent / "mission_files"
    if here.is_dir():
        return here
    import importlib.util
    try:
        spec = importlib.util.find_spec("mission_files")  # a data-only namespace package
    except (ImportError, ValueError):
        return None
    for location in (spec.submodule_search_locations or []) if spec is not None else []:
        if Path(location).is_dir():
            return Path(location)
    return None


def default_mission() -> Path:
    d = mission_files_dir()
    if d is None or not (d / DEFAULT_MISSION).is_file():
        raise UserError(f"the demo mission {DEFAULT_MISSION} is not installed; name a mission file: "
                        "mavreact fly FILE.waypoints")
    return d / DEFAULT_MISSION


def resolve_mission(name: str | None) -> Path:
    """The mission file to fly: ``name`` as a path, else a sample of that name, else the demo."""
    if name is None:
        return default_mission()
    path = Path(name)
    if path.exists() or os.sep in name:
        return path
    d = mission_files_dir()
    if d is not None and (d / name).is_file():
        return d / name
    return path  # reading it gives the one-line "cannot read" error


def parse_speed(text: str) -> str:
    """``--speed`` of ``fly`` and ``up`` by the simulator's own rule (``sitl.pacing``), normalised."""
    from sitl.pacing import format_speed
    from sitl.pacing import parse_speed as sitl_speed
    try:
        return format_speed(sitl_speed(text))
    except ValueError as exc:
        raise UserError(str(exc)) from None


def check_spacing(spacing_m: float) -> None:
    """``--spacing`` of ``fly`` and ``up``: the east distance between spawn points, m."""
    if not (math.isfinite(spacing_m) and 0.5 <= spacing_m <= 1000):
        raise UserError(f"--spacing must be metres in [0.5, 1000], got {spacing_m}")


def default_out_dir(now: float | None = None) -> Path:
    return Path("flights") / time.strftime("%Y%m%d-%H%M%S", time.localtime(now))


def check_out_dir(out: Path) -> None:
    """``--out`` as a new flight's directory: one that holds no flight yet, created and writable."""
    from mavreact.out_dir import writable_dir
    held = [n for n in FLIGHT_FILES if (out / n).exists()] if out.is_dir() else []
    if held:
        raise UserError(f"--out {out}: already holds a flight ({held[0]}); choose another directory")
    writable_dir(out, "--out")


def taken_port(instance: int) -> str | None:
    """The first contract port of ``instance`` another process holds, as ``tcp 127.0.0.1:P``."""
    for kind, proto, port in ((socket.SOCK_STREAM, "tcp", sim_port(instance)), (socket.SOCK_DGRAM, "udp", gcs_port(instance)),
                              (socket.SOCK_DGRAM, "udp", api_port(instance))):
        s = socket.socket(socket.AF_INET, kind)
        try:
            if kind == socket.SOCK_STREAM:
                s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            s.bind(("127.0.0.1" if kind == socket.SOCK_STREAM else "0.0.0.0", port))
        except OSError:
            return f"{proto} {port}"
        finally:
            s.close()
    return None


def plan_from_args(args) -> FlyPlan:
    """Check the arguments (the mission file first: a broken file starts nothing)."""
    vehicle_missions = ()
    if getattr(args, "mission_per_vehicle", None):
        mission_path, vehicle_missions = per_vehicle_missions(args)
        mission = vehicle_missions[0]
        args.vehicles = len(vehicle_missions)
    else:
        mission_path = resolve_mission(args.mission)
        mission = read_flyable_mission(mission_path)
        from mavreact.mission.count_limits import check_capacity
        check_capacity(len(mission.items), str(mission_path))
    if not 1 <= args.vehicles <= MAX_VEHICLES:
        raise UserError(f"--vehicles must be in [1, {MAX_VEHICLES}], got {args.vehicles}")
    if args.instance < 0 or args.instance + args.vehicles > 10000:
        raise UserError(f"--instance {args.instance} with {args.vehicles} vehicle(s) is out of [0, 10000]")
    check_spacing(args.spacing)
    seed = getattr(args, "seed", 0)
    if not 0 <= seed < 2**31:
        raise UserError(f"--seed must be in [0, 2**31), got {seed}")
    from mavreact.dashboard.live import is_terminal
    on_terminal = is_terminal(sys.stdout) and is_terminal(sys.stdin)
    dashboard = not args.no_dashboard and on_terminal
    speed = parse_speed(args.speed if args.speed is not None else ("1" if dashboard else "max"))
    for i in range(args.instance, args.instance + args.vehicles):
        port = taken_port(i)
        if port is not None:
            raise UserError(f"instance {i}: {port} is already in use (a vehicle running there?); "
                            "choose another --instance")
    from sitl.cli import weather_argv, weather_from_args
    try:
        weather_from_args(args)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    bus, router_endpoint = bus_plan(args)
    if router_endpoint is not None:
        from mavreact.bus.launch import need_router
        need_router(router_endpoint)  # a remote endpoint with nothing there: refused before anything starts
    signing, key, key_path = signing_plan(args)
    from mavreact.controller_option import controller_argv
    from mavreact.mission.terrain import terrain_argv
    signing = signing + controller_argv(args) + terrain_argv(args)  # every controller flies the one asked for, on one terrain
    params = tuple(parse_param(t) for t in getattr(args, "param", None) or [])
    from mavreact.ground.fault_spec import parse_timed_fault
    faults = tuple(sorted((parse_timed_fault(t) for t in getattr(args, "fault", None) or []), key=lambda f: f.at_s))
    if faults and not any(name == "SYS_FAILURE_EN" for name, _, _ in params):
        params += (("SYS_FAILURE_EN", 1, True),)  # failure injection is off by default, as PX4
    out = Path(args.out) if args.out else default_out_dir()
    check_out_dir(out)
    return FlyPlan(mission_path, mission, args.vehicles, speed, dashboard, out, args.instance, args.spacing,
                   tuple(bus + signing), router_endpoint, key, key_path, tuple(vehicle_missions),
                   getattr(args, "sensors", "realistic"), getattr(args, "estimator", "ekf"), tuple(weather_argv(args)),
                   seed, not getattr(args, "no_figures", False), getattr(args, "gcs_port", GCS_PEER_PORT),
                   params, faults, not getattr(args, "no_realtime", False))


def parse_param(text: str) -> tuple[str, float, bool]:
    """``NAME=VALUE`` of ``fly --param``: (name, value, integer) checked against the vehicle's
    parameter table (``mavreact.vehicle.services.params.SPECS``); UserError naming the problem."""
    from mavreact.vehicle.services.params import SPECS_BY_NAME, checked_value

    name, eq, raw = str(text).partition("=")
    name = name.strip().upper()
    if not eq or not name:
        raise UserError(f"--param {text!r}: expected NAME=VALUE")
    spec = SPECS_BY_NAME.get(name)
    if spec is None:
        raise UserError(f"--param {text!r}: unknown parameter {name}")
    try:
        return name, checked_value(spec, raw.strip()), spec.integer
    except ValueError as exc:
        raise UserError(f"--param {text!r}: {exc}") from None


def read_flyable_mission(path: Path):
    """The mission file at ``path`` (``MissionFile``) if it can be flown: MissionFileError (every
    problem of the file) or UserError (unreadable, or no items)."""
    from mavreact.mission.files import read_mission_file
    mission = read_mission_file(path)
    if not mission.items:
        raise UserError(f"{path}: the mission has no items to fly")
    return mission


def per_vehicle_missions(args) -> tuple[Path, list]:
    """``--mission-per-vehicle DIR``: the mission files of DIR in name order, each checked."""
    if args.mission:
        raise UserError("give either a MISSION or --mission-per-vehicle DIR, not both")
    folder = Path(args.mission_per_vehicle)
    if not folder.is_dir():
        raise UserError(f"--mission-per-vehicle {folder}: not a directory")
    files = sorted(p for p in folder.iterdir() if p.suffix in (".waypoints", ".plan") and p.is_file())
    if not files:
        raise UserError(f"--mission-per-vehicle {folder}: no .waypoints or .plan files there")
    if args.vehicles not in (1, len(files)):
        raise UserError(f"--mission-per-vehicle {folder} holds {len(files)} mission(s) for --vehicles {args.vehicles}")
    missions = []
    for f in files:
        missions.append(read_flyable_mission(f))
    return folder, missions
