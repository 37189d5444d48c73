"""``mavreact bench lockstep``: the paper's case 1 set-point flown through the two processes.

It starts ``mavreact sitl --speed max`` and ``mavreact controller --fly-setpoint 5,5,-10``
(armed at the first state, no yaw control, as in the paper), lets them exchange for
``--sim-seconds`` of sim time, and reads the controller's per-exchange wall timings.
``round_trip_us`` is the wall time between consecutive states at the controller: one full
lockstep cycle (controller compute + both transports + the simulator's physics step).
``controller_us`` is the controller's part (frames in, sensor fusion included, -> controls out).
``--sensors realistic --estimator ekf`` measures the loop flying on the EKF: the set-point is then
taken once the EKF's pre-arm checks pass (about 11 s of sim time), and ``final_error_mm``
compares an estimate-fed flight with the truth-fed in-process one (not a fidelity figure). ``final_error_mm`` is
the distance between where the two-process flight ends and where the same case, flown in one
process on sitl's motors model at the same rates, ends. ``--wind``/``--turbulence`` (as ``sitl``)
fly the same case in moving air; the reference stays the still-air flight, so the figure is then
the air's effect (and ``still_air_final_error_mm`` is the same run's still-air figure, flown first).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

from mavreact.contract import LOCALHOST, gcs_port
from mavreact.processes import Children

from .ports import free_instances

TARGET_RTF = 50.0
SETPOINT = (5.0, 5.0, -10.0)


def add_arguments(parser) -> None:
    parser.add_argument("--sim-seconds", type=float, default=20.0, help="sim time to fly (default 20)")
    parser.add_argument("--rate", type=float, default=250.0, help="exchange rate, Hz (default 250)")
    parser.add_argument("--pin", action="store_true",
                        help="pin both processes to one CPU (they alternate in lockstep: no cross-core wake-ups)")
    parser.add_argument("--odometry", action="store_true",
                        help="the simulator also sends float32 ODOMETRY, which the controller flies on")
    from mavreact.estimation.options import add_arguments as add_estimation_arguments
    add_estimation_arguments(parser, sensors="ideal", estimator="truth")
    parser.add_argument("--wind", default=None, metavar="N,E,D", help="steady wind, NED m/s (as sitl --wind)")
    parser.add_argument("--turbulence", default="none", metavar="LEVEL",
                        help="none, light, moderate or severe (as sitl --turbulence)")


def _percentile(values: list[float], q: float) -> float:
    s = sorted(values)
    k = min(len(s) - 1, max(0, int(round(q / 100.0 * (len(s) - 1)))))
    return s[k]


def _wire_state(x, geo, frame):
    """What the controller sees of the true state ``x`` through HIL_STATE_QUATERNION: float32
    attitude and rates, degE7 / mm position, cm/s velocity (the simulator's encoding)."""
    import struct

    from mavreact.protocol import codec
    lat, lon, alt = geo.to_geodetic(x[0], x[1], x[2])
    pos = frame.to_ned(codec.e7_to_deg(codec.deg_to_e7(lat)), codec.e7_to_deg(codec.deg_to_e7(lon)),
                       codec.mm_to_m(codec.m_to_mm(alt)))
    f32 = struct.unpack("<7f", struct.pack("<7f", *x[3:7], *x[10:13]))
    n = sum(v * v for v in f32[0:4]) ** 0.5
    q = tuple(v / n for v in f32[0:4])
    vel = tuple(codec.cm_s_to_m_s(codec.m_s_to_cm_s(v)) for v in x[7:10])
    return pos, vel, q, f32[4:7]


def in_process_final_position(sim_seconds: float, rate_hz: float, wire: bool = False) -> tuple:
    """Case 1 on sitl's motors model in one process, control at ``rate_hz``, physics 1 kHz;
    ``wire``: the law sees the state through the sim link's integer scalings."""
    from mavreact.control.gains import CASE1
    from mavreact.control.law import Reference, reactive_control
    from mavreact.control.mixer import PAPER_QUAD_GEOMETRY, mix
    from sitl.airframe import load_airframe
    from sitl.fastpath import motors_steps
    from sitl.model import PlantParams

    p = PlantParams.from_airframe(load_airframe())
    n_sub = max(1, int(round(1000.0 / rate_hz)))
    x = (0.0, 0.0, 0.0, 1.0) + (0.0,) * 13
    ref = Reference(SETPOINT)
    if wire:
        from mavreact.estimation.state import LocalFrame
        from sitl.geodesy import DEFAULT_HOME, Home
        from sitl.local_geodetic import LocalGeodetic
        home = Home(*DEFAULT_HOME)
        geo, frame = LocalGeodetic(home), LocalFrame(home)
    for _ in range(int(round(sim_seconds * rate_hz))):
        if wire:
            pos, vel, q, w = _wire_state(x, geo, frame)
            out = reactive_control(pos, vel, q, w, ref, CASE1, p.mass)
        else:
            out = reactive_control(x[0:3], x[7:10], x[3:7], x[10:13], ref, CASE1, p.mass)
        x = motors_steps(x, *mix(*out, PAPER_QUAD_GEOMETRY), p, 1.0 / (rate_hz * n_sub), n_sub)
    return _wire_state(x, geo, frame)[0] if wire else x[0:3]


def check_args(args) -> None:
    """Refuse what the two processes would refuse, before starting them: a simulator that exits on
    a bad --rate leaves its controller waiting for it."""
    import math

    from mavreact.errors import UserError
    from sitl.exchange import SitlConfig
    if not (math.isfinite(args.sim_seconds) and args.sim_seconds > 0):
        raise UserError(f"--sim-seconds must be a finite number > 0, got {args.sim_seconds:g}")
    try:
        SitlConfig(rate_hz=args.rate)  # the simulator's own checks of its exchange rate
        from sitl.cli import weather_from_args
        weather_from_args(args)
    except ValueError as exc:
        raise UserError(str(exc)) from None


def run(args) -> dict:
    """One flight; with weather, the still-air flight first and its figure beside the other."""
    from sitl.cli import weather_argv
    check_args(args)
    weather = weather_argv(args)
    if not weather:
        return _run(args, [])
    still = _run(args, [])
    out = _run(args, weather)
    out["weather"] = weather
    out["still_air_final_error_mm"] = still["final_error_mm"]
    out["still_air_rtf"] = still["rtf"]
    return out


def _run(args, weather: list) -> dict:
    from mavreact.errors import OperationFailed

    i = free_instances(1)
    py = [sys.executable, "-m", "mavreact"]
    with tempfile.TemporaryDirectory(prefix="mavreact-bench-") as tmp:
        timing = os.path.join(tmp, "timing.json")
        with Children() as children:
            sim = children.spawn(py + ["sitl", "--instance", str(i), "--speed", "max", "--rate", f"{args.rate:g}",
                                       "--sensors", args.sensors] + (["--odometry"] if args.odometry else [])
                                  + weather)
            ctl = children.spawn(py + ["controller", "--instance", str(i), "--gcs", f"{LOCALHOST}:{gcs_port(i)}",
                                       "--api", "none", "--fly-setpoint", ",".join(f"{v:g}" for v in SETPOINT),
                                       "--exit-after", f"{args.sim_seconds:g}", "--timing", timing,
                                       "--estimator", args.estimator], stderr=subprocess.PIPE)
            if args.pin:
                from mavreact.launcher import pin
                pin(sim.pid, 0)
                pin(ctl.pid, 0)
            try:
                _, err = ctl.communicate(timeout=120 + 10 * args.sim_seconds)
            except subprocess.TimeoutExpired:
                raise OperationFailed("bench lockstep: the controller did not finish in time") from None
            if ctl.returncode != 0 or not os.path.exists(timing):
                raise OperationFailed(f"bench lockstep: controller failed: {err.decode(errors='replace').strip()[-200:]}")
            with open(timing) as f:
                data = json.load(f)
    arrivals, compute = data["arrival_s"], data["compute_s"]
    if len(arrivals) < 10:
        raise OperationFailed("bench lockstep: too few exchanges recorded")
    cycle_us = [(b - a) * 1e6 for a, b in zip(arrivals, arrivals[1:])]
    wall_s = arrivals[-1] - arrivals[0]
    sim_s = (len(arrivals) - 1) / args.rate
    ref = in_process_final_position(data["sim_time_s"], args.rate)
    ref_wire = in_process_final_position(data["sim_time_s"], args.rate, wire=not args.odometry)
    final = data.get("final_pos_ned_m")
    err_mm = None if final is None else 1000.0 * sum((a - b) ** 2 for a, b in zip(final, ref)) ** 0.5
    err_wire_mm = None if final is None else 1000.0 * sum((a - b) ** 2 for a, b in zip(final, ref_wire)) ** 0.5
    return {
        "rtf": round(sim_s / wall_s, 2),
        "sensors": args.sensors,
        "estimator": args.estimator,
        "pinned_to_one_cpu": bool(args.pin),
        "target_rtf": TARGET_RTF,
        "exchange_hz": round((len(arrivals) - 1) / wall_s, 1),
        "rate_hz": args.rate,
        "exchanges": len(arrivals),
        "sim_seconds": round(data["sim_time_s"], 3),
        "round_trip_us": {"median": round(_percentile(cycle_us, 50), 1), "p99": round(_percentile(cycle_us, 99), 1)},
        "controller_us": {"median": round(_percentile([c * 1e6 for c in compute], 50), 1),
                          "p99": round(_percentile([c * 1e6 for c in compute], 99), 1)},
        "final_pos_ned_m": final,
        "in_process_final_pos_ned_m": [round(v, 6) for v in ref],
        "final_error_mm": None if err_mm is None else round(err_mm, 3),
        "final_error_vs_wire_quantised_mm": None if err_wire_mm is None else round(err_wire_mm, 6),
    }
