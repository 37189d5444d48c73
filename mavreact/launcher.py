"""``mavreact up``'s engine: start a simulator and a controller per vehicle, supervise them,
stop them all.

Each child is started and stopped by ``mavreact.processes`` (own session, stopped with its
parent) with its output in ``log_dir``. A
child added with ``restart`` (``up``: simulators and controllers) that exits is reported and
restarted (at most ``MAX_RESTARTS`` times in ``RESTART_WINDOW_S``, then ``given_up``; the
controller keeps retrying the sim link meanwhile). ``stop()`` sends SIGTERM to every process group, waits, then SIGKILLs stragglers.
"""
from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

from mavreact.processes import spawn, stop_groups

MAX_RESTARTS = 5
RESTART_WINDOW_S = 30.0
RESTART_DELAY_S = 0.5


def pin(pid: int, cpu: int) -> None:
    """Pin a process to one CPU (``cpu`` modulo the CPUs this process may use).

    A vehicle's simulator and controller alternate in lockstep, never running at once: on one
    CPU each hands over to the other without a cross-core wake-up, about twice as fast at
    ``--speed max`` on a 2-core machine (see docs/performance.md).
    """
    try:
        cpus = sorted(os.sched_getaffinity(0))
        os.sched_setaffinity(pid, {cpus[cpu % len(cpus)]})
    except (AttributeError, OSError):
        pass


REALTIME_PRIORITY = 1  # SCHED_FIFO's lowest: above every ordinary process, below the kernel's own threads


def realtime_pacing(speed: str) -> bool:
    """Does a vehicle pair at ``--speed`` (normalised, ``fly.options.parse_speed``) sleep between
    exchanges, so that it may hold the real-time policy (``realtime``)? At real time or slower;
    faster than real time a pair may never sleep, and ``max`` never does."""
    return speed != "max" and float(speed) <= 1.0


def realtime(pid: int) -> bool:
    """Give process ``pid``'s main thread the real-time policy ``SCHED_FIFO`` (``REALTIME_PRIORITY``),
    as PX4 gives its tasks on Linux when it may; False when this process may not (it needs root,
    ``CAP_SYS_NICE`` or an ``RLIMIT_RTPRIO``), and nothing changes then.

    A fleet's simulator and controller hold their CPU against every ordinary process (the
    dashboard's draws, the router, the rest of the machine) whenever they have work, so that
    what delays a control step is the pair's own work, not who else runs: they sleep between
    exchanges, so the others get the rest of the CPU. The threads the process starts afterwards
    (``SCHED_RESET_ON_FORK``) and those it already has (zenoh's) stay ordinary, and the kernel's
    real-time throttling (``/proc/sys/kernel/sched_rt_runtime_us``, 95 % of each second by
    default) leaves a CPU to the others even if a pair never slept.
    """
    try:
        os.sched_setscheduler(pid, os.SCHED_FIFO | os.SCHED_RESET_ON_FORK, os.sched_param(REALTIME_PRIORITY))
    except (AttributeError, OSError):
        return False
    return True


def vehicle_cpu(index: int, vehicles: int, speed: str) -> int | None:
    """The CPU to pin vehicle ``index``'s simulator and controller to, or None (not pinned).

    A lone vehicle at ``--speed max`` is left free: its two processes then run on two CPUs
    and busy-poll for each other's answers (``sitl.busypoll``), about twice as fast as
    sharing one CPU. Otherwise a vehicle's pair shares one CPU, vehicles spread over them:
    the pair alternates in lockstep, so hand-overs need no cross-core wake-up and several
    vehicles do not spin against each other.
    """
    if vehicles == 1 and str(speed).strip().lower() == "max":
        return None
    return index


def vehicle_groups(vehicles: int, speed: str, cpus: int | None = None) -> list[tuple[int | None, list[int]]]:
    """How a fleet of ``vehicles`` is spread over processes: one (cpu, vehicle indices) per
    simulator/controller process pair.

    One pair per CPU at most, the vehicles in contiguous blocks as even as can be: a pair of
    processes serves its block with one wake-up per exchange period each (``sitl.fleet_server``,
    ``mavreact.vehicle.group``), so a fleet larger than the machine's CPUs does not multiply
    the processes that compete for them. Each pair is pinned to its CPU (``vehicle_cpu``).
    """
    if cpus is None:
        try:
            cpus = len(os.sched_getaffinity(0))
        except (AttributeError, OSError):
            cpus = os.cpu_count() or 1
    n_groups = max(1, min(vehicles, cpus))
    size, extra = divmod(vehicles, n_groups)
    out, start = [], 0
    for g in range(n_groups):
        block = list(range(start, start + size + (1 if g < extra else 0)))
        start = block[-1] + 1
        out.append((vehicle_cpu(g, n_groups, speed), block))
    return out


GPS_OFFSET_STEP_MS = 4.0  # one exchange period at the simulator's default 250 Hz


def gps_offset_argv(index: int) -> list[str]:
    """``sitl --gps-offset-ms`` for vehicle ``index`` of a fleet (none for the first): one
    exchange period more per vehicle (the simulator takes it modulo its GPS period), so a
    block's GPS fixes, and its controllers' fusion of them (a few hundred µs a vehicle), spread
    over the GPS period instead of all landing in one exchange every 100 ms."""
    return ["--gps-offset-ms", f"{index * GPS_OFFSET_STEP_MS:g}"] if index else []


def joined_argv(argvs: list[list[str]], command_len: int = 4) -> list[str]:
    """One process for several vehicles: the first vehicle's command line, then each other's
    options after ``--and`` (``argvs`` all start with the same ``command_len`` words, e.g.
    ``python -m mavreact sitl``)."""
    out = list(argvs[0])
    for argv in argvs[1:]:
        out += ["--and", *argv[command_len:]]
    return out


def group_name(kind: str, instances: list[int]) -> str:
    """``sitl 3`` for one vehicle, ``sitl 3-6`` for a block of them."""
    return f"{kind} {instances[0]}" if len(instances) == 1 else f"{kind} {instances[0]}-{instances[-1]}"


@dataclass
class Child:
    name: str
    argv: list[str]
    log_path: Path
    restart: bool
    proc: subprocess.Popen | None = None
    restarts: list[float] = field(default_factory=list)
    given_up: bool = False
    restart_at: float | None = None
    cpu: int | None = None  # pin to this CPU (a vehicle's sim and controller share one: lockstep)
    realtime: bool = False  # and give it the real-time policy (``realtime``: a paced vehicle pair)


class Launcher:
    def __init__(self, log_dir: Path, out=sys.stdout) -> None:
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.children: list[Child] = []
        self.out = out
        self.realtime_refused = False  # said once: this process may not give the real-time policy

    def say(self, text: str) -> None:
        print(text, file=self.out, flush=True)

    def add(self, name: str, argv: list[str], restart: bool, cpu: int | None = None, realtime: bool = False) -> Child:
        child = Child(name, argv, self.log_dir / f"{name.replace(' ', '-')}.log", restart, cpu=cpu,
                      realtime=realtime)
        self.children.append(child)
        return child

    def start(self, child: Child) -> None:
        child.proc = spawn(child.argv, log=child.log_path)
        if child.cpu is not None:
            pin(child.proc.pid, child.cpu)
        if child.realtime and not realtime(child.proc.pid) and not self.realtime_refused:
            self.realtime_refused = True
            self.say(f"{child.name}: no real-time priority here (SCHED_FIFO needs root or CAP_SYS_NICE); "
                     "a large fleet may then run late (--no-realtime silences this)")
        self.say(f"started {child.name} (pid {child.proc.pid})")

    def start_all(self) -> None:
        for child in self.children:
            self.start(child)

    def last_line(self, child: Child) -> str:
        try:
            lines = child.log_path.read_text(errors="replace").strip().splitlines()
        except OSError:
            return ""
        return lines[-1] if lines else ""

    def supervise_once(self, now: float) -> None:
        for child in self.children:
            if child.proc is None:
                if child.restart_at is not None and now >= child.restart_at:
                    child.restart_at = None
                    self.start(child)
                continue
            code = child.proc.poll()
            if code is None:
                continue
            child.proc = None
            why = self.last_line(child)
            self.say(f"{child.name} exited with code {code}" + (f": {why}" if why else ""))
            if not child.restart or child.given_up:
                continue
            child.restarts = [t for t in child.restarts if now - t < RESTART_WINDOW_S] + [now]
            if len(child.restarts) > MAX_RESTARTS:
                child.given_up = True
                self.say(f"{child.name} exited {MAX_RESTARTS} times in {RESTART_WINDOW_S:g} s: not restarting "
                         f"(log {child.log_path})")
                continue
            self.say(f"restarting {child.name}")
            child.restart_at = now + RESTART_DELAY_S

    def running(self) -> list[Child]:
        return [c for c in self.children if c.proc is not None and c.proc.poll() is None]

    def stop(self) -> None:
        stop_groups([c.proc for c in self.children if c.proc is not None])
        for c in self.children:
            c.proc = None
