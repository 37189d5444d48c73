"""CPU per vehicle of a fleet's controller (and simulator) processes, in real time.

``python tests/tools/group_cpu.py group N [WINDOW_S]`` from the repository root: one
``sitl --and`` process and one ``controller --and`` process of N vehicles, started as
``mavreact bench bus`` starts a block (``bench/bus_fleet.py``: EKF, realistic seeded sensors, each
vehicle flying a set-point near its spawn point, ``--timing``), but with UDP ground links only
(no bus, no dashboard); after 15 s (the EKF aligned, the vehicles flying) both processes' CPU
(``/proc/PID/stat`` utime + stime) over WINDOW_S (default 15) wall seconds, the slowest vehicle's
control steps per second and the worst vehicle's late share (``bench.fleet_metrics``) in it.
A group that is not in real time (fewer than 250 steps a second) spends less per vehicle than it
needs: read ``us_per_vehicle_step`` then.

``python tests/tools/group_cpu.py up N [WINDOW_S]``: ``mavreact up --vehicles N --no-bus`` (its
vehicles on the ground), after 20 s each controller and simulator child's CPU per vehicle.

Prints one JSON line. Run the same command in another tree (``git archive REV | tar -x -C DIR``)
to compare.
"""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, ".")

from mavreact.bench.fleet_metrics import EXCHANGE_HZ, cpu_s, late_fraction  # noqa: E402
from mavreact.bench.ports import free_instances  # noqa: E402
from mavreact.contract import LOCALHOST, gcs_port  # noqa: E402
from mavreact.processes import spawn, stop_groups, wait_for_line  # noqa: E402

SETTLE_GROUP_S = 15.0
SETTLE_UP_S = 20.0
SPACING_M = 3.0


def group(n: int, window_s: float, tmp: Path) -> dict:
    base = free_instances(n, 2100, 2900)
    sitl = ["-m", "mavreact", "sitl"]
    ctl = ["-m", "mavreact", "controller"]
    timing = [tmp / f"timing{k}.json" for k in range(n)]
    for k in range(n):
        i = base + k
        sitl += (["--and"] if k else []) + ["--instance", str(i), "--speed", "1", "--initial-position",
                                           f"0,{SPACING_M * k:g},0", "--sensors", "realistic", "--seed", str(k)]
        ctl += (["--and"] if k else []) + ["--instance", str(i), "--gcs", f"{LOCALHOST}:{gcs_port(i)}", "--api", "none",
                                          "--fly-setpoint", f"1,{SPACING_M * k + 1:g},-2", "--timing", str(timing[k]),
                                          "--estimator", "ekf"]
    procs = [spawn([sys.executable, *sitl], log=tmp / "sitl.log", append=False)]
    try:
        wait_for_line(procs[0], tmp / "sitl.log", f"instance {base + n - 1} listening")
        procs.append(spawn([sys.executable, *ctl], log=tmp / "controller.log", append=False))
        wait_for_line(procs[1], tmp / "controller.log", f"controller instance {base + n - 1} sysid")
        time.sleep(SETTLE_GROUP_S)
        c0, s0, t0 = cpu_s(procs[1].pid), cpu_s(procs[0].pid), time.perf_counter()
        time.sleep(window_s)
        c1, s1, t1 = cpu_s(procs[1].pid), cpu_s(procs[0].pid), time.perf_counter()
    finally:
        stop_groups(procs)  # the controller writes its timing files as it stops
    rates, lates = [], []
    for path in timing:
        arrivals = json.loads(path.read_text())["arrival_s"]
        rates.append(sum(t0 <= t <= t1 for t in arrivals) / (t1 - t0))
        lates.append(late_fraction(arrivals, t0, t1, EXCHANGE_HZ))
    dt = t1 - t0
    return {"layout": "group", "vehicles": n, "window_s": round(dt, 1),
            "controller_pct_per_vehicle": round(100 * (c1 - c0) / dt / n, 2),
            "sitl_pct_per_vehicle": round(100 * (s1 - s0) / dt / n, 2),
            "us_per_vehicle_step": round(1e6 * (c1 - c0) / (sum(rates) * dt), 1),
            "steps_per_s_min": round(min(rates), 1), "worst_late_fraction": round(max(lates), 4),
            "load_avg_1min": round(os.getloadavg()[0], 2)}


def _children(parent: int, command: str) -> list[tuple[int, int]]:
    """(pid, vehicles) of ``parent``'s ``mavreact COMMAND`` children."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            argv = (d / "cmdline").read_bytes().split(b"\0")
            ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        if ppid == parent and b"mavreact" in argv and command.encode() in argv:
            out.append((int(d.name), argv.count(b"--instance")))
    return out


def up(n: int, window_s: float, tmp: Path) -> dict:
    first = free_instances(n, 2100, 2900)
    proc = spawn([sys.executable, "-m", "mavreact", "up", "--vehicles", str(n), "--no-bus", "--instance", str(first),
                  "--log-dir", str(tmp / "logs")], log=tmp / "up.log", append=False)
    try:
        time.sleep(SETTLE_UP_S)
        kids = {cmd: _children(proc.pid, cmd) for cmd in ("controller", "sitl")}
        c0 = {pid: cpu_s(pid) for pids in kids.values() for pid, _ in pids}
        t0 = time.perf_counter()
        time.sleep(window_s)
        dt = time.perf_counter() - t0
        per = {cmd: [round(100 * (cpu_s(pid) - c0[pid]) / dt / k, 2) for pid, k in pids] for cmd, pids in kids.items()}
    finally:
        stop_groups([proc])
    return {"layout": "up", "vehicles": n, "window_s": round(dt, 1),
            "controller_pct_per_vehicle": per["controller"], "sitl_pct_per_vehicle": per["sitl"],
            "vehicles_per_controller": [k for _, k in kids["controller"]], "load_avg_1min": round(os.getloadavg()[0], 2)}


def main() -> int:
    if len(sys.argv) not in (3, 4) or sys.argv[1] not in ("group", "up") or not sys.argv[2].isdigit():
        print("usage: python tests/tools/group_cpu.py group|up N [WINDOW_S]", file=sys.stderr)
        return 2
    import tempfile
    n, window_s = int(sys.argv[2]), float(sys.argv[3]) if len(sys.argv) == 4 else 15.0
    with tempfile.TemporaryDirectory(prefix="group-cpu-") as d:
        print(json.dumps((group if sys.argv[1] == "group" else up)(n, window_s, Path(d))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
