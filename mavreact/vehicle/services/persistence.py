"""The vehicle's use of its storage (``storage.VehicleStorage``): restore at start, save on change,
take a flight back after an in-air restart.

**At start** (``restore``): every stored mission type is loaded into its store (through the
store's own checks), the current item is set, and the signing clock and replay table are
restored: the clock at least the last stored timestamp plus the wall time since, and every
stream's last timestamp, so a signed frame captured before the restart is a replay after it.
The telemetry peers each UDP link had admitted come back too, each with the age it had (so a
peer not heard for ``PEER_TTL_S`` is gone, as it would be without the restart): a ground
station hears the restart's STATUSTEXT without sending a HEARTBEAT first. A stored peer was
admitted by the vehicle's own rule (a HEARTBEAT, with signing on a validly signed frame), and
being a peer only receives telemetry: with signing on its writes are still checked frame by
frame. Storage written by a version without peers restores none.
If the vehicle was armed and in the air, an EKF is told so: it starts from its first samples
(``mavreact.estimation.in_air``) rather than wait for rest with the motors off, or, when the
stored estimate (``estimate.json``) is fresh at its first sample, from that estimate
(``mavreact.estimation.stored``: no reset onto the first GPS fix, so no jump).

**On change** (``Persistence.tick``, every 20 ms timer tick, and ``signed_write`` at once after a
signed write was accepted): ``state.json`` when home, the current item, the mode, armed / in
the air change, and once a second besides (sim time, the signing table); ``missions.json`` when
a store's generation moves. The storage's writer thread does the writing, so the control loop
never waits for a disk. A failed write (full disk) is counted and said once in a STATUSTEXT;
the vehicle flies on. ``estimate.json`` while armed, every ``stored.SAVE_SIM_S`` of sim time (at most
every ``stored.SAVE_MIN_WALL_S`` of wall time).

**In-air restart** (``resume_in_air``, at the first state; until then, ``RESUME_HOLD_S`` at most, the
telemetry waits, ``holding_telemetry``, so the restart is never heard as a vehicle booting on the
ground): a controller restarted under a
vehicle in the air, whose storage says it was armed and flying less than ``RESUME_WINDOW_S`` of
sim time before (lockstep: the simulator waited), takes it back with the original home:
- MISSION: resumes the mission at the stored current item, as PX4's navigator resumes a
  mission after an in-air restart (it flies from where it is to that item);
- RETURN and LAND: start again from where it is, towards the original home;
- any other mode (hold, takeoff, offboard, orbit, follow, stick modes): holds where it is and says
  why (their set-points or their sticks did not survive the restart, so hold is the safe choice).
"""
from __future__ import annotations

import time

from mavreact.protocol.modes import FlightMode
from mavreact.vehicle.services.dataman import MAX_STREAMS, StoredState, VehicleStorage, restored_signing_latest

RESUME_WINDOW_S = 60.0  # sim seconds between the stored state and the first state after a restart
RESUME_HOLD_S = 5.0  # wall s the telemetry waits for the first state when the storage says flying
PERIODIC_SAVE_S = 1.0  # state.json at least this often (wall s) while flying: sim time, signing table


class Persistence:
    def __init__(self, vehicle, storage: VehicleStorage) -> None:
        self.v = vehicle
        self.storage = storage
        self.stored: StoredState | None = None  # what was written last
        self.restored: StoredState | None = None  # what was found at start
        self._generations = None
        self._key = None
        self._next_periodic = 0.0
        self._failure_reported = False
        self._hold_until = -1.0  # wall s: the telemetry waits for the first state until then (holding_telemetry)
        self._estimate_due = (-1, -1.0)  # (sim us, wall s) from which the next estimate is stored

    # ------------------------------------------------------------------ start
    def restore(self) -> list[str]:
        """Load what the storage holds into the vehicle; returns what it says about it."""
        v, st = self.v, self.storage
        notes = []
        for mission_type, items in st.load_missions().items():
            store = v.mission.stores.get(mission_type)
            if store is None or not items:
                continue
            verdict = store.load(items)
            if not verdict.ok:
                st.problems.append(f"stored {len(items)} items of mission type {mission_type} refused: {verdict}")
            else:
                notes.append(f"{len(items)} items of type {mission_type}")
        v.mission._on_new_mission()  # the service sees the loaded mission (state, current item)
        self.stored = self.restored = stored = st.load_state()
        if stored is not None and stored.armed and stored.in_air:
            self._hold_until = v.wall() + RESUME_HOLD_S
        start_in_air = getattr(v.estimator, "start_in_air", None)
        if stored is not None and stored.armed and stored.in_air and start_in_air is not None:
            start_in_air(stored.t_s, RESUME_WINDOW_S)  # the EKF starts from its first samples (estimation.in_air)
            estimate = st.load_estimate()
            if estimate is not None:  # or from its stored estimate, if fresh then (estimation.stored)
                v.estimator.start_from_stored(estimate)
        if stored is not None:
            if 0 <= stored.current_seq < v.mission.store.count:
                v.mission.start_from(stored.current_seq)
            if v.signing is not None:
                latest = restored_signing_latest(stored)
                v.signing.latest = max(v.signing.latest, latest)
                for link_id, sysid, compid, ts in stored.signing_streams:
                    v.signing.streams[(link_id, sysid, compid)] = ts
                for lk in v.links:
                    signing = getattr(lk.encoder, "signing", None)
                    if signing is not None and signing.sign_outgoing:
                        signing.timestamp = max(signing.timestamp, latest)
            restore_peers(v.links, stored.peers)
        self._generations = self._store_generations()
        return st.problems + (["restored " + ", ".join(notes)] if notes else [])

    def holding_telemetry(self, wall_s: float) -> bool:
        """Restarted under a vehicle the storage says is flying: no telemetry until the first
        state has taken the flight back (``resume_in_air``), ``RESUME_HOLD_S`` at most, so a
        ground station never hears "booting, disarmed, on the ground" from a flying vehicle."""
        if self._hold_until < 0.0:
            return False
        if self.v._ever_state or wall_s >= self._hold_until:
            self._hold_until = -1.0
            return False
        return True

    # ------------------------------------------------------------------ the first state
    def _say(self, text: str) -> None:
        """A STATUSTEXT, and the same line in the controller's log (right after a restart the
        ground stations may not be back in the telemetry list yet)."""
        self.v.statustext(text, 4)
        print(f"controller instance {self.v.instance}: {text}", flush=True)

    def resume_in_air(self, state) -> None:
        """At the first state, after ``Autopilot.on_first_state`` (see the module doc)."""
        s, ap = self.restored, self.v.autopilot
        if s is None or not (s.armed and s.in_air and s.home_ned_m is not None):
            return
        if not 0.0 <= state.t_s - s.t_s <= RESUME_WINDOW_S:
            if ap.in_air:
                self._say(f"in the air after a restart, but the stored flight is of another simulation "
                          f"(sim time {s.t_s:.1f} s, now {state.t_s:.1f} s): holding")
            return
        if not ap.in_air:  # the same flight (sim time went on from the stored one): the storage says flying
            ap.take_over_in_air()
        ap.home_ned_m = tuple(s.home_ned_m)
        mode = FlightMode.__members__.get(s.mode)
        mission = self.v.mission
        if mode is FlightMode.MISSION and mission is not None and mission.store.count:
            mission.start_from(s.current_seq)
            ap.set_mode(FlightMode.MISSION, self.v.wall())
            self._say(f"restarted in the air: resuming the mission at item {s.current_seq}")
        elif mode is FlightMode.RETURN:
            ap.return_to_launch()
            self._say("restarted in the air: returning to the original home")
        elif mode is FlightMode.LAND:
            ap.land()
            self._say("restarted in the air: landing")
        elif mode is not None and mode is not FlightMode.HOLD:
            self._say(f"restarted in the air in {mode.label}: holding (its set-points did not survive "
                      "the restart)")
        else:
            self._say("restarted in the air: holding, original home kept")
        if getattr(self.v.estimator, "started_from_store", False):
            print(f"controller instance {self.v.instance}: the EKF started from its stored estimate", flush=True)

    # ------------------------------------------------------------------ saving
    def _store_generations(self):
        return tuple(s.generation for s in self.v.mission.stores.by_type.values())

    def snapshot(self) -> StoredState:
        v, ap = self.v, self.v.autopilot
        sig = v.signing
        streams, latest = (), 0
        if sig is not None:
            recent = sorted(sig.streams.items(), key=lambda kv: kv[1])[-MAX_STREAMS:]
            streams = tuple((k[0], k[1], k[2], ts) for k, ts in recent)
            latest = sig.latest
        home = ap.home_ned_m
        return StoredState(tuple(home) if home is not None else None,
                           v.mission.current_seq if v.mission is not None else 0, ap.mode.name, ap.armed,
                           ap.in_air, ap.t_s, latest, streams, time.time(), peers_snapshot(v.links))

    def tick(self, wall_s: float) -> None:
        if not self.v._ever_state:
            return  # nothing flown yet: what the storage holds stays until the first state
        gens = self._store_generations()
        if gens != self._generations:
            stores = self.v.mission.stores
            self._ok(self.storage.save_missions({t: list(s.items) for t, s in stores.by_type.items()}))
            self._generations = gens
        ap, mission = self.v.autopilot, self.v.mission
        key = (ap.home_ned_m, mission.current_seq if mission is not None else 0, ap.mode, ap.armed, ap.in_air)
        if key != self._key or wall_s >= self._next_periodic:
            self._key = key
            self._next_periodic = wall_s + PERIODIC_SAVE_S
            self._save()
        if ap.armed:
            self._save_estimate(wall_s)

    def _save_estimate(self, wall_s: float) -> None:
        """The EKF's estimate, every ``SAVE_SIM_S`` of sim time, ``SAVE_MIN_WALL_S`` of wall time apart."""
        from mavreact.estimation.stored import SAVE_MIN_WALL_S, SAVE_SIM_S
        take = getattr(self.v.estimator, "stored_estimate", None)
        due_us, due_wall = self._estimate_due
        if take is None or wall_s < due_wall:
            return
        last = getattr(self.v.estimator, "_last_imu_us", None)
        if last is None or 0 < due_us - last <= SAVE_SIM_S * 1e6:  # not yet (further: sim time went back)
            return
        estimate = take(time.time())
        if estimate is None:
            return
        self._estimate_due = (estimate.t_us + int(SAVE_SIM_S * 1e6), wall_s + SAVE_MIN_WALL_S)
        self._ok(self.storage.save_estimate(estimate))

    def signed_write(self) -> None:
        """A signed write was accepted: its timestamp goes to the storage before it acts."""
        if self.v._ever_state:
            self._save()
        else:  # before the first state only the signing table moves: keep the stored flight
            import dataclasses
            base = self.stored or StoredState()
            state = self.snapshot()
            merged = dataclasses.replace(base, signing_latest=state.signing_latest,
                                         signing_streams=state.signing_streams, wall_s=state.wall_s,
                                         peers=state.peers)
            if self._ok(self.storage.save_state(merged)):
                self.stored = merged

    def close(self) -> None:
        self.signed_write()
        self.storage.flush()

    def _save(self) -> None:
        state = self.snapshot()
        if self._ok(self.storage.save_state(state)):
            self.stored = state

    def _ok(self, written: bool) -> bool:
        if not written and not self._failure_reported:
            self._failure_reported = True
            why = "; ".join(f"{p.name}: {e}" for p, e in self.storage.writer.failing.items()) or "disk full or read-only"
            self.v.statustext(f"storage {self.storage.dir}: cannot write ({why}); flying on without saving", 3)
        return written


def peers_snapshot(links, wall_s: float | None = None) -> tuple:
    """The admitted telemetry peers of every link that keeps them, as ``StoredState.peers``."""
    wall = time.time() if wall_s is None else wall_s
    out = []
    for lk in links:
        peers = getattr(lk, "peers", None)
        if not peers:
            continue
        now = lk.clock()
        out += [(lk.name, host, port, wall - (now - t)) for (host, port), t in peers.items()]
    return tuple(out)


def restore_peers(links, stored_peers, wall_s: float | None = None) -> int:
    """Admit the stored peers again on the link of the same name, each with the age it had
    (a peer older than ``PEER_TTL_S`` is not restored); returns how many came back."""
    from mavreact.vehicle.link.transport import MAX_PEERS, PEER_TTL_S
    wall = time.time() if wall_s is None else wall_s
    by_name = {lk.name: lk for lk in links if getattr(lk, "peers", None) is not None}
    restored = 0
    for name, host, port, heard in sorted(stored_peers, key=lambda p: p[3]):
        lk = by_name.get(name)
        age = wall - heard
        if lk is None or not 0.0 <= age <= PEER_TTL_S or not 0 < port < 65536:
            continue
        if (host, port) not in lk.peers and len(lk.peers) >= MAX_PEERS:
            continue
        lk.admit((host, port), heard_s=lk.clock() - age)
        restored += 1
    return restored
