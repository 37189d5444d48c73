"""``mavreact fly``'s engine: start the vehicles, upload, start, arm, watch, stop, report.

``fly(plan)`` runs one flight from a checked ``FlyPlan`` and returns a ``FlightResult``:

1. make sure a zenoh router serves the bus (``ensure_router``: one that answers at the endpoint
   is used and left alone, else one is started, log ``OUT/logs/router.log``, and stopped at
   the end); start the simulators (``--truth-csv``) and the controllers (``--law-csv``; a
   client of the router, ``--zenoh E``, and ``--signing-key`` if given; one process pair per
   CPU at most, each serving a block of the vehicles), each in its own process group
   (``mavreact.launcher.Launcher``), logs in ``OUT/logs/``; ``--no-bus``: no router;
2. open one ground connection per vehicle on UDP (its GCS port; with or without the bus, so
   the tlog holds all of fly's own traffic), signed with the key if given; every frame both
   ways goes into ``OUT/flight.tlog`` and every frame received into the progress monitor;
3. wait until each vehicle is ready (heartbeat and a position: the sim link runs);
4. upload the mission, download it back (``mission.waypoints`` = the mission as flown),
   start it (mission mode), arm (the vehicle takes off at once, so the pre-flight
   auto-disarm never races the start); at ``--speed max`` with one vehicle all of it while
   the simulator holds at fixed sim times (its gate, ``fly.gate``: the same flight whatever
   the machine's load), the ``--fault``s too;
5. watch (the dashboard, or plain lines) until ``progress`` says complete or failed, a
   process dies, or ``q`` / Ctrl-C / SIGTERM;
6. stop every process (SIGTERM to the groups: the simulators finish ``truth.csv``, the
   controllers ``law.csv``; the
   router, if fly started it, last, on every exit path), close the tlog, write the report (figures, ``summary.json``) of each vehicle.

Failures raise ``FlightFailed`` inside; they end in a result, never in a traceback.
"""
from __future__ import annotations

import math
import os
import signal
import sys
import time
from contextlib import ExitStack
from pathlib import Path
from typing import TextIO

from mavreact.contract import GCS_SYSID
from mavreact.errors import OperationFailed, UserError

from .fleet import VehicleSpec, controller_argv, plan_vehicles, sitl_argv
from .gate import FIRST_HOLD_S, GateClient, next_quantum
from .interrupts import Interrupted, StopSignals
from .options import FlyPlan
from .progress import FleetProgress, MissionProgress, State
from .summary import FlightResult, Outcome, VehicleResult

READY_TIMEOUT_S = 30.0  # wall: python start-up on a loaded machine is slow
# arming is retried while a vehicle waits for its pre-arm checks (on the EKF about 11 s of its
# sim time): for this much of the vehicle's own sim time, which a loaded machine stretches in
# wall time, and at most the wall limit (a frozen sim clock)
ARM_RETRY_SIM_S = 40.0
ARM_RETRY_WALL_S = 240.0
POLL_S = 0.1
GATE_ASK_S = 0.5  # wall: a held simulator is asked again this often until it answers
GATE_POLL_S = 0.005  # wall: the wait for a hold's answer (the simulator runs a quantum in milliseconds)
GCS_HEARTBEAT_S = 1.0
MAX_MESSAGES_PER_PUMP = 5000
PARAMS_FOR_THE_REPORT = ("RCT_ALPHA", "RCT_KW", "RCT_CTRL", "RCT_FF_WMAX", "RCT_FF_TMAX")  # the controller and its bounds, for the report


def first_crash_row(path: Path) -> dict | None:
    """The first row of a truth CSV whose ``crash`` column is 1 (t, px, py as floats), or None
    (no crash, no file, or a file without the column)."""
    try:
        with open(path, encoding="ascii", errors="replace") as f:
            header = f.readline().strip().split(",")
            if "crash" not in header:
                return None
            k = header.index("crash")
            for line in f:
                cells = line.rstrip("\n").split(",")
                if len(cells) > k and cells[k] == "1":
                    try:
                        return {n: float(cells[header.index(n)]) for n in ("t", "px", "py")}
                    except ValueError:
                        return None
    except OSError:
        return None
    return None


class FlightFailed(OperationFailed):
    """Something the flight cannot go on without failed (the message says what)."""


class Flight:
    """The state of one ``fly`` while it runs (see the module doc)."""

    def __init__(self, plan: FlyPlan, out: TextIO) -> None:
        from sitl.geodesy import DEFAULT_HOME, Home
        self.plan = plan
        self.out = out
        base = plan.mission.home or Home(*DEFAULT_HOME)
        own = [m.items for m in plan.vehicle_missions] if plan.vehicle_missions else None
        self.specs: list[VehicleSpec] = plan_vehicles(plan.mission.items, base, plan.vehicles, plan.instance,
                                                      plan.out_dir, plan.spacing_m, own)
        sysids = {s.sysid for s in self.specs}
        self.gcs_sysid = next(g for g in (GCS_SYSID, 254, 253, 252) if g not in sysids)
        self.progress = FleetProgress(MissionProgress(s.sysid, len(s.items), s.items) for s in self.specs)
        self.launcher = None
        self.router = None  # mavreact.bus.launch.RouterHandle while on the bus
        self.children: list = []
        self.connections: list = []
        self.tlog = None
        self.dash = None
        self.started_wall_s: float | None = None
        self.ended_wall_s: float | None = None
        self._announced: dict[int, int] = {}
        self._faults_due: dict[int, list] = {}  # --fault still to inject, per sysid (set_params fills it)
        self._next_heartbeat_s = 0.0
        # the simulator's sim-time gate (``fly.gate``): at --speed max, one vehicle (a fleet's
        # simulators serve a block of vehicles in one process, and run free)
        self.gated = plan.speed == "max" and len(self.specs) == 1
        self.gate = None  # fly.gate.GateClient once the processes are started
        self.armed_at_s: float | None = None  # the sim time of the hold the arm was accepted at
        self._fault_holds: list = []  # (sim time, fault) still to inject at a hold, gated
        self.t0 = time.monotonic()
        self.message = ""  # the verdict's words once the mission is complete

    # ---- output -----------------------------------------------------------------------
    def say(self, text: str) -> None:
        print(text, file=self.out, flush=True)

    # ---- processes --------------------------------------------------------------------
    def start_router(self) -> None:
        """The router the controllers are clients of (before them: they connect as they start)."""
        from mavreact.bus.launch import ensure_router
        from mavreact.errors import UserError

        if self.plan.router_endpoint is None:
            return
        try:
            self.router = ensure_router(self.plan.router_endpoint, log_path=self.plan.out_dir / "logs" / "router.log")
        except (UserError, OperationFailed) as exc:
            raise FlightFailed(str(exc)) from None
        how = "started, stopped at the end" if self.router.started else "already running, left running"
        self.say(f"zenoh router at {self.router.endpoint} ({how})")

    def start_processes(self) -> None:
        from mavreact.launcher import Launcher, group_name, joined_argv, realtime_pacing, vehicle_groups

        for s in self.specs:
            s.directory.mkdir(parents=True, exist_ok=True)
        self.launcher = Launcher(self.plan.out_dir / "logs", out=open(os.devnull, "w"))
        extra = self.plan.controller_extra
        # one simulator/controller pair per CPU at most, each serving a block of vehicles
        paced = self.plan.realtime and realtime_pacing(self.plan.speed)
        for cpu, block in vehicle_groups(len(self.specs), self.plan.speed):
            rt = paced and cpu is not None
            specs = [self.specs[k] for k in block]
            instances = [s.instance for s in specs]
            sims = [sitl_argv(s, self.plan.speed, sensors=self.plan.sensors, weather=self.plan.weather_argv,
                              seed=self.plan.seed) + (["--hold-at", f"{FIRST_HOLD_S:g}"] if self.gated else [])
                    for s in specs]
            self.children.append(self.launcher.add(group_name("sitl", instances), joined_argv(sims), False, cpu=cpu,
                                                   realtime=rt))
            self.children.append(self.launcher.add(
                group_name("controller", instances),
                joined_argv([controller_argv(s, extra=extra, estimator=self.plan.estimator,
                                             gcs_peer_port=self.plan.gcs_peer_port) for s in specs]),
                False, cpu=cpu, realtime=rt))
        self.launcher.start_all()
        if self.gated:
            from mavreact.contract import SIM_HOST, sim_port
            self.gate = GateClient(SIM_HOST, sim_port(self.specs[0].instance))
        self.say(f"started {len(self.specs)} simulator(s) and controller(s) at speed {self.plan.speed} "
                 f"(instance {self.plan.instance}{'..' + str(self.specs[-1].instance) if len(self.specs) > 1 else ''})")

    def check_processes(self) -> None:
        """``FlightFailed`` naming the first process that has exited, with its last log line."""
        for child in self.children:
            code = child.proc.poll() if child.proc is not None else None
            if code is None:
                continue
            if code < 0:
                try:
                    how = f"was killed by {signal.Signals(-code).name}"
                except ValueError:
                    how = f"was killed by signal {-code}"
            else:
                why = self.launcher.last_line(child)  # an error exit says why last
                how = f"exited with code {code}" + (f": {why}" if why else "")
            raise FlightFailed(f"{child.name} {how} (log {child.log_path})")
        if self.router is not None and not self.router.alive():
            raise FlightFailed(f"the zenoh router at {self.router.endpoint} this flight started has exited "
                               f"(log {self.router.log_path})")

    def stop_processes(self) -> None:
        """The vehicles, then the router if this flight started it (idempotent)."""
        if self.launcher is not None:
            self.launcher.stop()
            self.launcher.out.close()
        if self.router is not None:
            self.router.stop()
        if self.gate is not None:
            self.gate.close()
            self.gate = None

    # ---- ground links -----------------------------------------------------------------
    def open_links(self) -> None:
        from mavreact.dashboard.live import LiveDashboard
        from mavreact.flightlog.tlog import TlogWriter, log_outgoing
        from mavreact.ground.connection import open_link, setup_signing

        self.tlog = TlogWriter(self.plan.out_dir / "flight.tlog")
        # the dashboard reads nothing itself: it is fed what the hook sees (one reader per link)
        self.dash = LiveDashboard([], sysids=[s.sysid for s in self.specs], tlog=None, out=self.out,
                                  interactive=self.plan.dashboard)
        for s in self.specs:
            conn = open_link(s.gcs_url, source_system=self.gcs_sysid)
            conn.target_system, conn.target_component = s.sysid, 1
            if self.plan.signing_key is not None:  # before log_outgoing: it may make a new conn.mav
                setup_signing(conn, self.plan.signing_key)
            log_outgoing(conn, self.tlog)
            conn.message_hooks.append(self._on_message)
            self.connections.append(conn)

    def _on_message(self, conn, msg) -> None:
        if msg.get_type() == "BAD_DATA":
            return
        self.tlog.write_message(msg)
        self.progress.feed(msg, time.monotonic())
        self.dash.feed(msg)

    def close_links(self) -> None:
        for c in self.connections:
            try:
                c.close()
            except OSError:
                pass
        self.connections = []
        if self.tlog is not None:
            self.tlog.close()

    def pump(self, timeout_s: float) -> None:
        """Wait up to ``timeout_s`` for input, then read everything that has arrived on every
        link (the hook logs it and feeds the progress and the dashboard)."""
        import select
        fds = [c.fd for c in self.connections if isinstance(getattr(c, "fd", None), int)]
        try:
            select.select(fds, [], [], timeout_s)
        except (OSError, ValueError):
            time.sleep(timeout_s)
        for c in self.connections:
            for _ in range(MAX_MESSAGES_PER_PUMP):
                msg = c.recv_msg()
                if msg is None:
                    break

    def heartbeat_due(self, now: float) -> None:
        """Our GCS heartbeat once a second (vehicles send to the ground tools they hear)."""
        from mavreact.ground.connection import send_gcs_heartbeat
        if now >= self._next_heartbeat_s:
            self._next_heartbeat_s = now + GCS_HEARTBEAT_S
            for c in self.connections:
                send_gcs_heartbeat(c)

    # ---- phases -----------------------------------------------------------------------
    def wait_ready(self) -> None:
        """Every vehicle has sent its heartbeat and a position (its sim link runs)."""
        deadline = time.monotonic() + READY_TIMEOUT_S
        waiting = list(self.progress.vehicles)
        gate_asked_s = -math.inf
        while waiting or (self.gate is not None and self.gate.poll() is None):
            self.check_processes()
            now = time.monotonic()
            if now >= deadline:
                names = ", ".join(str(p.sysid) for p in waiting)
                raise FlightFailed(f"vehicle(s) {names} not ready within {READY_TIMEOUT_S:g} s: no heartbeat and "
                                   f"position on the GCS link (logs in {self.plan.out_dir / 'logs'})")
            self.heartbeat_due(now)
            if self.gate is not None and self.gate.poll() is None and now - gate_asked_s >= GATE_ASK_S:
                gate_asked_s = now  # asked again: a datagram before the simulator's port opened is lost
                self.gate.send(f"gate hold {FIRST_HOLD_S:g}")
            self.pump(POLL_S)
            waiting = [p for p in waiting if p.armed is None or p.pos_ned_m is None]
            if self.gate is not None and waiting and waiting[0].armed is not None and self.gate.poll() is not None:
                # held, the vehicle heard, no position yet: asked for one (its answer depends on
                # the state at the hold alone); none to give (the EKF aligning): on a quantum
                if self._position_at_hold():
                    self.pump(0.0)
                else:
                    self._gate_run(next_quantum(self.gate.held_s))
        for s, conn in zip(self.specs, self.connections):
            for name in PARAMS_FOR_THE_REPORT:
                conn.mav.param_request_read_send(s.sysid, 1, name.encode(), -1)
        self.say(f"vehicle(s) {', '.join(str(s.sysid) for s in self.specs)} ready after "
                 f"{time.monotonic() - self.t0:.1f} s")

    def _position_at_hold(self) -> bool:
        """The held vehicle's LOCAL_POSITION_NED, asked for (MAV_CMD_REQUEST_MESSAGE): True when it
        has one and sent it; False when it has none yet (TEMPORARILY_REJECTED). Synchronous, so
        the hold at which the flight's setup starts is the state's choice, not the telemetry's."""
        from pymavlink.dialects.v20 import common as mavlink

        from mavreact.ground import command_client
        outcome = command_client.send_command(self.connections[0], mavlink.MAV_CMD_REQUEST_MESSAGE,
                                              (mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED,), reason_wait_s=0.0)
        if outcome.result is command_client.CommandResult.TIMEOUT:
            raise FlightFailed(f"vehicle {self.specs[0].sysid}: no answer to a position request at the simulator's "
                               f"hold (logs in {self.plan.out_dir / 'logs'})")
        return outcome.ok

    def _gate_run(self, t_s: float) -> float:
        """Let the simulator go on to a hold at ``t_s`` and wait for it there (links pumped, our
        heartbeat going out); the sim time it holds at."""
        self.gate.run_to(t_s)
        deadline = time.monotonic() + ARM_RETRY_WALL_S
        while self.gate.poll() is None:
            self.check_processes()
            if time.monotonic() >= deadline:
                raise FlightFailed(f"the simulator did not reach its hold at t={t_s:g} s within "
                                   f"{ARM_RETRY_WALL_S:g} s (log {self.plan.out_dir / 'logs'})")
            self.heartbeat_due(time.monotonic())
            self.pump(GATE_POLL_S)
        return self.gate.held_s

    def set_params(self) -> None:
        """``--param``: each value set on every vehicle and confirmed by its PARAM_VALUE (before
        the upload: a mission is flown with the parameters it was meant for)."""
        from mavreact.ground.param_client import set_param

        for s, conn in zip(self.specs, self.connections):
            for name, value, integer in self.plan.params:
                try:
                    set_param(conn, name, value, integer)
                except OperationFailed as exc:
                    raise FlightFailed(f"vehicle {s.sysid}: --param {name}={value:g}: {exc}") from None
            if self.plan.params:
                self.say(f"vehicle {s.sysid}: set " + ", ".join(f"{n}={v:g}" for n, v, _ in self.plan.params))
        self._faults_due = {s.sysid: list(self.plan.faults) for s in self.specs}

    def inject_due(self) -> None:
        """``--fault``: each failure whose time after the mission start the vehicle's sim clock
        (its telemetry's time_boot_ms) has passed, sent as MAV_CMD_INJECT_FAILURE."""
        if self.gate is not None:
            self._inject_at_holds()
            return
        due = self._faults_due
        if not due:
            return
        by_sysid = {p.sysid: p for p in self.progress.vehicles}
        for s, conn in zip(self.specs, self.connections):
            p = by_sysid.get(s.sysid)
            pending = due.get(s.sysid) or []
            if p is None or p.sim_s is None or p.started_sim_s is None:
                continue
            while pending and p.sim_s - p.started_sim_s >= pending[0].at_s:
                self._inject(s.sysid, conn, pending.pop(0), p.sim_s - p.started_sim_s)

    def _inject_at_holds(self) -> None:
        """Gated: the faults due at the hold the simulator has reached (none while it runs), then
        on to the next one's hold, or free after the last."""
        held = self.gate.poll() if self.gate.pending else None
        if held is None:
            return
        s, conn = self.specs[0], self.connections[0]
        while self._fault_holds and self._fault_holds[0][0] <= held + 1e-6:
            self._inject(s.sysid, conn, self._fault_holds.pop(0)[1], held - self.armed_at_s)
        self._release()

    def _inject(self, sysid: int, conn, fault, at_s: float) -> None:
        """``fault`` sent as MAV_CMD_INJECT_FAILURE, ``at_s`` of sim time after the mission start;
        a refusal ends the flight with the vehicle's reason."""
        from pymavlink.dialects.v20 import common as mavlink

        from mavreact.ground import command_client

        outcome = command_client.send_command(conn, mavlink.MAV_CMD_INJECT_FAILURE, fault.params)
        if not outcome.ok:
            raise FlightFailed(f"vehicle {sysid}: --fault {fault.text}: {outcome.message()}"
                               + self._why(sysid, outcome.vehicle_says))
        self.say(f"vehicle {sysid}: injected {fault.said} at T+{at_s:.2f} s of sim time (asked T+{fault.at_s:g} s)")

    def _release(self) -> None:
        """Gated, after the arm or a fault: on to the next fault's hold, or free."""
        if self._fault_holds:
            self.gate.run_to(self._fault_holds[0][0])
        else:
            self.gate.go()

    def upload(self) -> None:
        from mavreact.ground import command_client, mission_client
        from mavreact.mission.files import same_items, save_mission

        for s, conn in zip(self.specs, self.connections):
            items = list(s.items)
            up = mission_client.upload(conn, items)
            if not up.ok:
                raise FlightFailed(f"vehicle {s.sysid}: upload of {self.plan.mission_path} rejected: {up.message()}"
                                   + self._why(s.sysid, up.vehicle_says))
            down = mission_client.download(conn)
            if not down.ok:
                raise FlightFailed(f"vehicle {s.sysid}: download of the mission after upload failed: {down.message()}")
            if not same_items(items, down.items):
                raise FlightFailed(f"vehicle {s.sysid}: the mission downloaded back differs from the one uploaded")
            home = command_client.request_home(conn, retries=1)
            try:
                save_mission(s.mission_file, down.items, home or s.home)
            except UserError as exc:  # a full disk: the flight has not started, and says why
                raise FlightFailed(str(exc)) from None
            self.say(f"vehicle {s.sysid}: uploaded {len(items)} items in {up.elapsed_s:.2f} s, checked by download")
            from .areas import mission_file_of, upload_areas
            try:
                areas = upload_areas(conn, mission_file_of(self.plan.mission_path, s.index),
                                     s.directory / "fence_rally.plan")
            except RuntimeError as exc:
                raise FlightFailed(f"vehicle {s.sysid}: {exc}") from None
            if areas:
                self.say(f"vehicle {s.sysid}: uploaded {areas}, checked by download")

    def start(self) -> None:
        if self.gate is not None:
            self._start_gated()
            return
        from mavreact.ground import command_client

        for s, conn in zip(self.specs, self.connections):
            outcome = command_client.start_mission(conn)
            if not outcome.ok:
                raise FlightFailed(f"vehicle {s.sysid}: mission start refused: {outcome.message()}"
                                   + self._why(s.sysid, outcome.vehicle_says))
        # every vehicle is asked in turn until all are armed; between rounds our heartbeat keeps
        # going out and telemetry is read, so a vehicle still waiting for its pre-arm checks (the
        # EKF's alignment) never sees its data link as lost
        deadline = time.monotonic() + ARM_RETRY_WALL_S
        sim_now = {p.sysid: p for p in self.progress.vehicles}
        first_sim_s: dict[int, float | None] = {}
        waiting = list(zip(self.specs, self.connections))
        while waiting:
            still = []
            for s, conn in waiting:
                outcome = command_client.arm(conn)
                if outcome.ok:
                    continue
                self.check_processes()
                now_sim = sim_now[s.sysid].sim_s if s.sysid in sim_now else None
                since = first_sim_s.setdefault(s.sysid, now_sim)
                waited_sim = (now_sim - since) if now_sim is not None and since is not None else 0.0
                if time.monotonic() >= deadline or waited_sim >= ARM_RETRY_SIM_S or outcome.result not in (
                        command_client.CommandResult.DENIED, command_client.CommandResult.TEMPORARILY_REJECTED):
                    raise FlightFailed(f"vehicle {s.sysid}: arming refused: {outcome.message()}"
                                       + self._why(s.sysid, outcome.vehicle_says))
                still.append((s, conn))
            waiting = still
            if waiting:
                self.heartbeat_due(time.monotonic())
                self.pump(0.2)
        self.started_wall_s = time.monotonic()
        self.progress.mark_started(self.started_wall_s)
        self.say(f"mission started: {len(self.specs[0].items)} items, {len(self.specs)} vehicle(s)")

    def _start_gated(self) -> None:
        """The mission start and the arm while the simulator holds; while the pre-arm checks
        refuse, asked again at the next quantum's hold (the ACK depends on the state at the hold
        alone); then the simulator goes on to the first fault's hold, or runs free."""
        from mavreact.ground import command_client

        s, conn = self.specs[0], self.connections[0]
        first_s = self.gate.held_s
        outcome = command_client.start_mission(conn)
        if not outcome.ok:
            raise FlightFailed(f"vehicle {s.sysid}: mission start refused: {outcome.message()}"
                               + self._why(s.sysid, outcome.vehicle_says))
        while True:
            held_s = self.gate.held_s
            outcome = command_client.arm(conn)
            if outcome.ok:
                break
            self.check_processes()
            if held_s - first_s >= ARM_RETRY_SIM_S or outcome.result not in (
                    command_client.CommandResult.DENIED, command_client.CommandResult.TEMPORARILY_REJECTED):
                raise FlightFailed(f"vehicle {s.sysid}: arming refused: {outcome.message()}"
                                   + self._why(s.sysid, outcome.vehicle_says))
            self._gate_run(next_quantum(held_s))
        self.armed_at_s = held_s
        self._fault_holds = sorted(((held_s + f.at_s, f) for f in self.plan.faults), key=lambda p: p[0])
        self._faults_due = {}
        self.started_wall_s = time.monotonic()
        self.progress.mark_started(self.started_wall_s)
        for p in self.progress.vehicles:
            p.started_sim_s = held_s  # the sim time it took off at, not the telemetry's last word
        self._release()
        self.say(f"mission started: {len(self.specs[0].items)} items, 1 vehicle(s) (armed at t={held_s:.2f} s of "
                 "sim time)")

    def _why(self, sysid: int, already: list[str]) -> str:
        """The vehicle's reason for a refusal when its STATUSTEXT trailed the answer."""
        if already:
            return ""
        self.pump(0.3)
        said = next((p.last_warning for p in self.progress.vehicles if p.sysid == sysid), "")
        return f"; vehicle says: {said}" if said else ""

    def watch(self) -> None:
        """Until complete (returns) or failed (``FlightFailed``); ``q`` is ``Interrupted``."""
        dash = self.dash
        with dash:
            while True:
                self.pump(POLL_S / 2)
                dash.step(0.0)
                now = time.monotonic()
                self.heartbeat_due(now)
                if not self.plan.dashboard:
                    self._announce_items()
                self.inject_due()
                verdict = self.progress.verdict(now)
                if verdict.state is State.COMPLETE:
                    self.ended_wall_s = now
                    self.message = verdict.text
                    return
                if verdict.state is State.FAILED:
                    self.ended_wall_s = now
                    raise FlightFailed(verdict.text)
                self.check_processes()
                self.check_tlog()
                if dash.quit:
                    raise Interrupted(None, "stopped by the user (q)")

    def check_tlog(self) -> None:
        """``FlightFailed`` when the flight log cannot be written (a full disk): the flight ends
        cleanly, with what was written still readable."""
        err = self.tlog.error if self.tlog is not None else None
        if err is not None:
            raise FlightFailed(f"cannot write {self.tlog.path}: {err.strerror or err} (the {self.tlog.records} records "
                               "written before stay readable)")

    def _announce_items(self) -> None:
        for p in self.progress.vehicles:
            done = self._announced.get(p.sysid, 0)
            for seq in p.reached[done:]:
                t = p.reached_sim_s.get(seq)
                self.say(f"vehicle {p.sysid}: item {seq + 1} of {p.total} reached"
                         + (f" at t={t:.1f} s" if t == t and t is not None else ""))
            self._announced[p.sysid] = len(p.reached)

    # ---- the end ----------------------------------------------------------------------
    def crashes(self) -> list[str]:
        """Each vehicle that crashed: by its simulator's truth CSV (its ``crash`` column, the
        record the simulator keeps whether or not the vehicle passed its STATUSTEXT on), else by
        the vehicle's own word (the flight may have been stopped before the next truth row)."""
        said = {p.sysid: p.crash_text for p in self.progress.vehicles if p.crash_text is not None}
        out = []
        for s in self.specs:
            row = first_crash_row(s.truth_csv)
            if row is not None:
                out.append(f"vehicle {s.sysid} crashed at t={row['t']:.1f} s, N {row['px']:.1f} E {row['py']:.1f} m "
                           "(the simulator's truth.csv)")
            elif s.sysid in said:
                out.append(f"vehicle {s.sysid} crashed ({said[s.sysid]})")
        return out

    def write_reports(self) -> tuple[dict[int, dict], list[str]]:
        """Each vehicle's report (figures + summary.json); notes for the ones that failed."""
        from mavreact.errors import UserError
        from mavreact.flightlog.report import write_report

        reports, notes = {}, []
        for s in self.specs:
            if s.directory != self.plan.out_dir:
                link = s.directory / "flight.tlog"
                if not link.exists():
                    link.symlink_to(Path("..") / "flight.tlog")
            try:
                reports[s.sysid] = write_report(s.directory, None, s.sysid, figures=self.plan.figures)
            except (UserError, OSError, ValueError) as exc:
                notes.append(f"no report for vehicle {s.sysid}: {exc}")
        return reports, notes

    def result(self, outcome: Outcome, message: str, t0: float, reports: dict, notes: list[str],
               signum: int | None = None) -> FlightResult:
        vehicles = tuple(VehicleResult(p.sysid, p.items_reached, p.total, p.flown_sim_s, s.directory,
                                       reports.get(p.sysid)) for p, s in zip(self.progress.vehicles, self.specs))
        flight_wall = None
        if self.started_wall_s is not None:
            flight_wall = (self.ended_wall_s or time.monotonic()) - self.started_wall_s
        files = tuple(p.name + ("/" if p.is_dir() else "") for p in self.plan.out_dir.iterdir()
                      if p.name != "logs") if self.plan.out_dir.is_dir() else ()
        return FlightResult(outcome, message, self.plan.out_dir, vehicles, flight_wall, time.monotonic() - t0,
                            files, tuple(notes), signum)


def fly(plan: FlyPlan, out: TextIO | None = None) -> FlightResult:
    """Fly ``plan`` (see the module doc); every process started is stopped before this returns."""
    out = out or sys.stdout
    t0 = time.monotonic()
    flight = Flight(plan, out)
    with ExitStack() as at_exit:  # puts back this session's scheduling priority, if lowered
        return _fly(flight, plan, t0, at_exit)


def _fly(flight: Flight, plan: FlyPlan, t0: float, at_exit: ExitStack) -> FlightResult:
    outcome, message, signum = Outcome.COMPLETE, "", None
    with StopSignals() as signals:
        try:
            try:
                with signals.critical():
                    flight.start_router()
                    flight.start_processes()
                if plan.dashboard:  # a real-time flight on a terminal: the vehicles come first
                    from mavreact.dashboard.priority import DEFAULT_NICE, yield_cpu
                    at_exit.callback(yield_cpu(DEFAULT_NICE, share_session=True))  # after the children start
                flight.open_links()
                flight.wait_ready()
                flight.set_params()
                flight.upload()
                flight.start()
                flight.watch()
                message = flight.message
            except FlightFailed as exc:
                outcome, message = Outcome.FAILED, str(exc)
            except Interrupted as exc:
                outcome, message, signum = Outcome.INTERRUPTED, str(exc), exc.signum
            finally:
                signals.hold()
                flight.stop_processes()
                flight.close_links()
        except Interrupted as exc:  # a signal between the try and the hold
            outcome, message, signum = Outcome.INTERRUPTED, str(exc), exc.signum
            signals.hold()
            flight.stop_processes()
            flight.close_links()
        if outcome is Outcome.FAILED and flight.ended_wall_s is None:
            flight.ended_wall_s = time.monotonic()
        crashes = flight.crashes()
        if crashes and outcome is not Outcome.INTERRUPTED:  # whatever else was said: it crashed
            outcome = Outcome.CRASHED
            message = "; ".join(crashes) + (f" ({message})" if message and "crashed (" not in message else "")
        reports, notes = flight.write_reports()
    return flight.result(outcome, message, t0, reports, notes, signum)

