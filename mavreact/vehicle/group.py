"""Several vehicles' controllers in one process: one ``select`` for all of them.

Each ``Vehicle`` keeps its own sim link, ground links, parameters, timers and failsafes;
only the wait is shared (``Vehicle.select_lists`` / ``serve_ready``), so a fleet's
controllers wake once for the states that arrived together (the simulator process of a
fleet sends them in one go, ``sitl.fleet_server``) instead of once per vehicle. A vehicle
that stops (``--exit-after``) is closed and the rest fly on; ``stop()`` stops them all.
There is no busy-polling here: that pays for one vehicle at ``--speed max`` only.
"""
from __future__ import annotations

import select

from .vehicle import TIMER_PERIOD_S, Vehicle


class VehicleGroup:
    def __init__(self, vehicles: list[Vehicle]) -> None:
        self.vehicles = list(vehicles)
        self.running = list(vehicles)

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
        for v in self.running:
            v.serve_ready(readable, writable)
        for v in [v for v in self.running if v.stopping]:
            self.running.remove(v)
            v.close()

    def run(self) -> None:
        try:
            while self.running:
                self.run_once()
        finally:
            self.close()

    def close(self) -> None:
        for v in self.vehicles:
            v.close()
