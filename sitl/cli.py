"""``python -m sitl`` / ``mavreact sitl``: the simulator process's command line.

``add_arguments(parser)`` declares the options (``mavreact sitl`` reuses it),
``config_from_args(args)`` validates them into a ``SitlConfig`` and ``run(args)`` serves.
Bad input is one line on stderr naming the option, exit status 2. Heavy modules are
imported inside the functions so that building the parser stays cheap.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from .compiled import JIT_CHOICES
from .contract import SIM_HOST, SIM_PORT_BASE


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--instance", type=int, default=0, metavar="I",
                   help=f"vehicle instance: listens on TCP {SIM_HOST}:{SIM_PORT_BASE}+I, MAVLink sysid 1+I (default 0)")
    p.add_argument("--airframe", metavar="FILE", default=None,
                   help="airframe TOML file (default: the paper's quadrotor, sitl/airframes/paper_quad.toml)")
    p.add_argument("--rate", type=float, default=250.0, metavar="HZ", help="exchange (lockstep) rate (default 250)")
    p.add_argument("--physics-rate", type=float, default=1000.0, metavar="HZ",
                   help="RK4 physics rate, a whole multiple of --rate (default 1000)")
    p.add_argument("--speed", default="1", metavar="X|max",
                   help="pacing: X times the wall clock, or 'max' for as fast as the controller answers (default 1)")
    p.add_argument("--home", default=None, metavar="LAT,LON,ALT",
                   help="home (deg, deg, m AMSL) of the local NED frame (default PX4's 47.397742,8.545594,488)")
    p.add_argument("--initial-attitude", default="1,0,0,0", metavar="W,X,Y,Z",
                   help="initial attitude quaternion body->NED, normalised (default level, north)")
    p.add_argument("--initial-position", default="0,0,0", metavar="N,E,D",
                   help="initial position NED (m) relative to home, D <= 0 (default 0,0,0: on the ground)")
    p.add_argument("--seed", type=int, default=0, metavar="N", help="seed of the sensor noise (default 0)")
    p.add_argument("--truth-csv", default=None, metavar="FILE",
                   help="write 100 Hz ground truth CSV to FILE (FILE.part while running)")
    p.add_argument("--sensor-noise", action="store_true",
                   help="add seeded white noise to HIL_SENSOR and HIL_GPS (never to HIL_STATE_QUATERNION)")
    p.add_argument("--sensors", choices=("ideal", "realistic"), default="ideal",
                   help="sensor readings: 'ideal' (exact) or 'realistic' (the airframe's [sensors] error models: IMU "
                        "noise, bias random walk and turn-on bias, magnetometer noise and hard iron, baro noise "
                        "and drift, GPS Gauss-Markov wander; seeded by --seed) (default ideal)")
    p.add_argument("--gps-offset-ms", type=float, default=0.0, metavar="MS",
                   help="the GPS receiver's fixes come MS after each whole GPS period of sim time (taken modulo "
                        "the period; default 0). The launchers give each vehicle of a fleet its own offset, so "
                        "that the vehicles' GPS fixes, and the estimators' fusion of them, do not all fall in "
                        "one exchange")
    p.add_argument("--payload-kg", type=float, default=0.0, metavar="KG",
                   help="a load held by the gripper (output 9), part of the vehicle's mass until a DO_GRIPPER "
                        "release drops it (default 0: none)")
    p.add_argument("--odometry", action="store_true",
                   help="also send the ground truth as ODOMETRY (float32 local NED position and velocity) every "
                        "exchange, before HIL_STATE_QUATERNION, whose integer fields quantise them to ~1 cm and 1 cm/s")
    p.add_argument("--block-min", type=int, default=20, metavar="N",
                   help="with --and: the vehicles whose steps fall due in one wake-up run their physics as one "
                        "numpy step when at least N of them have the same form (bit-identical to one by one; the "
                        "first vehicle's value is the process's) (default 20)")
    p.add_argument("--jit", default="auto", choices=JIT_CHOICES,
                   help="the still-air physics compiled by numba, bit-identical to the Python code and about 10x "
                        "faster: 'auto' in a process of several vehicles (--and), where numba's 0.5 s import pays; "
                        "'on'; 'off'. The first vehicle's value is the process's (default auto)")
    add_weather_arguments(p)
    p.add_argument("--and", dest="and_more", nargs=argparse.REMAINDER, default=[], metavar="OPTIONS",
                   help="simulate another vehicle in this same process; its own options follow (repeatable: "
                        "'--instance 0 --and --instance 1 --initial-position 0,3,0'). One process serves a fleet "
                        "with one wake-up per exchange period, as Gazebo serves several PX4 instances")
    p.set_defaults(sitl_parser=p)


TURBULENCE_CHOICES = ("none", "light", "moderate", "severe")


def add_weather_arguments(p: argparse.ArgumentParser) -> None:
    """The air's options (``sitl.air``); ``mavreact up``, ``fly``, ``compare`` and ``reproduce``
    declare them too and pass them on (``weather_argv``)."""
    p.add_argument("--wind", default=None, metavar="N,E,D",
                   help="steady wind, NED m/s: the velocity of the air (0,5,0 blows toward the east) (default none)")
    p.add_argument("--turbulence", default="none", metavar="LEVEL",
                   help="Dryden turbulence after MIL-F-8785C: none, light, moderate or severe (W20 = 15, 30, 45 kt; "
                        "seeded by --seed) (default none)")
    p.add_argument("--gust", action="append", default=[], metavar="N,E,D,START,DURATION",
                   help="a 1-cosine discrete gust peaking at N,E,D m/s, starting at START s of sim time and lasting "
                        "DURATION s (repeatable)")
    p.add_argument("--hold-at", type=float, default=None, metavar="T",
                   help="hold before the first state at or after sim time T s until told to go on over UDP "
                        "(the sim-time gate, 'gate run T' / 'gate go' to the simulator's own port number; sitl.gate)")
    p.add_argument("--drag", default="auto", metavar="auto|on|off",
                   help="the drag of the air-relative velocity (the airframe's [aero] table): 'auto' acts when the "
                        "air moves, so still air flies the drag-free plant of the paper (default auto)")


def weather_from_args(args: argparse.Namespace):
    """The ``Weather`` the air options ask for; ``ValueError`` names the option."""
    from .air import Gust, Weather

    wind = (0.0, 0.0, 0.0)
    if getattr(args, "wind", None) is not None:
        wind = _floats(args.wind, 3, "--wind")
        if math.sqrt(sum(v * v for v in wind)) > 50.0:
            raise ValueError(f"--wind: at most 50 m/s, got {args.wind!r}")
    level = getattr(args, "turbulence", "none")
    if level not in TURBULENCE_CHOICES:
        raise ValueError(f"--turbulence: expected one of {', '.join(TURBULENCE_CHOICES)}, got {level!r}")
    gusts = []
    for text in getattr(args, "gust", None) or []:
        n, e, d, start, duration = _floats(text, 5, "--gust")
        try:
            gusts.append(Gust((n, e, d), start, duration))
        except ValueError as exc:
            raise ValueError(f"--gust: {exc}") from None
    drag = getattr(args, "drag", "auto")
    if drag not in ("auto", "on", "off"):
        raise ValueError(f"--drag: expected auto, on or off, got {drag!r}")
    return Weather(wind_ned_m_s=wind, turbulence=level, gusts=tuple(gusts),
                   drag=None if drag == "auto" else drag == "on")


def weather_argv(args: argparse.Namespace) -> list:
    """The air options as given, for a child ``sitl`` command line."""
    out = []
    if getattr(args, "wind", None) is not None:
        out += ["--wind", args.wind]
    if getattr(args, "turbulence", "none") != "none":
        out += ["--turbulence", args.turbulence]
    for g in getattr(args, "gust", None) or []:
        out += ["--gust", g]
    if getattr(args, "drag", "auto") != "auto":
        out += ["--drag", args.drag]
    return out


def _floats(text: str, count: int, option: str) -> tuple:
    parts = text.split(",")
    try:
        values = tuple(float(v) for v in parts)
    except ValueError:
        values = ()
    if len(values) != count or not all(math.isfinite(v) for v in values):
        names = {"--home": "LAT,LON,ALT", "--initial-attitude": "W,X,Y,Z", "--initial-position": "N,E,D",
                 "--wind": "N,E,D", "--gust": "N,E,D,START,DURATION"}
        raise ValueError(f"{option}: expected {count} comma-separated finite numbers {names.get(option, '')}, "
                         f"got {text!r}")
    return values


def _hold_at(value: float | None) -> float | None:
    if value is not None and not (math.isfinite(value) and value >= 0.0):
        raise ValueError(f"--hold-at: a sim time in seconds >= 0 expected, got {value:g}")
    return value


def config_from_args(args: argparse.Namespace):
    """Validate parsed arguments into a ``SitlConfig``; ``SitlError`` names the bad option."""
    from .airframe import AirframeError, load_airframe
    from .exchange import SitlConfig
    from .geodesy import DEFAULT_HOME, Home
    from .pacing import parse_speed
    from .server import SitlError

    try:
        try:
            airframe = load_airframe(args.airframe)
        except AirframeError as exc:
            raise ValueError(f"--airframe: {exc}") from None
        home = Home(*(_floats(args.home, 3, "--home") if args.home else DEFAULT_HOME))
        truth = Path(args.truth_csv) if args.truth_csv else None
        if truth is not None and not truth.parent.is_dir():
            raise ValueError(f"--truth-csv: directory {str(truth.parent)!r} does not exist")
        if truth is not None and truth.is_dir():
            raise ValueError(f"--truth-csv: {str(truth)!r} is a directory; give a file name")
        return SitlConfig(
            instance=args.instance,
            airframe=airframe,
            rate_hz=args.rate,
            physics_rate_hz=args.physics_rate,
            speed=parse_speed(args.speed),
            home=home,
            initial_q_nb=_floats(args.initial_attitude, 4, "--initial-attitude"),
            initial_pos_ned_m=_floats(args.initial_position, 3, "--initial-position"),
            seed=args.seed,
            truth_csv=truth,
            sensor_noise=args.sensor_noise,
            sensors=args.sensors,
            odometry=args.odometry,
            payload_kg=args.payload_kg,
            gps_offset_us=_gps_offset_us(args.gps_offset_ms),
            weather=weather_from_args(args),
            block_min=args.block_min,
            jit=args.jit,
            hold_at_s=_hold_at(getattr(args, "hold_at", None)),
        )
    except SitlError:
        raise
    except ValueError as exc:
        raise SitlError(str(exc)) from None


def _gps_offset_us(ms: float) -> int:
    if not (ms >= 0.0 and math.isfinite(ms)):
        raise ValueError(f"--gps-offset-ms: must be a finite number >= 0, got {ms:g}")
    return round(ms * 1000.0)


def configs_from_args(args: argparse.Namespace) -> list:
    """One ``SitlConfig`` per vehicle: the options before the first ``--and``, then each group
    after one (parsed by the same parser, so validated the same way)."""
    from .server import SitlError

    configs = [config_from_args(args)]
    more = args.and_more
    while more:
        args = args.sitl_parser.parse_args(more)
        try:
            configs.append(config_from_args(args))
        except SitlError as exc:  # say which vehicle of the process it is
            raise SitlError(f"vehicle {len(configs) + 1} (--instance {args.instance}): {exc}") from None
        more = args.and_more
    return configs


def run(args: argparse.Namespace) -> int:
    """Validate and serve; ``SitlError`` propagates (callers print it as one line)."""
    configs = configs_from_args(args)
    if len(configs) == 1:
        from .server import serve
        return serve(configs[0])
    if any(c.hold_at_s is not None for c in configs):
        from .server import SitlError
        raise SitlError("--hold-at: a simulator of several vehicles (--and) has no sim-time gate")
    from .fleet_server import serve_many
    return serve_many(configs)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sitl",
                                     description="Quadrotor simulator speaking the PX4 simulator MAVLink API (lockstep).")
    add_arguments(parser)
    args = parser.parse_args(argv)
    from .server import SitlError

    try:
        return run(args)
    except SitlError as exc:
        print(f"sitl: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
