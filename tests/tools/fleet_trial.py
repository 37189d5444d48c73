"""One fixed-size fleet trial of ``mavreact bench bus`` (``bench.bus_fleet.fly_fleet``), for
side-by-side comparisons that a bisection's noise would hide.

``python tests/tools/fleet_trial.py N [REALTIME]`` from a tree's root: a router of its own, then
N vehicles as ``up`` flies them (EKF, realistic sensors, the dashboard open over the bus) for a
5 s window; prints one JSON line: the worst vehicle's late share and ``late_ms_p99``, the
simulator's and controller's CPU per vehicle, the dashboard's, the vehicles' scheduling policy
and the load. ``REALTIME`` 0 leaves the pairs at the ordinary policy (``bench bus
--no-realtime``; default 1). In a tree older than the option, the pairs are ordinary and the
policy is null. Alternate trees trial by trial, e.g.::

    for n in 24 30 36; do for t in /tmp/old .; do (cd $t && python /path/to/fleet_trial.py $n); done; done
"""
from __future__ import annotations

import inspect
import json
import os
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, os.getcwd())

from mavreact.bench import bus, bus_fleet  # noqa: E402
from mavreact.processes import stop_groups  # noqa: E402


def main(argv: list[str]) -> int:
    if not argv or not argv[0].isdigit():
        print("usage: fleet_trial.py VEHICLES [REALTIME 0|1]", file=sys.stderr)
        return 2
    n = int(argv[0])
    realtime = argv[1] != "0" if len(argv) > 1 else True
    with tempfile.TemporaryDirectory() as tmp:
        router, endpoint = bus._start_router(Path(tmp))
        try:
            known = inspect.signature(bus_fleet.fly_fleet).parameters
            kw = {"realtime": realtime} if "realtime" in known else {}
            res = bus_fleet.fly_fleet(endpoint, Path(tmp) / "fleet", n, 5.0, router.pid, **kw)
        finally:
            stop_groups([router], 10.0)
    print(json.dumps({"vehicles": n, "worst_late_fraction": res["worst_late_fraction"],
                      "late_ms_p99": res["late_ms_p99"], "sitl_pct": res["cpu_pct_sitl_per_vehicle"],
                      "controller_pct": res["cpu_pct_controller_per_vehicle"],
                      "dashboard_pct": res["cpu_pct_dashboard"], "policy": res.get("vehicle_policy"),
                      "load": res["load_avg_1min"]}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
