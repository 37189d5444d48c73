"""``mavreact controller``: the companion autopilot of one simulated vehicle."""
from __future__ import annotations

import argparse
import math

from mavreact.contract import (
    API_PEER_BASE,
    API_PORT_BASE,
    GCS_PEER_PORT,
    GCS_PORT_BASE,
    LOCALHOST,
    SIM_HOST,
    SIM_PORT_BASE,
)
from mavreact.errors import OperationFailed, UserError


def register(sub) -> None:
    p = sub.add_parser("controller", help="run the companion autopilot of one vehicle (sim link + ground links)")
    p.add_argument("--instance", type=int, default=0,
                   help=f"vehicle instance i: sysid 1+i, ports {SIM_PORT_BASE}+i, {GCS_PORT_BASE}+i, {API_PORT_BASE}+i")
    p.add_argument("--sim", metavar="HOST:PORT", help=f"simulator address (default {SIM_HOST}:{SIM_PORT_BASE}+i)")
    p.add_argument("--gcs", metavar="LISTEN[,PEER]", action="append",
                   help="a GCS link: listen on HOST:PORT, send to PEER HOST:PORT (repeatable; "
                        f"default 0.0.0.0:{GCS_PORT_BASE}+i,{LOCALHOST}:{GCS_PEER_PORT})")
    p.add_argument("--api", metavar="LISTEN[,PEER]|none",
                   help=f"the offboard API link (default 0.0.0.0:{API_PORT_BASE}+i,{LOCALHOST}:{API_PEER_BASE}+i)")
    p.add_argument("--params", metavar="FILE", help="load parameters from FILE and save changes to it")
    p.add_argument("--storage", metavar="DIR",
                   help="the vehicle's persistent storage, as PX4's dataman: missions (all types), home, parameters "
                        "(unless --params), the signing timestamps and the current item, written atomically on every "
                        "change and read back at start; a restart in the air takes the flight back")
    from mavreact.controller_option import add_controller_argument
    add_controller_argument(p)
    p.add_argument("--home", metavar="LAT,LON,ALT", help="local NED origin (default PX4's Zurich home)")
    from mavreact.mission.terrain import add_terrain_argument
    add_terrain_argument(p)
    p.add_argument("--noise-psd", type=float, default=0.0, help="case 2 state noise PSD (0: none; paper: 5e-6)")
    p.add_argument("--noise-seed", type=int, default=0, help="seed of the state noise")
    p.add_argument("--noise-sample-time", type=float, default=0.004,
                   help="noise sample time, s (default 0.004: one sample per 250 Hz control step)")
    p.add_argument("--fly-setpoint", metavar="N,E,D",
                   help="arm at the first state and track this NED set-point (the paper's case 1), no yaw control")
    p.add_argument("--exit-after", type=float, metavar="SIM_S", help="stop after this much sim time")
    p.add_argument("--timing", metavar="FILE", help="write per-exchange wall timings as JSON at exit")
    p.add_argument("--law-csv", metavar="FILE",
                   help="log the law's reference, position and commanded thrust/torque at 50 Hz of sim time "
                        "(FILE.part while running; what the report's tracking error uses)")
    p.add_argument("--estimator", choices=("truth", "ekf"), default=None,
                   help="what the law flies on: 'truth' (the simulator's HIL_STATE_QUATERNION) or 'ekf' (the "
                        "error-state EKF on HIL_SENSOR and HIL_GPS); sets the parameter EKF2_EN for this run "
                        "(default: EKF2_EN, 0 = truth)")
    p.add_argument("--estimator-csv", metavar="FILE",
                   help="log the EKF's estimate, sigmas, innovations and test ratios at 50 Hz of sim time "
                        "(FILE.part while running; what the report draws against truth.csv)")
    p.add_argument("--captures-csv", metavar="FILE",
                   help="log every picture the simulated camera takes (time, index, geotag, attitude) "
                        "(FILE.part while running)")
    p.add_argument("--events-csv", metavar="FILE",
                   help="log every payload event (servo, relay, gripper, winch, parachute, camera, ROI) with its "
                        "time and place (FILE.part while running)")
    p.add_argument("--airframe", metavar="FILE",
                   help="the airframe TOML the simulator flies: its [battery] table gives the simulated pack "
                        "(BAT1_N_CELLS, BAT1_CAPACITY, BAT1_R_INTERNAL, ...; --params values still win)")
    p.add_argument("--log-dir", metavar="DIR",
                   help="the vehicle's on-board log directory (PX4's /fs/microsd/log): a ULog flight log per "
                        "arming (SDLOG_MODE), served over LOG_REQUEST_* and MAVLink FTP (default: none, no logs)")
    p.add_argument("--signing-key", metavar="FILE",
                   help="MAVLink 2 signing on the ground links: sign everything sent, accept commands, "
                        "mission/parameter writes and set-points only when signed with this key (FILE: 32 raw "
                        "bytes, 64 hex digits, or a passphrase line as MAVProxy's 'signing setup' hashes it)")
    from mavreact.bus.session import add_bus_arguments, add_bus_profile_argument
    add_bus_arguments(p)
    add_bus_profile_argument(p)
    p.add_argument("--sim-carrier", choices=("auto", "on", "off"), default=None,
                   help="with --and: the vehicles' sim link frames on one connection (the carrier rule, "
                        "docs/design.md): 'on' from the first controls, 'off' one connection per vehicle, 'auto' "
                        "(default) once the simulator shows it carries. Given once, before the first --and")
    p.add_argument("--and", dest="and_more", nargs=argparse.REMAINDER, default=[], metavar="OPTIONS",
                   help="run another vehicle's controller in this same process; its own options follow "
                        "(repeatable: '--instance 0 --and --instance 1'). The controllers of a fleet then share "
                        "one wake-up per exchange period")
    p.set_defaults(func=run, controller_parser=p)


def _floats(text: str, n: int, what: str) -> tuple:
    try:
        values = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise UserError(f"{what}: expected {n} comma-separated numbers, got {text!r}") from None
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise UserError(f"{what}: expected {n} comma-separated finite numbers, got {text!r}")
    return values


def _endpoint(text: str, what: str):
    from mavreact.vehicle.link.transport import parse_endpoint
    try:
        return parse_endpoint(text, what)
    except ValueError as exc:
        raise UserError(str(exc)) from None


def _link(name: str, text: str, what: str):
    from mavreact.vehicle.config import LinkConfig
    listen, _, peer = text.partition(",")
    return LinkConfig(name, _endpoint(listen, what), _endpoint(peer, what) if peer else None)


def _links(args) -> tuple:
    """``--gcs`` (repeatable) and ``--api`` as link configs (the contract's when not given)."""
    from mavreact.vehicle.config import default_links
    gcs_default, api_default = default_links(args.instance)
    gcs = tuple(_link(f"gcs{n}" if n else "gcs", g, "--gcs") for n, g in enumerate(args.gcs)) if args.gcs \
        else (gcs_default,)
    api = (api_default,) if args.api is None else () if args.api == "none" else (_link("api", args.api, "--api"),)
    return gcs + api


def vehicle_config(args):
    """The ``VehicleConfig`` the parsed arguments describe (a ``UserError`` naming the option)."""
    from mavreact.controller_option import controller_name
    from mavreact.vehicle.config import VehicleConfig
    from sitl.geodesy import DEFAULT_HOME, Home
    key = None
    if args.signing_key:
        from mavreact.protocol.signing import load_key
        key = load_key(args.signing_key)
    return VehicleConfig(
        instance=args.instance,
        sim=_endpoint(args.sim, "--sim") if args.sim else None,
        links=_links(args),
        params_file=args.params, storage_dir=args.storage, airframe=args.airframe,
        controller=controller_name(args), estimator=args.estimator,
        home=Home(*(_floats(args.home, 3, "--home") if args.home else DEFAULT_HOME)),
        terrain=tuple(args.terrain or ()),
        noise_psd=args.noise_psd, noise_seed=args.noise_seed, noise_sample_time_s=args.noise_sample_time,
        fly_setpoint=_floats(args.fly_setpoint, 3, "--fly-setpoint") if args.fly_setpoint else None,
        exit_after_s=args.exit_after, timing_file=args.timing, law_csv=args.law_csv,
        estimator_csv=args.estimator_csv, captures_csv=args.captures_csv, events_csv=args.events_csv,
        log_dir=args.log_dir, signing_key=key)


def build_vehicle(args):
    """The Vehicle the arguments describe (sockets bound, nothing running yet); the bus link
    (``--zenoh``) is made here, as the vehicle does not know the bus."""
    from mavreact.bus.session import bus_requested
    from mavreact.vehicle.build import build
    config = vehicle_config(args)
    bus = ()
    if bus_requested(args):
        from mavreact.bus.bus_link import BusLink
        from mavreact.vehicle.vehicle import sysid_for_instance
        bus = (BusLink.connect(sysid_for_instance(config.instance), endpoint=args.zenoh,
                               config_file=args.zenoh_config, fleet=args.fleet,
                               profile=getattr(args, "bus_profile", "fleet")),)
    return build(config, extra_links=bus)


def argument_sets(args) -> list:
    """The parsed options of each vehicle: those before the first ``--and``, then each group
    after one (parsed by the same parser)."""
    sets = [args]
    while sets[-1].and_more:
        sets.append(args.controller_parser.parse_args(sets[-1].and_more))
    instances = [a.instance for a in sets]
    if len(set(instances)) != len(instances):
        raise UserError(f"--and: each vehicle needs its own --instance, got {instances}")
    return sets


def run(args) -> int:
    import signal
    import sys

    from mavreact.vehicle.group import VehicleGroup

    sets = argument_sets(args)
    vehicles = []
    try:
        for a in sets:
            try:
                vehicles.append(build_vehicle(a))
            except UserError as exc:
                if len(sets) == 1:
                    raise
                raise UserError(f"vehicle {len(vehicles) + 1} (--instance {a.instance}): {exc}") from None
    except BaseException:
        for v in vehicles:
            v.close()
        raise
    if any(a.sim_carrier is not None for a in sets[1:]):
        raise UserError("--sim-carrier is the process's: give it once, before the first --and")
    group = VehicleGroup(vehicles, carrier=args.sim_carrier or "auto") if len(vehicles) > 1 else None
    runner = group if group is not None else vehicles[0]
    try:
        signal.signal(signal.SIGTERM, runner.stop)
        signal.signal(signal.SIGINT, runner.stop)
        for vehicle in vehicles:
            names = ", ".join(_describe(lk) for lk in vehicle.links)
            print(f"controller instance {vehicle.instance} sysid {vehicle.sysid}: sim tcp {vehicle.sim.addr[0]}:"
                  f"{vehicle.sim.addr[1]}; {names}" + ("; signing on" if vehicle.signing is not None else ""),
                  flush=True)
        runner.run()
    finally:
        for vehicle, a in zip(vehicles, sets):
            vehicle.close()  # idempotent; a link left open (a zenoh session) would hang the exit
            if a.timing:
                _write_timing(a.timing, vehicle)
    for vehicle in vehicles:
        print(f"controller instance {vehicle.instance} stopped", file=sys.stderr, flush=True)
    failed = [f"{option} {log.path}: {log.error} (the rows before it kept)"
              for vehicle in vehicles
              for option, log in (("--law-csv", vehicle.law_log), ("--estimator-csv", vehicle.estimator_log))
              if log is not None and log.error is not None]
    if failed:
        raise OperationFailed("; ".join(failed))
    return 0


def _describe(link) -> str:
    bind = getattr(link, "bind", None)
    return f"{link.name} udp {bind[0]}:{bind[1]}" if bind else link.name


def _write_timing(path: str, vehicle) -> None:
    import json
    arrivals, compute = vehicle.timing
    with open(path, "w") as f:
        state = vehicle.state
        json.dump({"arrival_s": arrivals, "compute_s": compute, "sim_time_s": state.t_s if state is not None else 0.0,
                   "final_pos_ned_m": list(state.pos_ned_m) if state is not None else None}, f)
