"""One trial of ``bench bus``'s fleet at a size it need not fly in real time, for the ground
side's CPU: N vehicles (EKF, realistic sensors, grouped as ``up`` groups them) with the real
``mavreact dashboard --zenoh`` drawing them on a 100x50 pseudo-terminal, through a ``mavreact
router``; a 10 s window.

    PYTHONPATH=. python tests/tools/fleet_ground_cpu.py 50

Prints ``bus_fleet.fly_fleet``'s JSON line: ``cpu_pct_dashboard`` and ``cpu_pct_router`` (whole
processes, % of one core), the vehicles' per-vehicle CPU and lateness (meaningless beyond what
the machine flies in real time), the vehicles on screen.
"""
from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, ".")

from mavreact.bench.bus import _start_router  # noqa: E402
from mavreact.bench.bus_fleet import fly_fleet  # noqa: E402
from mavreact.processes import stop_groups  # noqa: E402


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 50
    with tempfile.TemporaryDirectory(prefix="fleet-ground-") as tmp:
        router, endpoint = _start_router(Path(tmp))
        try:
            result = fly_fleet(endpoint, Path(tmp) / "fleet", n, 10.0, router.pid)
        finally:
            stop_groups([router], 10.0)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
