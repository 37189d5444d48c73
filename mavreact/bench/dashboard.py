"""``mavreact bench dashboard``: CPU cost of the live dashboard watching a fleet.

Starts N simulator + controller pairs (real time, ``--speed 1``), runs ``mavreact dashboard``
on an 80x24 pseudo-terminal (so it draws with rich at 10 Hz, as on a real terminal) connected
to all of them, and reports the CPU the dashboard process uses in steady state (after a
warm-up that covers its imports) as a percentage of one core. Target: under 10 % with three.

``--bus``: the fleet view over the zenoh bus instead, fed by a simulated fleet
(:mod:`mavreact.bench.fleet_feed`: N vehicles' streams at their profile's rates, no simulator
or controller), so the dashboard's own cost is measured for fleets the machine could not fly:
``mavreact dashboard --zenoh`` on a 100x50 pseudo-terminal. ``--profile`` the feed's streams
(``fleet``, the bus link's default, or ``normal``, what the bus carried before the fleet
profile), ``--no-batch`` one put per frame (as before batching).
"""
from __future__ import annotations

import fcntl
import os
import pty
import select
import struct
import subprocess
import sys
import termios
import time

from mavreact.contract import LOCALHOST, gcs_port, gcs_url, vehicle_sysid
from mavreact.processes import spawn, stop_groups, wait_for_line

from .ports import free_instances

WARMUP_S = 3.0


def add_arguments(parser) -> None:
    parser.add_argument("--vehicles", type=int, default=3, help="vehicles to watch (default 3)")
    parser.add_argument("--seconds", type=float, default=10.0, help="steady-state wall seconds measured (default 10)")
    parser.add_argument("--bus", action="store_true",
                        help="the fleet view over the zenoh bus, fed by a simulated fleet (up to 200 vehicles)")
    parser.add_argument("--profile", choices=("fleet", "normal"), default="fleet",
                        help="with --bus: the simulated vehicles' bus streams (default fleet)")
    parser.add_argument("--no-batch", action="store_true",
                        help="with --bus: one zenoh put per frame instead of one per vehicle per tick")


def _free_block(count: int) -> int:
    """A first instance whose ports are free for ``count`` vehicles."""
    return free_instances(count, 300, 1800)


def _cpu_s(pid: int) -> float:
    """User + system CPU seconds of a running process, from /proc."""
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _start_fleet(first: int, count: int) -> list[subprocess.Popen]:
    py = sys.executable
    procs = []
    for i in range(first, first + count):
        for args in (["sitl", "--instance", str(i)],
                     ["controller", "--instance", str(i), "--api", "none", "--gcs", f"{LOCALHOST}:{gcs_port(i)}"]):
            procs.append(spawn([py, "-m", "mavreact", *args]))
    return procs


def _stop(procs: list[subprocess.Popen]) -> None:
    stop_groups(procs, 5.0)


def run(args) -> dict:
    from mavreact.errors import UserError
    if getattr(args, "bus", False):
        return run_bus(args)
    if not 1 <= args.vehicles <= 20:
        raise UserError(f"--vehicles must be in 1..20, got {args.vehicles}")
    if not args.seconds > 0:
        raise UserError(f"--seconds must be > 0, got {args.seconds}")
    first = _free_block(args.vehicles)
    procs = _start_fleet(first, args.vehicles)
    try:
        time.sleep(2.0)
        master, slave = pty.openpty()
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 80, 0, 0))
        cmd = [sys.executable, "-m", "mavreact", "dashboard", "--duration", str(args.seconds + WARMUP_S + 1.0)]
        for i in range(first, first + args.vehicles):
            cmd += ["--connect", gcs_url(i)]
        dash = spawn(cmd, stdin=slave, stdout=slave, stderr=slave, env=dict(os.environ, TERM="xterm-256color"))
        procs.append(dash)
        os.close(slave)
        start = time.monotonic()
        marks: list[tuple[float, float]] = []
        tail = b""
        names = {f"V{vehicle_sysid(i)} ".encode() for i in range(first, first + args.vehicles)}
        seen: set[bytes] = set()
        while dash.poll() is None:
            if select.select([master], [], [], 0.1)[0]:
                try:
                    tail = tail[-100:] + os.read(master, 65536)
                except OSError:
                    pass
                seen.update(n for n in names if n in tail)
            elapsed = time.monotonic() - start
            if len(marks) == 0 and elapsed >= WARMUP_S or len(marks) == 1 and elapsed >= WARMUP_S + args.seconds:
                marks.append((time.monotonic(), _cpu_s(dash.pid)))
        os.close(master)
        if len(marks) < 2:
            raise UserError("the dashboard exited before the measurement ended")
        (wa, ca), (wb, cb) = marks
        return {"vehicles": args.vehicles, "vehicles_on_screen": len(seen), "refresh_hz": 10,
                "measured_s": round(wb - wa, 2), "cpu_pct_of_one_core": round(100.0 * (cb - ca) / (wb - wa), 2)}
    finally:
        _stop(procs)


BUS_SCREEN = (50, 100)  # rows, columns: as bench bus's fleet trials


def run_bus(args) -> dict:
    """``--bus``: the dashboard's CPU over the bus, fed by a simulated fleet (see the module doc)."""
    import tempfile
    from pathlib import Path

    from mavreact.errors import UserError

    from .bus import _start_router
    if not 1 <= args.vehicles <= 200:
        raise UserError(f"--vehicles must be in 1..200 with --bus, got {args.vehicles}")
    if not args.seconds > 0:
        raise UserError(f"--seconds must be > 0, got {args.seconds}")
    with tempfile.TemporaryDirectory(prefix="mavreact-bench-dashboard-") as tmp:
        router, endpoint = _start_router(Path(tmp))
        procs = [router]
        try:
            feed_argv = [sys.executable, "-m", "mavreact.bench.fleet_feed", "--zenoh", endpoint,
                         "--vehicles", str(args.vehicles), "--profile", args.profile]
            if args.no_batch:
                feed_argv.append("--no-batch")
            log = Path(tmp) / "feed.log"
            feed = spawn(feed_argv, log=log, append=False)
            procs.append(feed)
            wait_for_line(feed, log, "fleet feed:")
            master, slave = pty.openpty()
            fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", *BUS_SCREEN, 0, 0))
            dash = spawn([sys.executable, "-m", "mavreact", "dashboard", "--zenoh", endpoint,
                          "--duration", str(args.seconds + WARMUP_S + 1.0)],
                         stdin=slave, stdout=slave, stderr=slave, env=dict(os.environ, TERM="xterm-256color"))
            procs.append(dash)
            os.close(slave)
            start = time.monotonic()
            marks: list[tuple[float, float, float]] = []
            tail = b""
            names = {f"V{s} ".encode(): s for s in range(1, args.vehicles + 1)}
            seen: set[int] = set()
            while dash.poll() is None:
                if select.select([master], [], [], 0.1)[0]:
                    try:
                        tail = tail[-100:] + os.read(master, 65536)
                    except OSError:
                        pass
                    seen.update(s for n, s in names.items() if n in tail)
                elapsed = time.monotonic() - start
                if len(marks) == 0 and elapsed >= WARMUP_S or len(marks) == 1 and elapsed >= WARMUP_S + args.seconds:
                    marks.append((time.monotonic(), _cpu_s(dash.pid), _cpu_s(router.pid)))
            os.close(master)
            if len(marks) < 2:
                raise UserError("the dashboard exited before the measurement ended")
            (wa, ca, ra), (wb, cb, rb) = marks
            return {"vehicles": args.vehicles, "vehicles_on_screen": len(seen),
                    "transport": "zenoh bus (simulated fleet)", "profile": args.profile,
                    "batched": not args.no_batch, "screen": f"{BUS_SCREEN[1]}x{BUS_SCREEN[0]}", "refresh_hz": 10,
                    "measured_s": round(wb - wa, 2), "cpu_pct_of_one_core": round(100.0 * (cb - ca) / (wb - wa), 2),
                    "router_cpu_pct_of_one_core": round(100.0 * (rb - ra) / (wb - wa), 2),
                    "load_avg_1min": round(os.getloadavg()[0], 2)}
        finally:
            _stop(procs[::-1])
