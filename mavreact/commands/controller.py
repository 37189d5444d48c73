"""``mavreact controller``: the companion autopilot of one simulated vehicle."""
from __future__ import annotations

import argparse
import math
import os

from mavreact.contract import (
    API_PEER_BASE,
    API_PORT_BASE,
    GCS_PEER_PORT,
    GCS_PORT_BASE,
    LOCALHOST,
    SIM_HOST,
    SIM_PORT_BASE,
    api_peer_port,
    api_port,
    gcs_port,
    sim_port,
)
from mavreact.errors import UserError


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
    from mavreact.bus.session import add_bus_arguments
    add_bus_arguments(p)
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


def _link_spec(text: str, what: str, default_peer):
    from mavreact.vehicle.link.transport import parse_endpoint
    listen, _, peer = text.partition(",")
    try:
        bind = parse_endpoint(listen, what)
        dest = parse_endpoint(peer, what) if peer else default_peer
    except ValueError as exc:
        raise UserError(str(exc)) from None
    return bind, dest


def _unwritable(path: str) -> str | None:
    """Why a file cannot be written at ``path`` (None: it can): a directory in its place, or a
    directory to write it in that is not a writable one."""
    import os
    from pathlib import Path
    if Path(path).is_dir():
        return "is a directory; give a file name"
    where = Path(path).resolve().parent
    return None if where.is_dir() and os.access(where, os.W_OK) else f"{where} is not a writable directory"


def build_vehicle(args):
    """The Vehicle the arguments describe (sockets bound, nothing running yet)."""
    from mavreact.estimation.state import make_noise
    from mavreact.vehicle.link.transport import UdpLink
    from mavreact.vehicle.services.params import ParamTable
    from mavreact.vehicle.vehicle import Vehicle, sysid_for_instance
    from sitl.geodesy import DEFAULT_HOME, Home

    i = args.instance
    if not 0 <= i <= 10000:
        raise UserError(f"--instance must be in [0, 10000], got {i}")
    sysid = sysid_for_instance(i)
    from mavreact.vehicle.link.transport import parse_endpoint
    try:
        sim = parse_endpoint(args.sim, "--sim") if args.sim else (SIM_HOST, sim_port(i))
    except ValueError as exc:
        raise UserError(str(exc)) from None
    home = Home(*(_floats(args.home, 3, "--home") if args.home else DEFAULT_HOME))
    if not (-90 <= home.lat_deg <= 90 and -180 <= home.lon_deg <= 180 and math.isfinite(home.alt_m)):
        raise UserError(f"--home {args.home!r} is not a valid latitude, longitude, altitude")
    fly = _floats(args.fly_setpoint, 3, "--fly-setpoint") if args.fly_setpoint else None
    if args.noise_psd < 0 or not math.isfinite(args.noise_psd):
        raise UserError(f"--noise-psd must be >= 0, got {args.noise_psd}")
    if args.noise_seed < 0:
        raise UserError(f"--noise-seed must be >= 0, got {args.noise_seed}")
    if args.exit_after is not None and not (math.isfinite(args.exit_after) and args.exit_after > 0):
        raise UserError(f"--exit-after must be a finite number of seconds > 0, got {args.exit_after}")
    key = None
    if getattr(args, "signing_key", None):
        from mavreact.protocol.signing import load_key
        key = load_key(args.signing_key)
    if args.params:
        why = _unwritable(args.params)
        if why:
            raise UserError(f"--params {args.params}: cannot save parameter changes there ({why})")
    storage = None
    if getattr(args, "storage", None):
        from mavreact.vehicle.services.dataman import VehicleStorage
        storage = VehicleStorage(args.storage)
    params_path = args.params or (storage.params_path if storage is not None else None)
    defaults = None
    if getattr(args, "airframe", None):
        from mavreact.vehicle.services.battery import airframe_defaults
        from mavreact.vehicle.services.params import SPECS
        defaults = airframe_defaults(args.airframe, {s.name: s for s in SPECS})
    params = ParamTable(path=params_path, sysid=sysid, defaults=defaults,
                        writer=storage.writer if storage is not None else None) if params_path else \
        ParamTable(sysid=sysid, defaults=defaults)
    estimator = getattr(args, "estimator", None)
    if estimator is not None:  # for this run only: not saved to --params
        params.values["EKF2_EN"] = 1.0 if estimator == "ekf" else 0.0
    estimator_csv = getattr(args, "estimator_csv", None)
    if estimator_csv:
        why = _unwritable(estimator_csv)
        if why:
            raise UserError(f"--estimator-csv {estimator_csv}: {why}")
    from mavreact.controller_option import controller_name
    chosen = controller_name(args)
    if chosen is not None:
        params.set("RCT_CTRL", chosen.code)  # as a parameter: QGC and MAVProxy see it, and can change it
    law_csv = getattr(args, "law_csv", None)
    for option, path in (("--law-csv", law_csv), ("--captures-csv", getattr(args, "captures_csv", None)),
                         ("--events-csv", getattr(args, "events_csv", None)), ("--timing", getattr(args, "timing", None))):
        why = _unwritable(path) if path else None
        if why:
            raise UserError(f"{option} {path}: {why}")
    log_dir = getattr(args, "log_dir", None)
    if log_dir is None and getattr(args, "storage", None):
        log_dir = os.path.join(args.storage, "log")  # beside the vehicle's persistent storage
    if log_dir is not None:
        try:
            os.makedirs(log_dir, exist_ok=True)
        except OSError as exc:
            raise UserError(f"--log-dir {log_dir}: cannot create it ({exc.strerror})") from None
        if not os.access(log_dir, os.W_OK):
            raise UserError(f"--log-dir {log_dir}: not a writable directory")
    specs = [_link_spec(g, "--gcs", None) for g in args.gcs] if args.gcs else [(("0.0.0.0", gcs_port(i)), (LOCALHOST, GCS_PEER_PORT))]
    if args.api is None:
        specs_api = [(("0.0.0.0", api_port(i)), (LOCALHOST, api_peer_port(i)))]
    elif args.api == "none":
        specs_api = []
    else:
        specs_api = [_link_spec(args.api, "--api", None)]
    links = []
    try:
        for n, (bind, peer) in enumerate(specs):
            links.append(UdpLink(f"gcs{n}" if n else "gcs", sysid, bind, peer))
        for bind, peer in specs_api:
            links.append(UdpLink("api", sysid, bind, peer))
    except OSError as exc:
        for lk in links:
            lk.close()
        raise UserError(str(exc.strerror or exc)) from None
    from mavreact.bus.session import bus_requested
    if bus_requested(args):
        from mavreact.bus.bus_link import BusLink
        try:
            links.append(BusLink.connect(sysid, endpoint=args.zenoh, config_file=args.zenoh_config, fleet=args.fleet))
        except BaseException:
            for lk in links:
                lk.close()
            raise
    from mavreact.mission.terrain import terrain_from_option
    terrain = terrain_from_option(getattr(args, "terrain", None))  # a bad tile is an error before any link opens
    noise = make_noise(args.noise_psd, args.noise_seed, args.noise_sample_time)
    vehicle = Vehicle(i, sim, links, params, home, noise=noise, fly_setpoint=fly, exit_after_s=args.exit_after,
                      record_timing=bool(args.timing))
    vehicle.terrain = terrain
    from mavreact.vehicle.services import onboard
    onboard.install(vehicle, log_dir)
    if key is not None:
        vehicle.enable_signing(key)
    if storage is not None:
        from mavreact.vehicle.services.persistence import Persistence
        vehicle.persistence = Persistence(vehicle, storage)
        for note in vehicle.persistence.restore():
            print(f"controller instance {i}: storage {storage.dir}: {note}", flush=True)
    if law_csv:
        from mavreact.vehicle.logger.law_log import LawLog
        try:
            vehicle.law_log = LawLog(law_csv)
        except OSError as exc:
            vehicle.close()
            raise UserError(f"--law-csv {law_csv}: cannot write {law_csv}.part ({exc.strerror})") from None
    if estimator_csv:
        if vehicle.estimator.kind != "ekf":
            vehicle.close()
            raise UserError("--estimator-csv: the vehicle flies on ground truth (use --estimator ekf)")
        from mavreact.estimation.log import EstimatorLog
        try:
            vehicle.estimator_log = EstimatorLog(estimator_csv)
        except OSError as exc:
            vehicle.close()
            raise UserError(f"--estimator-csv {estimator_csv}: cannot write {estimator_csv}.part "
                            f"({exc.strerror})") from None
    captures_csv, events_csv = getattr(args, "captures_csv", None), getattr(args, "events_csv", None)
    if captures_csv or events_csv:
        try:
            vehicle.payload.open_logs(captures_csv, events_csv)
        except OSError as exc:
            vehicle.close()
            raise UserError(f"--captures-csv/--events-csv: cannot write {exc.filename} ({exc.strerror})") from None
    return vehicle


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
    group = VehicleGroup(vehicles) if len(vehicles) > 1 else None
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
