"""What ``up``'s storage and flight logs (``--storage``: state, missions, the EKF's estimate at
5 Hz of sim time while armed, ULog logs) cost a flying vehicle per control step: one vehicle on
the EKF on an in-process simulator (realistic sensors), taking off to 2 m, then 10 s of sim time
measured in process CPU time (the writer thread included), without and with storage, twice.

    PYTHONPATH=. python tests/tools/storage_cpu.py

Prints one JSON line: µs per control step (simulator included) each way, and the difference.
"""
from __future__ import annotations

import json
import sys
import tempfile
import time

sys.path.insert(0, ".")

from mavreact.vehicle.build import build  # noqa: E402
from mavreact.vehicle.config import VehicleConfig  # noqa: E402
from sitl.exchange import Exchange, SitlConfig  # noqa: E402
from sitl.wire import Controls, StateReader  # noqa: E402


def flight(storage: str | None) -> float:
    v = build(VehicleConfig(instance=11, sim=("127.0.0.1", 1), estimator="ekf", storage_dir=storage,
                            fly_setpoint=(0.0, 0.0, -2.0)))
    ex = Exchange(SitlConfig(sensors="realistic", seed=1, speed=None))
    v.sim.parser = StateReader()
    out: list = []
    v.sim.send_controls = lambda t, motors, armed, aux=None: out.append(
        Controls(t, tuple(motors) + (0.0,) * 12, 129 if armed else 0, 1))
    v.sim.__class__ = type("InProcess", (type(v.sim),), {"connected": property(lambda s: True, lambda s, x: None)})
    wall = [1000.0]
    v.wall = lambda: wall[0]

    def step(n: int) -> None:
        for k in range(n):
            v._on_sim_readable(ex.frames)
            ex.answer(out.pop())
            v.sim.last_rx_wall = wall[0]
            if k % 5 == 4:  # the 50 Hz timers, on a wall clock that follows sim time
                wall[0] += 0.02
                v._timers(wall[0])

    step(250 * 25)  # the EKF aligns, the vehicle takes off
    assert v.autopilot.armed and v.autopilot.in_air
    c0 = time.process_time()
    step(250 * 10)
    cpu = time.process_time() - c0
    v.close()
    return 1e6 * cpu / 2500


def main() -> None:
    tmp = tempfile.mkdtemp(prefix="storage-cpu-")
    without = [flight(None), flight(None)]
    with_ = [flight(f"{tmp}/a"), flight(f"{tmp}/b")]
    print(json.dumps({"us_per_step_without_storage": [round(x, 1) for x in without],
                      "us_per_step_with_storage": [round(x, 1) for x in with_],
                      "difference_us": round(sum(with_) / 2 - sum(without) / 2, 1)}))


if __name__ == "__main__":
    main()
