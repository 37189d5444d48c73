"""CPU per vehicle of a fleet's controller groups (``mavreact controller --and``, as ``up`` and
``bench bus`` split a fleet: ``launcher.vehicle_groups``), over a window of wall time, read
from /proc/PID/stat; optionally a cProfile of one group.

    PYTHONPATH=. python tests/tools/fleet_links_cpu.py --vehicles 10 24 --links up --seconds 15
    PYTHONPATH=. python tests/tools/fleet_links_cpu.py --vehicles 24 --links bench --profile /tmp/g.prof

The fleet: a ``mavreact router``, one ``sitl --and`` per group (``--speed 1``, realistic
sensors), one ``controller --and`` per group on the EKF (``--storage``: each vehicle with its
storage directory and ULog flight logs, as ``up`` runs them) with a bus link (``--zenoh``, the
fleet profile) and its UDP links as ``up`` makes them (``--links up``: GCS link sending to its
default peer 127.0.0.1:14550, API link to 14540+i, nobody listening on either) or as ``bench
bus`` does (``--links bench``: a GCS link without a peer, no API link). Each vehicle hovers
at 2 m (``--fly-setpoint``). After ``--settle`` seconds (default 30: the EKF aligned, every
vehicle in the air), the window. Per fleet size one JSON
line: vehicles, controller CPU per vehicle (% of a core), the simulators' per vehicle, the
router's, and the 1-minute load average. Run it in another tree (``git archive REV | tar -x
-C DIR``) to compare.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent.parent)]
from mavreact.bench.bus import _start_router  # noqa: E402
from mavreact.bench.fleet_metrics import cpu_s  # noqa: E402
from mavreact.bench.ports import free_instances  # noqa: E402
from mavreact.contract import LOCALHOST, gcs_port  # noqa: E402
from mavreact.launcher import pin, vehicle_groups  # noqa: E402
from mavreact.processes import spawn, stop_groups, wait_for_line  # noqa: E402

SPACING_M = 3.0


def trial(n: int, links: str, seconds: float, settle_s: float, profile: str | None, tmp: Path,
          storage: bool = False) -> dict:
    router, endpoint = _start_router(tmp)
    base = free_instances(n, 3000, 3900)
    groups = vehicle_groups(n, "1")
    g = len(groups)
    procs: list[subprocess.Popen] = []
    try:
        for gi, (_, block) in enumerate(groups):
            argv = ["-m", "mavreact", "sitl"]
            for j, k in enumerate(block):
                argv += (["--and"] if j else []) + ["--instance", str(base + k), "--speed", "1",
                                                   "--initial-position", f"0,{SPACING_M * k:g},0",
                                                   "--sensors", "realistic", "--seed", str(k)]
            procs.append(spawn([sys.executable, *argv], log=tmp / f"sitl{gi}.log", append=False))
        for gi, (_, block) in enumerate(groups):
            wait_for_line(procs[gi], tmp / f"sitl{gi}.log", f"instance {base + block[-1]} listening")
        for gi, (_, block) in enumerate(groups):
            argv = ["-m", "mavreact", "controller"]
            if profile is not None and gi == 0:
                argv = ["-m", "cProfile", "-o", profile, *argv]
            for j, k in enumerate(block):
                i = base + k
                argv += (["--and"] if j else []) + ["--instance", str(i), "--zenoh", endpoint,
                                                   "--fly-setpoint", f"1,{SPACING_M * k + 1:g},-2",
                                                   "--estimator", "ekf"]
                if links == "bench":
                    argv += ["--gcs", f"{LOCALHOST}:{gcs_port(i)}", "--api", "none"]
                if storage:  # as up gives each vehicle: its storage, and the ULog flight logs beside it
                    argv += ["--storage", str(tmp / "storage" / f"vehicle-{i}")]
            procs.append(spawn([sys.executable, *argv], log=tmp / f"controller{gi}.log", append=False))
        for gi, (_, block) in enumerate(groups):
            wait_for_line(procs[g + gi], tmp / f"controller{gi}.log", f"controller instance {base + block[-1]} sysid")
        for gi, (cpu, _) in enumerate(groups):
            if cpu is not None:
                pin(procs[gi].pid, cpu)
                pin(procs[g + gi].pid, cpu)
        time.sleep(settle_s)
        watched = [p.pid for p in procs] + [router.pid]
        cpu0 = [cpu_s(pid) for pid in watched]
        time.sleep(seconds)
        cpu = [cpu_s(pid) - c0 for pid, c0 in zip(watched, cpu0)]
        load = os.getloadavg()[0]
    finally:
        stop_groups(procs[g:], 20.0)  # the controllers first (a profiled one writes its file at exit)
        stop_groups(procs[:g], 10.0)
        stop_groups([router], 10.0)
    pct = 100.0 / seconds
    return {"vehicles": n, "links": links, "storage": storage, "groups": g, "seconds": seconds,
            "cpu_pct_controller_per_vehicle": round(pct * sum(cpu[g:2 * g]) / n, 2),
            "cpu_pct_sitl_per_vehicle": round(pct * sum(cpu[:g]) / n, 2),
            "cpu_pct_router": round(pct * cpu[-1], 2), "load_avg_1min": round(load, 2)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--vehicles", type=int, nargs="+", default=[10, 24])
    p.add_argument("--links", choices=("up", "bench"), default="up")
    p.add_argument("--seconds", type=float, default=15.0)
    p.add_argument("--settle", type=float, default=30.0,
                   help="seconds after the last controller is up (the EKF aligns, the vehicles climb to 2 m)")
    p.add_argument("--profile", default=None, help="cProfile the first controller group into this file")
    p.add_argument("--storage", action="store_true",
                   help="each vehicle with its --storage directory (and ULog flight logs), as up runs them")
    args = p.parse_args()
    for n in args.vehicles:
        with tempfile.TemporaryDirectory(prefix="group-cpu-") as tmp:
            print(json.dumps(trial(n, args.links, args.seconds, args.settle, args.profile, Path(tmp), args.storage)),
                  flush=True)


if __name__ == "__main__":
    main()
