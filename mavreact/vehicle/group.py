"""Several vehicles' controllers in one process: one ``select`` for all of them.

Each ``Vehicle`` keeps its own sim link, ground links, parameters, timers and failsafes;
only the wait is shared (``Vehicle.select_lists`` / ``serve_ready``), so a fleet's
controllers wake once for the states that arrived together (the simulator process of a
fleet sends them in one go, ``sitl.fleet_server``) instead of once per vehicle. A vehicle
that stops (``--exit-after``) is closed and the rest fly on; ``stop()`` stops them all.
Within a wake-up the control steps come first, a long stretch of one vehicle's ground work is
followed by a look for states that arrived meanwhile, and the vehicles' telemetry timers are
staggered over the timer period so that their bursts do not coincide.
There is no busy-polling here: that pays for one vehicle at ``--speed max`` only.
"""
from __future__ import annotations

import select
import time

from sitl.busypoll import settle_gc

from .vehicle import TIMER_PERIOD_S, Vehicle

GROUND_SLICE_S = 0.0005  # ground work longer than this is followed by a look at the sim links


class VehicleGroup:
    def __init__(self, vehicles: list[Vehicle]) -> None:
        self.vehicles = list(vehicles)
        self.running = list(vehicles)
        for k, v in enumerate(self.vehicles):  # stagger the telemetry bursts over the timer period
            v.delay_timers(k * TIMER_PERIOD_S / len(self.vehicles))

    def stop(self, *_args) -> None:
        for v in self.running:
            v.stop()

    def run_once(self, max_wait_s: float = TIMER_PERIOD_S) -> None:
        rlist, wlist, timeout = [], [], max_wait_s
        for v in self.running:
            r, w, t = v.select_lists(max_wait_s)
            rlist += r
            wlist += w
            timeout = min(timeout, t)
        try:
            readable, writable, _ = select.select(rlist, wlist, [], timeout)
        except InterruptedError:
            return
        readable, writable = set(readable), set(writable)
        for v in self.running:  # control steps first: they are what runs against a deadline
            v.serve_sim(readable, writable)
        for v in self.running:
            t0 = time.perf_counter()
            v.serve_ground(readable)
            if time.perf_counter() - t0 > GROUND_SLICE_S:
                self._pending_states()
        for v in [v for v in self.running if v.stopping]:
            self.running.remove(v)
            v.close()

    def _pending_states(self) -> None:
        """Control steps for states that arrived while a vehicle did its ground work."""
        sims = [v.sim for v in self.running if v.sim.connected and v.sim.fileno() is not None]
        try:
            ready = set(select.select(sims, [], [], 0.0)[0]) if sims else ()
        except InterruptedError:
            return
        for v in self.running:
            if v.sim in ready:
                v.serve_sim(ready, ())

    def run(self) -> None:
        settle_gc()
        try:
            while self.running:
                self.run_once()
        finally:
            self.close()

    def close(self) -> None:
        for v in self.vehicles:
            v.close()
