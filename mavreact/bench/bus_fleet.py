"""The fleet part of ``mavreact bench bus``: the largest fleet this machine flies in real time
over the bus, with the dashboard open (``fleet_realtime_max``).

A trial of N vehicles (``estimator`` and ``sensors`` as ``mavreact up`` flies them: the EKF
on realistic, seeded sensors by default), spread over processes as ``mavreact up`` spreads them (one
``sitl --speed 1`` and one ``controller --zenoh`` process per CPU, each serving a block of the
vehicles; ``grouped=False``: one of each per vehicle), each vehicle flying a set-point near
its spawn point, and the real ``mavreact dashboard --zenoh`` drawing the whole fleet on a
100x50 pseudo-terminal at 10 Hz (every vehicle of the sizes tried on screen). After a
settling time, ``window`` wall seconds are measured: each controller's state arrival times (its ``--timing`` file) give its
share of late control steps (:mod:`mavreact.bench.fleet_metrics`); CPU of every process, of
the whole machine and the load average say how much of the machine the fleet had.

The machine is shared (tests, other users), so one trial is one sample: each size is tried
``repeats`` times and passes when the median of its worst vehicle's late share is below 1 %.
``fleet_realtime_max`` is the largest size that passes (sizes are tried in increasing order,
stopping at the first failure unless ``keep_going``). ``fleet_cpu_bound`` is what the measured
CPU alone would allow on an idle machine (all cores, no scheduling latency counted): a ceiling
that does not depend on the other load.
"""
from __future__ import annotations

import fcntl
import json
import os
import pty
import select
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

from mavreact.contract import LOCALHOST, gcs_port, vehicle_sysid
from mavreact.processes import spawn, stop_groups, wait_for_line

from .fleet_metrics import EXCHANGE_HZ, LATE_LIMIT, cpu_bound, cpu_s, late_fraction, machine_cpu_s, median
from .ports import free_instances

FLEET_SIZES = (1, 2, 4, 6, 8, 10, 12, 14, 16, 20, 24, 32, 40, 50, 64)
SETTLE_S = 2.5  # after the last controller is up: sims connected, dashboard drawing
SPACING_M = 3.0
SCREEN = (50, 100)  # rows, columns of the dashboard's terminal: the whole fleet (up to 38) and the detail pane


def fleet(endpoint: str, tmp: Path, fleet_max: int, window_s: float, repeats: int, keep_going: bool,
          router_pid: int, pin: bool = False, nice: int = 0, grouped: bool = True, estimator: str = "ekf",
          sensors: str = "realistic", bisect: bool = False, dashboard_nice: int | None = None,
          realtime: bool = True) -> dict:
    """Try the fleet sizes up to ``fleet_max`` (in increasing order, or by bisection over
    1..``fleet_max``); the figures as a dict (see the module doc)."""
    sizes = []
    best = 0

    def trial(n: int) -> dict:
        runs = []
        for r in range(repeats):
            runs.append(fly_fleet(endpoint, tmp / f"fleet{n}-{r}", n, window_s, router_pid, pin, nice, grouped,
                                  estimator, sensors, dashboard_nice, realtime))
            passed = sum(run["worst_late_fraction"] < LATE_LIMIT for run in runs)
            if passed > repeats // 2 or len(runs) - passed > repeats // 2:
                break  # the median is decided: spare the machine the remaining repeats
        size = summarize(n, runs)
        sizes.append(size)
        return size

    if bisect:
        lo, hi = 0, fleet_max + 1  # lo passes (none is trivially real time), hi fails
        n = min(fleet_max, 10)  # most machines fly ten: start there, then halve the bracket
        while hi - lo > 1:
            if trial(n)["passed"]:
                lo = n
            else:
                hi = n
            n = (lo + hi) // 2 if hi <= fleet_max else min(fleet_max, 2 * lo)
            if lo == fleet_max:
                break
        best = lo
    else:
        for n in [s for s in FLEET_SIZES if s <= fleet_max]:
            if trial(n)["passed"]:
                best = n
            elif not keep_going:
                break
    largest = max(sizes, key=lambda size: size["vehicles"])
    return {"fleet_realtime_max": best, "fleet_late_limit": LATE_LIMIT,
            "fleet_cpu_bound": cpu_bound(os.cpu_count() or 1, largest["cpu_pct_per_vehicle_all_in"]),
            "fleet_sizes": sorted(sizes, key=lambda size: size["vehicles"]), "fleet_window_s": window_s,
            "fleet_repeats": repeats, "fleet_search": "bisection" if bisect else "increasing sizes",
            "fleet_layout": "grouped" if grouped else "per-vehicle processes", "fleet_pinned": pin or grouped,
            "fleet_nice": nice, "fleet_dashboard_nice": largest["dashboard_nice"],
            "fleet_vehicle_policy": largest["vehicle_policy"],
            "fleet_estimator": estimator, "fleet_sensors": sensors,
            "fleet_exchange_hz": EXCHANGE_HZ,
            "fleet_ground_load": f"mavreact dashboard --zenoh on a {SCREEN[1]}x{SCREEN[0]} pseudo-terminal (10 Hz)"}


def summarize(n: int, runs: list[dict]) -> dict:
    """One fleet size over its repeats: medians, and whether it passed."""
    def med(key: str) -> float:
        return round(median([run[key] for run in runs]), 5)
    worst = med("worst_late_fraction")
    out = {"vehicles": n, "passed": worst < LATE_LIMIT, "worst_late_fraction_median": worst,
           "worst_late_fractions": [run["worst_late_fraction"] for run in runs],
           "late_ms_p99_median": med("late_ms_p99"), "dashboard_nice": runs[-1].get("dashboard_nice"),
           "vehicle_policy": runs[-1].get("vehicle_policy")}
    for key in ("cpu_pct_sitl_per_vehicle", "cpu_pct_controller_per_vehicle", "cpu_pct_router",
                "cpu_pct_dashboard", "cpu_pct_others", "cpu_pct_steal", "load_avg_1min",
                "dashboard_vehicles_on_screen"):
        out[key + "_median"] = round(median([run[key] for run in runs]), 1)
    per_vehicle = (out["cpu_pct_sitl_per_vehicle_median"] + out["cpu_pct_controller_per_vehicle_median"]
                   + (out["cpu_pct_router_median"] + out["cpu_pct_dashboard_median"]) / n)
    out["cpu_pct_per_vehicle_all_in"] = round(per_vehicle, 1)
    return out


def _open_dashboard(endpoint: str, seconds: float, nice: int | None = None) -> tuple[subprocess.Popen, int]:
    """``mavreact dashboard --zenoh`` on a pseudo-terminal (it draws as on a real one), at
    ``--nice nice`` (None: its default)."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", *SCREEN, 0, 0))
    extra = [] if nice is None else ["--nice", str(nice)]
    proc = spawn([sys.executable, "-m", "mavreact", "dashboard", "--zenoh", endpoint, "--duration", f"{seconds:g}",
                  *extra],
                 stdin=slave, stdout=slave, stderr=slave, env=dict(os.environ, TERM="xterm-256color"))
    os.close(slave)
    return proc, master


class _Screen:
    """Drains the dashboard's terminal (it would block on a full pty) and notes who it shows."""

    def __init__(self, master: int, sysids: list[int]) -> None:
        self.master = master
        self.names = {f"V{s}".encode(): s for s in sysids}
        self.seen: set[int] = set()
        self.tail = b""

    def pump(self, until: float) -> None:
        while True:
            left = until - time.perf_counter()
            if left <= 0:
                return
            if select.select([self.master], [], [], min(left, 0.1))[0]:
                try:
                    self.tail = self.tail[-4096:] + os.read(self.master, 65536)
                except OSError:
                    time.sleep(min(left, 0.1))
                    continue
                self.seen.update(s for name, s in self.names.items() if name in self.tail)


def fly_fleet(endpoint: str, tmp: Path, n: int, window_s: float, router_pid: int, pin: bool = True,
              nice: int = 0, grouped: bool = True, estimator: str = "ekf", sensors: str = "realistic",
              dashboard_nice: int | None = None, realtime: bool = True) -> dict:
    """One trial of ``n`` vehicles (see the module doc), spread over processes as ``mavreact up``
    spreads them (``launcher.vehicle_groups``: one simulator/controller pair per CPU at most,
    each pinned to its CPU) or, with ``grouped=False``, one pair per vehicle (pinned to CPU k
    when ``pin``). ``nice``: scheduling niceness of the fleet's simulators, controllers and
    router (< 0 needs root); ``dashboard_nice``: the dashboard's ``--nice`` (None: its default);
    ``realtime``: the pinned pairs get SCHED_FIFO where allowed, as ``up`` gives them
    (``launcher.realtime``)."""
    from mavreact.launcher import gps_offset_argv, vehicle_groups
    from mavreact.launcher import pin as pin_to
    from mavreact.launcher import realtime as make_realtime

    tmp.mkdir(parents=True, exist_ok=True)
    base = free_instances(n, 2100, 2900)
    if grouped:
        groups = vehicle_groups(n, "1")
    else:
        groups = [(k if pin else None, [k]) for k in range(n)]
    g = len(groups)
    procs: list[subprocess.Popen] = []
    timing = [tmp / f"timing{k}.json" for k in range(n)]
    master = None
    try:
        for gi, (_, block) in enumerate(groups):
            argv = ["-m", "mavreact", "sitl"]
            for j, k in enumerate(block):
                argv += (["--and"] if j else []) + ["--instance", str(base + k), "--speed", "1",
                                                   "--initial-position", f"0,{SPACING_M * k:g},0",
                                                   "--sensors", sensors, "--seed", str(k), *gps_offset_argv(k)]
            procs.append(spawn([sys.executable, *argv], log=tmp / f"sitl{gi}.log", append=False))
        for gi, (_, block) in enumerate(groups):
            wait_for_line(procs[gi], tmp / f"sitl{gi}.log", f"instance {base + block[-1]} listening")
        for gi, (_, block) in enumerate(groups):
            argv = ["-m", "mavreact", "controller"]
            for j, k in enumerate(block):
                i = base + k
                argv += (["--and"] if j else []) + [
                    "--instance", str(i), "--zenoh", endpoint, "--gcs", f"{LOCALHOST}:{gcs_port(i)}", "--api", "none",
                    "--fly-setpoint", f"1,{SPACING_M * k + 1:g},-2", "--timing", str(timing[k]),
                    "--estimator", estimator]
            procs.append(spawn([sys.executable, *argv], log=tmp / f"controller{gi}.log", append=False))
        for gi, (_, block) in enumerate(groups):
            wait_for_line(procs[g + gi], tmp / f"controller{gi}.log", f"controller instance {base + block[-1]} sysid")
        for gi, (core, _) in enumerate(groups):
            if core is not None:
                for proc in (procs[gi], procs[g + gi]):
                    pin_to(proc.pid, core)
                    if realtime:
                        make_realtime(proc.pid)
        dashboard, master = _open_dashboard(endpoint, SETTLE_S + window_s + 30.0, dashboard_nice)
        procs.append(dashboard)
        if nice:  # the vehicles and the router; the dashboard is an ordinary user program
            for pid in [p.pid for p in procs[:2 * g]] + [router_pid]:
                os.setpriority(os.PRIO_PROCESS, pid, nice)
        screen = _Screen(master, [vehicle_sysid(base + k) for k in range(n)])
        screen.pump(time.perf_counter() + SETTLE_S)
        watched = [p.pid for p in procs] + [router_pid]
        cpu0, (busy0, steal0) = [cpu_s(pid) for pid in watched], machine_cpu_s()
        start = time.perf_counter()
        end = start + window_s
        screen.pump(end)
        cpu = [cpu_s(pid) - c0 for pid, c0 in zip(watched, cpu0)]
        busy, steal = (now - then for now, then in zip(machine_cpu_s(), (busy0, steal0)))
        load = os.getloadavg()[0]
        dashboard_niceness = _niceness(dashboard.pid)  # as it runs (it lowers itself: --nice)
        policy = _policy(procs[0].pid)  # as the vehicles run: SCHED_FIFO only where it was allowed
    finally:
        stop_groups(procs[2 * g:], 10.0)  # the dashboard, then the controllers (they write their timing at exit)
        stop_groups(procs[g:2 * g], 10.0)
        stop_groups(procs[:g], 10.0)
        if master is not None:
            os.close(master)
    fractions, p99s = [], []
    for path in timing:
        arrivals = _arrivals(path)
        fractions.append(late_fraction(arrivals, start, end, EXCHANGE_HZ))
        p99s.append(_late_p99_ms(arrivals, start, end))
    ours = sum(cpu)
    pct = 100.0 / window_s
    return {"vehicles": n, "processes_per_kind": g, "worst_late_fraction": round(max(fractions), 5),
            "mean_late_fraction": round(sum(fractions) / n, 5), "late_ms_p99": round(max(p99s), 2),
            "dashboard_vehicles_on_screen": len(screen.seen), "dashboard_nice": dashboard_niceness,
            "vehicle_policy": policy,
            # CPU in % of one core over the window: what the fleet costs, and what else ran
            "cpu_pct_sitl_per_vehicle": round(pct * sum(cpu[:g]) / n, 1),
            "cpu_pct_controller_per_vehicle": round(pct * sum(cpu[g:2 * g]) / n, 1),
            "cpu_pct_dashboard": round(pct * cpu[2 * g], 1), "cpu_pct_router": round(pct * cpu[2 * g + 1], 1),
            "cpu_pct_others": round(max(0.0, pct * (busy - ours)), 1),
            "cpu_pct_steal": round(pct * steal, 1), "load_avg_1min": round(load, 2)}


def _policy(pid: int) -> str | None:
    """The scheduling policy of process ``pid``'s main thread, by its name (None if gone)."""
    try:
        policy = os.sched_getscheduler(pid) & ~os.SCHED_RESET_ON_FORK
    except OSError:
        return None
    return {os.SCHED_FIFO: "SCHED_FIFO", os.SCHED_RR: "SCHED_RR"}.get(policy, "SCHED_OTHER")


def _niceness(pid: int) -> int | None:
    try:
        return os.getpriority(os.PRIO_PROCESS, pid)
    except OSError:
        return None


def _arrivals(path: Path) -> list[float]:
    try:
        return list(json.loads(path.read_text()).get("arrival_s", []))
    except (OSError, ValueError):
        return []


def _late_p99_ms(arrivals: list[float], start: float, end: float) -> float:
    """99th percentile of how far behind the earliest schedule of the window the steps came, ms
    (a continuous companion of the late share; ignores re-anchoring)."""
    period = 1.0 / EXCHANGE_HZ
    offsets = sorted(t - k * period for k, t in enumerate(arrivals) if start <= t <= end)
    if not offsets:
        return float("nan")
    return 1000.0 * (offsets[int(0.99 * (len(offsets) - 1))] - offsets[0])
