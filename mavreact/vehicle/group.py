"""Several vehicles' controllers in one process: one ``select`` for all of them.

Each ``Vehicle`` keeps its own sim link, ground links, parameters, timers and failsafes;
only the wait is shared (``Vehicle.select_lists`` / ``serve_ready``), so a fleet's
controllers wake once for the states that arrived together (the simulator process of a
fleet sends them in one go, ``sitl.fleet_server``) instead of once per vehicle. A vehicle
that stops (``--exit-after``) is closed and the rest fly on; ``stop()`` stops them all.
Within a wake-up the control steps come first, then the estimators' deferred covariance work
(``catch_up``), a long stretch of one vehicle's ground work is followed by a look for states
that arrived meanwhile, and the vehicles' wall-clock timers start staggered over ``STAGGER_S``,
so that their telemetry keeps a phase of its own: vehicles started together would otherwise
send their 1 Hz streams (HEARTBEAT, SYS_STATUS, ...) in the same wake-up every second, a burst
of several milliseconds that made most of a fleet's late control steps (docs/performance.md).

The carrier rule (``simlink.carrier``, docs/design.md): while the simulator carries, every
connection's frames are demultiplexed by sysid to their vehicle, and a wake-up's controls go
out in one ``sendall`` on the carrier connection (the first connected vehicle's own).
``carrier``: "on" carries, "off" never (one connection per vehicle, as before the rule);
"auto" (the default) is "on" when the simulator of this installation carries (its client API,
``sitl.wire``, has the routed reader ``StateReader.feed_routed`` its side of the rule reads
with), else "off". A simulator cannot be probed for it: by the rule a vehicle's frames follow
its most recent frame, and its controls, which must go on its own connection until the
simulator is known to carry, always come after a probe.
There is no busy-polling here: that pays for one vehicle at ``--speed max`` only.
"""
from __future__ import annotations

import logging
import select
import time

from sitl.busypoll import settle_gc
from sitl.wire import StateReader

from .simlink.carrier import Demux
from .vehicle import FLOODED_POLL_S, TIMER_PERIOD_S, Vehicle

log = logging.getLogger(__name__)

GROUND_SLICE_S = 0.0005  # ground work longer than this is followed by a look at the sim links
CARRIER_MODES = ("auto", "on", "off")
# the wait list (every vehicle's ``select_lists``) is rebuilt at once when a sim link's socket
# changes, and this often for the ground links' part (their peers' sockets, a flood)
WAIT_REFRESH_S = TIMER_PERIOD_S
STAGGER_S = 1.0  # the period of the slowest telemetry PX4 streams by default (HEARTBEAT, SYS_STATUS: 1 Hz)


def simulator_carries() -> bool:
    """Does this installation's simulator carry several vehicles' frames on one connection?"""
    return hasattr(StateReader, "feed_routed")


class VehicleGroup:
    def __init__(self, vehicles: list[Vehicle], carrier: str = "auto", clock=time.monotonic) -> None:
        if carrier not in CARRIER_MODES:
            raise ValueError(f"carrier must be one of {CARRIER_MODES}, got {carrier!r}")
        self.vehicles = list(vehicles)
        self.running = list(vehicles)
        self.by_sysid = {v.sysid: v for v in self.vehicles}
        self.clock = clock
        self.carrier_mode = carrier
        self.carrying = False
        self._held: list[bytes] = []  # this wake-up's controls, while carrying
        self._demux: dict[int, tuple[int, Demux]] = {}  # sysid -> (its connection's count, its Demux)
        self._stepped: list[Vehicle] = []
        # the wait list, as file descriptors (``_wait_lists``)
        self._refresh_at = -1.0
        self._rfds: list[int] = []
        self._wfds: list[int] = []
        self._fdmap: dict[int, object] = {}
        self._sim_changes: list[int] = []
        self._sim_fds: dict[int, object] = {}
        self._flooded: list[Vehicle] = []
        # the ground part of the wait list: each waited-on ground object's vehicle, and the vehicles
        # whose ground work runs at every wake-up (a link without a descriptor, a flooded link)
        self._ground_owner: dict[object, Vehicle] = {}
        self._ground_always: set[Vehicle] = set()
        for k, v in enumerate(self.vehicles):  # each vehicle's telemetry at its own phase of the second
            v.delay_timers(k * STAGGER_S / len(self.vehicles))
            v.catch_up_later = True
        if carrier == "on" or (carrier == "auto" and simulator_carries()):
            self._start_carrying()

    def stop(self, *_args) -> None:
        for v in self.running:
            v.stop()

    # ------------------------------------------------------------------ the carrier rule
    def carrier(self) -> Vehicle | None:
        """The vehicle whose own connection carries the group's controls: the first connected."""
        for v in self.running:
            if v.sim.connected:
                return v
        return None

    def _start_carrying(self) -> None:
        self.carrying = True
        for v in self.vehicles:
            v.sim.held = self._held
        log.info("sim link carrier on: %d vehicles' controls in one sendall", len(self.vehicles))

    def _flush(self) -> None:
        """The wake-up's controls in one ``sendall`` on the carrier connection."""
        held = self._held
        if not held:
            return
        frames = b"".join(held)
        held.clear()
        carrier = self.carrier()
        if carrier is not None:
            carrier.sim.send_frames(frames)

    def _read_carried(self, v: Vehicle) -> None:
        """What ``v``'s own connection brought, each sysid's frames to its vehicle."""
        sim = v.sim
        try:
            data = sim.sock.recv(65536)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            data = b""
        if not data:  # closed: the vehicle's own lost-link rule
            self._demux.pop(v.sysid, None)
            v._on_sim_readable(b"")
            self._stepped.append(v)
            return
        entry = self._demux.get(v.sysid)
        if entry is None or entry[0] != sim.connects:  # a new connection: nothing of the old one's bytes
            entry = self._demux[v.sysid] = (sim.connects, Demux(v.sysid))
        for sysid, chunk in entry[1].split(data):
            target = self.by_sysid.get(sysid, v)  # a sysid of no vehicle of ours: its connection's own
            if target is not v and (target.stopping or target not in self.running):
                continue
            target._on_sim_readable(chunk)
            self._stepped.append(target)

    # ------------------------------------------------------------------ the loop
    def _wait_lists(self, max_wait_s: float) -> tuple[list, list, float]:
        """What to wait for, as file descriptors: every vehicle's ``select_lists``, rebuilt when
        a sim link's socket changed or ``WAIT_REFRESH_S`` has passed, else the last ones with a
        timeout computed afresh (the vehicles' timers, a flooded link's poll)."""
        now = time.perf_counter()
        running = self.running
        stale = now >= self._refresh_at or len(self._sim_changes) != len(running)
        if not stale:
            for v, c in zip(running, self._sim_changes):
                sim = v.sim
                if sim.sock is None:
                    sim.poll_connect()
                if sim.changes != c:
                    stale = True
                    break
        if stale:
            return self._rebuild(max_wait_s, now)
        timeout = max_wait_s
        for v in running:
            t = v.next_timer_s - v.wall()
            if t < timeout:
                timeout = t
        for v in self._flooded:
            t = v._next_flood_poll + FLOODED_POLL_S - now
            if t < timeout:
                timeout = t
        return self._rfds, self._wfds, max(0.0, timeout)

    def _rebuild(self, max_wait_s: float, now: float) -> tuple[list, list, float]:
        rfds, wfds, fdmap, timeout = [], [], {}, max_wait_s
        flooded, sim_fds, owner, always = [], {}, {}, set()
        for v in self.running:
            r, w, t = v.select_lists(max_wait_s)
            sim = v.sim
            for objs, fds in ((r, rfds), (w, wfds)):
                for obj in objs:
                    fd = obj.fileno()
                    if fd is not None and fd >= 0:
                        fds.append(fd)
                        fdmap[fd] = obj
                        if obj is not sim:
                            owner[obj] = v
            timeout = min(timeout, t)
            if sim.connected and sim in r:
                sim_fds[sim.fileno()] = sim
            if any(lk.flooded(now) for lk in v.links):
                flooded.append(v)
                always.add(v)
            if any(lk.fileno() is None for lk in v.links):
                always.add(v)
        self._rfds, self._wfds, self._fdmap, self._flooded = rfds, wfds, fdmap, flooded
        self._ground_owner, self._ground_always = owner, always
        self._sim_changes = [v.sim.changes for v in self.running]
        self._sim_fds = sim_fds
        self._refresh_at = now + WAIT_REFRESH_S
        return rfds, wfds, timeout

    def run_once(self, max_wait_s: float = TIMER_PERIOD_S) -> None:
        rfds, wfds, timeout = self._wait_lists(max_wait_s)
        try:
            r, w, _ = select.select(rfds, wfds, [], timeout)
        except InterruptedError:
            return
        except (OSError, ValueError):  # a descriptor closed since the list was made: make it again
            self._refresh_at = -1.0
            return
        fdmap = self._fdmap
        readable = {fdmap[fd] for fd in r}
        writable = {fdmap[fd] for fd in w} if w else ()
        self._serve_sims(readable, writable)  # control steps first: they are what runs against a deadline
        owner = self._ground_owner
        ready = {owner[obj] for obj in readable if obj in owner}
        always = self._ground_always
        for v in self.running:
            # a vehicle with no ground input, no flooded or descriptor-less link and no timer due
            # has no ground work in this wake-up (``Vehicle.serve_ground`` would find none)
            if v not in ready and v not in always and v.wall() < v.next_timer_s:
                continue
            t0 = time.perf_counter()
            v.serve_ground(readable)
            if time.perf_counter() - t0 > GROUND_SLICE_S:
                self._pending_states()
        for v in [v for v in self.running if v.stopping]:
            self.running.remove(v)
            v.close()
            self._refresh_at = -1.0

    def _serve_sims(self, readable, writable) -> bool:
        """Connection progress and states (control steps) of every vehicle, the controls out,
        then the estimators' deferred work. True when a vehicle stepped."""
        stepped = self._stepped
        for v in self.running:
            sim = v.sim
            if sim in writable:
                sim.finish_connect()
            if sim in readable:
                if self.carrying:
                    self._read_carried(v)
                else:
                    v._on_sim_readable()
                    stepped.append(v)
        self._flush()
        if not stepped:
            return False
        done = set()
        for v in stepped:
            if v not in done:
                done.add(v)
                v.estimator.catch_up()
        stepped.clear()
        return True

    def _pending_states(self) -> None:
        """Control steps for states that arrived while a vehicle did its ground work."""
        if all(v.sim.changes == c for v, c in zip(self.running, self._sim_changes)):
            sims = self._sim_fds  # the wait list's, still current
            try:
                ready = {sims[fd] for fd in select.select(list(sims), [], [], 0.0)[0]} if sims else ()
            except InterruptedError:
                return
        else:
            objs = [v.sim for v in self.running if v.sim.connected and v.sim.fileno() is not None]
            try:
                ready = set(select.select(objs, [], [], 0.0)[0]) if objs else ()
            except InterruptedError:
                return
        if ready:
            self._serve_sims(ready, ())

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
