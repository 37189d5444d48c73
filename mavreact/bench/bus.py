"""``mavreact bench bus``: the zenoh bus's latency and the largest fleet flown in real time.

Latency: a ``mavreact router`` process on a free loopback port; a :class:`VehicleBus`
publishes ATTITUDE frames at ``--rate`` Hz (the controller's send path) and a
:class:`GroundLink` receives them (``recv_match`` returns: callback, queue, wake-up, parse);
median and p99 of put-to-receive in microseconds.

Fleet (:mod:`mavreact.bench.bus_fleet`): for N = 1, 2, 4, 6, 8, ... 64 vehicles (or a
bisection, ``--bisect``), N ``sitl --speed 1`` and N ``controller --zenoh`` (``--estimator``
and ``--sensors`` as ``mavreact up``: EKF and realistic sensors by default) with ``mavreact
dashboard --zenoh`` drawing them all;
``--window`` wall seconds measured per trial, ``--repeats`` trials per size. A control step is
*late* when its state reaches the controller more than one exchange period behind the
simulator's real-time schedule. The largest N whose median worst vehicle has fewer than 1 %
late steps is ``fleet_realtime_max``; ``fleet_cpu_bound`` is the CPU-only ceiling. The machine
load (load average, CPU of other processes) is recorded with every trial.
"""
from __future__ import annotations

import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mavreact.processes import spawn, stop_groups, wait_for_line

from .fleet_metrics import EXCHANGE_HZ, late_fraction


def add_arguments(p) -> None:
    p.add_argument("--samples", type=int, default=2000, help="latency samples (default 2000)")
    p.add_argument("--rate", type=float, default=250.0, help="publish rate for the latency part, Hz (default 250)")
    p.add_argument("--fleet-max", type=int, default=12, help="largest fleet to try (default 12; 0 skips the fleet part)")
    p.add_argument("--window", type=float, default=8.0, help="measured wall seconds per trial (default 8)")
    p.add_argument("--repeats", type=int, default=3, help="trials per fleet size; the median decides (default 3)")
    p.add_argument("--keep-going", action="store_true", help="try every fleet size, even after one fails")
    p.add_argument("--per-vehicle-processes", action="store_true",
                   help="one simulator and one controller process per vehicle, instead of the grouping "
                        "'mavreact up' uses (one pair per CPU, each serving a block of vehicles)")
    p.add_argument("--pin", action="store_true",
                   help="with --per-vehicle-processes: pin vehicle k's simulator and controller to CPU k mod the CPUs")
    p.add_argument("--estimator", choices=("truth", "ekf"), default="ekf",
                   help="what the fleet's controllers fly on (default ekf, as 'mavreact up')")
    p.add_argument("--sensors", choices=("ideal", "realistic"), default="realistic",
                   help="the fleet's simulated sensors (default realistic, as 'mavreact up'; seeded per vehicle)")
    p.add_argument("--bisect", action="store_true",
                   help="find fleet_realtime_max by bisection over 1..--fleet-max instead of trying the sizes "
                        "in increasing order (fewer trials for a large --fleet-max)")
    p.add_argument("--nice", type=int, default=0, metavar="N",
                   help="niceness of the fleet's processes and router (default 0; < 0 needs root)")
    p.add_argument("--dashboard-nice", type=int, default=None, metavar="N",
                   help="the dashboard's --nice (0-19; default the dashboard's own); fleet_dashboard_nice "
                        "reports the niceness it ran at")
    p.add_argument("--no-realtime", action="store_true",
                   help="leave the fleet's simulator/controller pairs at the ordinary priority (by default they "
                        "get SCHED_FIFO where allowed, as 'mavreact up' gives them); fleet_vehicle_policy "
                        "reports the policy they ran at")


def run(args) -> dict:
    from mavreact.errors import UserError

    if (args.samples < 10 or not 1 <= args.rate <= 10000 or args.window <= 0 or args.fleet_max < 0
            or not 1 <= args.repeats <= 20):
        raise UserError("bench bus: need --samples >= 10, 1 <= --rate <= 10000, --window > 0, --fleet-max >= 0, "
                        "1 <= --repeats <= 20")
    # The figures depend on what else runs on the machine: record how busy it was.
    result: dict = {"bench": "bus", "cpus": os.cpu_count(), "load_avg_1min_at_start": round(os.getloadavg()[0], 2)}
    with tempfile.TemporaryDirectory(prefix="mavreact-bench-bus-") as tmp:
        router, endpoint = _start_router(Path(tmp))
        try:
            result.update(_latency(endpoint, args.samples, args.rate))
            if args.fleet_max:
                from .bus_fleet import fleet
                result.update(fleet(endpoint, Path(tmp), args.fleet_max, args.window, args.repeats,
                                    args.keep_going, router.pid, args.pin, args.nice,
                                    grouped=not args.per_vehicle_processes,
                                    estimator=getattr(args, "estimator", "ekf"),
                                    sensors=getattr(args, "sensors", "realistic"),
                                    bisect=getattr(args, "bisect", False),
                                    dashboard_nice=getattr(args, "dashboard_nice", None),
                                    realtime=not getattr(args, "no_realtime", False)))
            result["load_avg_1min_at_end"] = round(os.getloadavg()[0], 2)
        finally:
            stop_groups([router], 10.0)
    return result


# --- processes -------------------------------------------------------------------------------

def _free_port(kind=socket.SOCK_STREAM) -> int:
    s = socket.socket(socket.AF_INET, kind)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def _start_router(tmp: Path) -> tuple[subprocess.Popen, str]:
    from mavreact.bus.router import READY_PREFIX

    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    log = tmp / "router.log"
    proc = spawn([sys.executable, "-m", "mavreact", "router", "--listen", endpoint], log=log, append=False)
    wait_for_line(proc, log, READY_PREFIX)
    return proc, endpoint


# --- latency ---------------------------------------------------------------------------------

def _latency(endpoint: str, samples: int, rate_hz: float) -> dict:
    from pymavlink.dialects.v20 import common as mavlink2

    from mavreact.bus.ground_link import GroundLink
    from mavreact.bus.vehicle_bus import VehicleBus

    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    period = 1.0 / rate_hz
    lat_us: list[float] = []
    put_us: list[float] = []
    with VehicleBus.connect(sysid=1, endpoint=endpoint) as bus, GroundLink.connect(sysid=1, endpoint=endpoint) as link:
        frame = bytes(mavlink2.MAVLink_attitude_message(0, 0.1, 0.2, 0.3, 0, 0, 0).pack(mav))
        deadline = time.monotonic() + 5.0
        while link.recv_match(type="ATTITUDE", blocking=True, timeout=0.05) is None:  # routes established
            bus.publish("ATTITUDE", frame)
            if time.monotonic() > deadline:
                raise RuntimeError("bench bus: no frame crossed the router in 5 s")
        while link.recv_msg() is not None:
            pass
        for k in range(samples + 50):
            frame = bytes(mavlink2.MAVLink_attitude_message(k, 0.1, 0.2, 0.3, 0, 0, 0).pack(mav))
            t0 = time.perf_counter_ns()
            bus.publish("ATTITUDE", frame)
            t1 = time.perf_counter_ns()
            msg = link.recv_match(type="ATTITUDE", blocking=True, timeout=1.0)
            while msg is not None and msg.time_boot_ms != k:  # a late warm-up frame: skip it
                msg = link.recv_match(type="ATTITUDE", blocking=True, timeout=1.0)
            t2 = time.perf_counter_ns()
            if msg is not None and k >= 50:  # 50 warm-up samples
                lat_us.append((t2 - t0) / 1e3)
                put_us.append((t1 - t0) / 1e3)
            time.sleep(max(0.0, period - (time.perf_counter_ns() - t0) / 1e9))
    if not lat_us:
        raise RuntimeError("bench bus: no latency sample arrived")
    lat_us.sort()
    return {"latency_us": {"median": round(statistics.median(lat_us), 1),
                           "p99": round(lat_us[min(len(lat_us) - 1, int(0.99 * len(lat_us)))], 1),
                           "samples": len(lat_us), "lost": samples - len(lat_us)},
            "publish_call_us": {"median": round(statistics.median(put_us), 1)},
            "latency_rate_hz": rate_hz}


# --- fleet (the trials live in mavreact.bench.bus_fleet) -------------------------------------

def _late_fraction(path: Path, start: float, end: float) -> float:
    """Share of the control steps in [start, end] of a controller's ``--timing`` file that came
    late or never (1.0 if the vehicle never reported); see :mod:`mavreact.bench.fleet_metrics`."""
    try:
        arrivals = json.loads(path.read_text()).get("arrival_s", [])
    except (OSError, ValueError):
        return 1.0
    return late_fraction(arrivals, start, end, EXCHANGE_HZ)
