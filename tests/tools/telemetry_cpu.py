"""CPU of one vehicle's telemetry timers (``Vehicle._timers``), in thread time, over 10 s of wall
time at the timer's 50 Hz, the vehicle flying on an in-process simulator (truth, ideal sensors).

``python tests/tools/telemetry_cpu.py ROUTER_PORT INSTANCE [PROFILE|-] [up|bench]`` from the
repository root: a router on ROUTER_PORT (in this process), the vehicle's bus link (PROFILE: its
``--bus-profile``; ``-`` for a tree without profiles) with a fleet subscriber on it, and its UDP
links as ``up`` makes them (GCS and API, each with its default peer) or as ``bench bus`` does
(``bench``: a GCS link without a peer, no API link). Prints one JSON line: the timers' share of
one core, per tick, and the frames each link sent per second. Run the same command in another
tree (``git archive REV | tar -x -C DIR``) to compare.
"""
from __future__ import annotations

import json
import sys
import threading
import time

sys.path.insert(0, ".")

from mavreact.bus.bus_link import BusLink  # noqa: E402
from mavreact.bus.fleet_link import FleetLink  # noqa: E402
from mavreact.bus.router import run_router  # noqa: E402
from mavreact.vehicle.build import build  # noqa: E402
from mavreact.vehicle.config import LinkConfig, VehicleConfig, default_links  # noqa: E402
from sitl.exchange import Exchange, SitlConfig  # noqa: E402
from sitl.wire import Controls, StateReader  # noqa: E402

SECONDS = 10.0
TICK_S = 0.02  # the vehicle's TIMER_PERIOD_S
STEPS_PER_TICK = 5  # 250 Hz exchanges per 50 Hz tick


def main() -> None:
    port, instance = int(sys.argv[1]), int(sys.argv[2])
    profile = sys.argv[3] if len(sys.argv) > 3 and sys.argv[3] != "-" else None
    layout = sys.argv[4] if len(sys.argv) > 4 else "up"
    stop = threading.Event()
    router = threading.Thread(target=run_router, kwargs=dict(listen=[f"tcp/127.0.0.1:{port}"], stop=stop,
                                                             say=lambda line: None))
    router.start()
    time.sleep(1.0)
    kw = {} if profile is None else {"profile": profile}
    bus = BusLink.connect(1 + instance % 255, endpoint=f"tcp/127.0.0.1:{port}", **kw)
    ground = FleetLink.connect(endpoint=f"tcp/127.0.0.1:{port}")
    links = (tuple(default_links(instance)) if layout == "up"
             else (LinkConfig("gcs", ("127.0.0.1", 18570 + instance), None),))
    v = build(VehicleConfig(instance=instance, sim=("127.0.0.1", 1), links=links, fly_setpoint=(0.0, 0.0, -2.0)),
              extra_links=(bus,))
    ex = Exchange(SitlConfig(sensors="ideal", seed=1, speed=None))
    v.sim.parser = StateReader()
    controls: list = []
    v.sim.send_controls = lambda t, motors, armed, aux=None: controls.append(
        Controls(t, tuple(motors) + (0.0,) * 12, 129 if armed else 0, 1))
    # the in-process simulator stands in for the TCP sim link: the vehicle takes it for connected
    v.sim.__class__ = type("InProcess", (type(v.sim),), {"connected": property(lambda s: True, lambda s, x: None)})

    def run(steps: int) -> None:
        for _ in range(steps):
            v._on_sim_readable(ex.frames)
            ex.answer(controls.pop())
        v.sim.last_rx_wall = v.wall()

    run(250)
    time.sleep(0.3)
    cpu, ticks = 0.0, 0
    tx0 = [lk.stats.tx_frames for lk in v.links]
    end = time.monotonic() + SECONDS
    while time.monotonic() < end:
        start = time.monotonic()
        run(STEPS_PER_TICK)
        c0 = time.thread_time()
        v._timers(time.monotonic())
        cpu += time.thread_time() - c0
        ticks += 1
        while ground.recv():
            pass
        time.sleep(max(0.0, TICK_S - (time.monotonic() - start)))
    tx = [lk.stats.tx_frames - a for lk, a in zip(v.links, tx0)]
    print(json.dumps({"layout": layout, "profile": profile or "(a tree without profiles)",
                      "timer_cpu_pct_of_one_core": round(100.0 * cpu / SECONDS, 2),
                      "timer_us_per_tick": round(1e6 * cpu / ticks, 1), "ticks": ticks,
                      "frames_per_s_by_link": {lk.name: round(n / SECONDS) for lk, n in zip(v.links, tx)}}))
    v.close()
    ground.close()
    stop.set()
    router.join()


if __name__ == "__main__":
    main()
