"""The controller process: one select() loop over the sim link and the ground links.

On each state from the simulator: estimate -> mode state machine -> reactive law -> mixer ->
HIL_ACTUATOR_CONTROLS, sent at once; only then ground work (messages, telemetry, timers).
Control runs on sim time; the ground-link timeouts and the telemetry schedule on wall time.
"""
from __future__ import annotations

import logging
import math
import select
import time
from struct import error as struct_error
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as mavlink

from mavreact.contract import vehicle_sysid
from mavreact.control.attitude import AttitudeTarget
from mavreact.control.controllers import ControllerName
from mavreact.control.integral import IntegralGains, PositionIntegral
from mavreact.control.mixer import mix
from mavreact.protocol.modes import FlightMode
from mavreact.protocol.statustext import STATUSTEXT_CHUNK, statustext_chunks
from mavreact.vehicle.commander.failsafe.datalink import DatalinkFailsafe
from mavreact.vehicle.commander.failsafe.position import PositionFailsafe
from mavreact.vehicle.commander.state_machine import Autopilot
from mavreact.vehicle.config import VehicleConfig
from mavreact.vehicle.context import VehicleContext
from mavreact.vehicle.control_step import controls
from mavreact.vehicle.link import registry as link_registry
from mavreact.vehicle.link.input_counters import InputReport
from mavreact.vehicle.link.mission_protocol import MissionService
from mavreact.vehicle.link.registry import Inbound
from mavreact.vehicle.link.streams import ON_REQUEST, STREAMS
from mavreact.vehicle.navigator.geofence import GeofenceGuard
from mavreact.vehicle.navigator.return_mode import ReturnPlanner
from mavreact.vehicle.payload.service import Payload
from mavreact.vehicle.periodic import next_tick, periodic_due
from mavreact.vehicle.services import onboard
from mavreact.vehicle.services.battery import Battery
from mavreact.vehicle.services.params import ParamTable
from mavreact.vehicle.services.persistence import Persistence
from mavreact.vehicle.services.plugin import Services
from mavreact.vehicle.simlink.client import SimLink
from mavreact.vehicle.simlink.correction import HilCorrector
from mavreact.vehicle.simlink.sensors import SensorReadings, imu_from_hil
from mavreact.vehicle.simlink.watch import NEW_SIMULATION_HELD, STATE_STREAMS, SimulationWatch
from sitl.busypoll import BusyPoll, settle_gc
from sitl.geodesy import Home
from sitl.wire import CommandAck, HilGps, HilSensor, HilStateQuaternion, Odometry, StatusText

if TYPE_CHECKING:
    from mavreact.vehicle.logger.flight_logger import FlightLogger
    from mavreact.vehicle.logger.law_log import LawLog
    from mavreact.vehicle.services.dataman import VehicleStorage

log = logging.getLogger(__name__)  # the CLI decides where it goes and how much (-v, -q)

SIM_LOSS_S = 0.5  # wall seconds without a state while connected: the sim link is lost
DENIAL_REPORT_S = 1.0  # at most one STATUSTEXT about an unsigned write per this many wall seconds
TIMER_PERIOD_S = 0.02
COMMANDER_PERIOD_S = 0.01  # sim s between the position failsafe's checks (PX4's commander runs at 100 Hz)
INPUT_REPORT_PERIOD_S = 0.1  # wall s between looks at the input's counters (their rates are over 1 s)
SPIN_WHEN_ANSWERED_S = 200e-6  # spin for the next state when the last one came this soon after our controls
FLOODED_POLL_S = 0.004  # a flooded ground link is read once per this many wall seconds (one exchange period)
GROUND_POLL_S = 0.001  # while spinning on the sim link, look at the ground links this often (wall)
MAV_STATE_BOOT, MAV_STATE_STANDBY, MAV_STATE_ACTIVE, MAV_STATE_CRITICAL = 1, 3, 4, 5
ZERO4 = (0.0, 0.0, 0.0, 0.0)


sysid_for_instance = vehicle_sysid  # the contract's sysid of an instance (mavreact.contract)


class Vehicle:
    """One vehicle's autopilot. Made by ``mavreact.vehicle.build.build(config)``, which makes what
    comes from outside (links, parameters, estimator, storage, terrain, logs); the parts that are
    the vehicle's own (commander, navigator, mission, payload, services) are made here."""

    def __init__(self, config: VehicleConfig, *, links: list, params: ParamTable, estimator,
                 storage: VehicleStorage | None = None, terrain=None, law_log: LawLog | None = None,
                 estimator_log=None, flight_logger: FlightLogger | None = None,
                 payload_logs: tuple = (None, None), clock=time.monotonic) -> None:
        self.config = config
        self._statustext_id = 0  # the id of the last long (chunked) STATUSTEXT
        self.instance = config.instance
        self.sysid = sysid_for_instance(config.instance)
        self.wall = clock
        self.links = list(links)
        self.params = params
        self.origin = config.home
        self.terrain = terrain  # mission.terrain.SrtmTerrain (None: flat at home)
        self.law_log = law_log  # --law-csv
        self.estimator_log = estimator_log  # estimation.log.EstimatorLog (--estimator-csv)
        self.flight_logger = flight_logger  # the ULog flight logger when the vehicle has a log directory
        self.sensors = SensorReadings()  # the latest HIL_SENSOR / HIL_GPS as SI samples
        self._calibrated = HilCorrector(self.params)  # the CAL_* / SENS_BOARD_* calibration (sensor_cal)
        self.estimator = estimator
        sim_host, sim_port = config.sim_address
        self.sim = SimLink(sim_host, sim_port, self.sysid, clock=clock)
        self.ctx = VehicleContext(self)
        self.registry = link_registry.core().copy()  # message and command handlers (link/registry.py)
        self.autopilot = Autopilot(self.params, self.statustext)
        self.position_failsafe = None  # PositionFailsafe when flying on the EKF
        if self.estimator.health is not None:
            self.autopilot.preflight_check = lambda: self.estimator.health.prearm_failure(self.params)
            self.position_failsafe = PositionFailsafe(self.autopilot, self.params, self.statustext)
        self.mission = MissionService(self.ctx)
        self.registry.declare("MissionService", self.mission.messages, self.mission.commands)
        self.autopilot.mission = self.mission
        self.geofence = GeofenceGuard(self.mission.stores, self.origin, self.params, self.statustext)
        self.autopilot.geofence = self.geofence
        self.autopilot.returns = ReturnPlanner(self)
        self.geofence.item_position_ned = self.autopilot.returns.item_position_ned
        self.payload = Payload(self, *payload_logs)  # camera, gimbal, region of interest, auxiliary outputs
        self.battery = Battery(self.params, self.statustext, self.autopilot)
        self.services = Services(self.registry, onboard.services(self, config.flight_log_dir))  # logs, FTP, calibration, battery
        self.motors = ZERO4
        self.reference = None  # the last Reference the autopilot gave the law (None: motors off or attitude)
        self.attitude_target = None  # the last AttitudeTarget the law's attitude part flew
        self.control_output = None  # the last (T, tau) the law commanded
        self.rejected = 0  # well-formed frames with unusable content (NaN, unknown command or parameter)
        self.denied = 0  # writes refused by the signing rule (unsigned, badly signed, replayed)
        self.unsupported = 0  # legal requests answered UNSUPPORTED (not bad input: never reported on the link)
        self.signing = None  # signing.Verifier when --signing-key is given
        self.write_filter = None  # signing hook: callable(inbound) -> bool
        if config.signing_key is not None:
            self.enable_signing(config.signing_key)
        self._input_report = InputReport()  # the input's rates and the bad-input STATUSTEXT
        self._next_denial_report = 0.0
        self.telemetry_errors = 0
        self._answering: Inbound | None = None  # the ground message being handled (its sender gets the answers)
        self._write_counted: Inbound | None = None  # the last message whose allowed write was stored / refusal counted
        self.gcs_heartbeat_wall: float | None = None
        self.failsafe = DatalinkFailsafe(self.autopilot, self.params, self.statustext)
        self._stop = False
        self._sim_lost_reported = False
        self._ever_state = False
        self._next_timer = 0.0
        self._next_input_report = 0.0  # wall time of the next look at the input's counters
        self._next_commander_s = -math.inf  # sim time of the next position-failsafe check
        self._odometry = None  # the ODOMETRY of the exchange in progress
        self.timing = ([], []) if config.timing_file else None  # (state arrival perf_counter, compute seconds)
        self._poll = BusyPoll()
        self._spin = False  # spin for the next state (it came back quickly last time)
        self._controls_sent = -math.inf  # perf_counter when the last controls went out
        self._next_ground_poll = 0.0
        self._next_flood_poll = 0.0
        self._last_step_perf = 0.0  # perf_counter of the last control step
        self._last_ground_perf = 0.0  # perf_counter of the last serve_ground
        self.catch_up_later = False  # a group calls estimator.catch_up once the wake-up's controls are out
        self._heartbeat_status = None  # (mode, armed) of the last timer tick
        self._setpoint_started = False
        self._sim_watch = SimulationWatch(self.origin.lat_deg)  # a new simulation under us?
        self._home_pending = False  # a new simulation's home is taken at its first state
        self._controller = None  # the ControllerConfig of the last control step
        self._integral: PositionIntegral | None = None  # RCT_KI's integral term, while it acts
        self._integral_t_s = 0.0
        # --storage: restored by ``build``, saved on change (last, as it reads the rest)
        self.persistence = Persistence(self, storage) if storage is not None else None

    # ------------------------------------------------------------------ facts for telemetry / commands
    @property
    def state(self):
        return self.autopilot.state

    def sim_alive(self) -> bool:
        t = self.sim.last_rx_wall
        return self.sim.connected and self._ever_state and t is not None and self.wall() - t < SIM_LOSS_S

    def system_status(self) -> int:
        if not self._ever_state:
            return MAV_STATE_BOOT
        if not self.sim_alive():
            return MAV_STATE_CRITICAL
        return MAV_STATE_ACTIVE if self.autopilot.armed else MAV_STATE_STANDBY

    def ground_rx_bad(self) -> int:
        return sum(link.stats.rx_bad for link in self.links)

    def input_totals(self):
        """Running totals of the input (``input_counters.Totals``)."""
        from mavreact.vehicle.link.input_counters import Totals
        links = self.links
        return Totals(sum(lk.stats.rx_frames for lk in links), self.ground_rx_bad(),
                      sum(lk.stats.rx_dropped for lk in links), self.rejected, self.denied, self.sim.bad_frames,
                      self.unsupported + sum(lk.stats.rx_unknown for lk in links))

    def input_rate(self):
        """The input's per-second rates over the last second (updated by the 50 Hz timer)."""
        return self._input_report.rate

    def bad_frames(self) -> int:
        """Everything counted as bad input: unparsable frames (sim and ground), frames with
        unusable content, and writes the signing rule refused (SYS_STATUS ``errors_comm``)."""
        return self.sim.bad_frames + self.rejected + self.denied + self.ground_rx_bad()

    def home_geodetic(self) -> Home | None:
        h = self.autopilot.home_ned_m
        if h is None:
            return None
        return Home(*self.estimator.frame.to_geodetic(h))

    def home_alt_m(self) -> float:
        h = self.autopilot.home_ned_m
        return self.origin.alt_m - (h[2] if h is not None else 0.0)

    def mission_current(self):
        return self.mission.mission_current()

    def _mission_item_flown(self) -> int:
        """The mission item being flown, or -1 when no mission is in progress in mission mode."""
        if self.autopilot.mode is not FlightMode.MISSION:
            return -1
        seq, _, state, _ = self.mission_current()
        return seq if state == mavlink.MISSION_STATE_ACTIVE else -1

    def write_allowed(self, inbound: Inbound) -> bool:
        """May ``inbound`` change the vehicle's state? Always, unless signing is on: then only a
        frame with a good, fresh signature. A refusal is counted once per message."""
        if self.write_filter is None:
            return True
        first = self._write_counted is not inbound  # asked again about the same message: already counted
        self._write_counted = inbound
        if self.write_filter(inbound):
            if self.persistence is not None and first:
                self.persistence.signed_write()  # its timestamp is stored before it acts
            return True
        if first:
            self.denied += 1
            now = self.wall()
            if now >= self._next_denial_report:
                self._next_denial_report = now + DENIAL_REPORT_S
                verdict = inbound.verdict
                why = verdict.value if verdict is not None else "refused"
                self.statustext(f"{inbound.name} denied: {why} (signing required)", 4, inbound.link)
        return False

    def enable_signing(self, key: bytes) -> None:
        """MAVLink 2 signing on every ground link: outgoing frames signed (link id = the
        link's index), and writes accepted only with a good, fresh signature (``signing``)."""
        from mavreact.protocol.signing import Verdict, Verifier
        self.signing = Verifier(key)
        self._verdict_good = Verdict.GOOD
        for n, link in enumerate(self.links):
            link.sign_outgoing(key, n)
        self.write_filter = lambda inbound: inbound.verdict is Verdict.GOOD

    # ------------------------------------------------------------------ output
    def send(self, msg, link=None, compid: int | None = None, to=None) -> None:
        """``msg`` (or a list of them) on ``link`` (None: every ground link), from component
        ``compid`` of this vehicle (None: the autopilot). ``to``: the request (``Inbound``) it
        answers, whose sender gets it too, admitted or not, however long after the request it
        goes (a calibration's progress, a log's data); default: the request being handled."""
        if msg is None:
            return
        targets = self.links if link is None else (link,)
        answering = self._answering if to is None else to
        for m in (msg if isinstance(msg, (list, tuple)) else (msg,)):
            for lk in targets:
                if answering is not None and lk is answering.link and answering.address is not None:
                    lk.send_message(m, compid, answering.address)  # the sender too, admitted or not
                elif compid is None:
                    lk.send_message(m)
                else:
                    lk.send_message(m, compid)

    def named_message(self, name: str):
        """The telemetry message ``name`` now (``streams.ON_REQUEST``), or None."""
        builder = ON_REQUEST.get(name)
        return builder(self) if builder is not None else None

    def send_named(self, name: str, link=None) -> bool:
        msg = self.named_message(name)
        if msg is None:
            return False
        self.send(msg, link)
        return True

    def log_write_failed(self, text: str) -> None:
        """A log on the vehicle stopped (full disk, I/O error; ``mavreact.log_file``): said once
        per file, as a critical STATUSTEXT and in the controller's log; the flight goes on."""
        log.error("instance %d: log %s", self.instance, text)
        self.statustext(f"[logger] {text}", 2)

    def statustext(self, text: str, severity: int = 6, link=None, to=None) -> None:
        """Send ``text`` whole: over 50 characters it goes as MAVLink 2 STATUSTEXT chunks;
        ``to``: the request it answers (``send``)."""
        self._statustext_id = self._statustext_id % 65535 + 1 if len(text) > STATUSTEXT_CHUNK else 0
        self.send([mavlink.MAVLink_statustext_message(severity, chunk, text_id, seq)
                   for chunk, text_id, seq in statustext_chunks(text, self._statustext_id)], link, to=to)
        if self.flight_logger is not None:
            self.flight_logger.text(severity, text)

    # ------------------------------------------------------------------ the control step
    def on_state(self, msg, odometry=None, t0: float | None = None) -> None:
        """One control step; ``t0``: perf_counter when this exchange's frames arrived (timings)."""
        if t0 is None:
            t0 = time.perf_counter()
        self._last_step_perf = t0
        why = self._sim_watch.check(msg)
        if why is not None:
            if self.estimator.kind != "truth":
                # the EKF starts again rather than fuse the new vehicle with the old
                from mavreact.estimation.estimator import EkfEstimator
                self.estimator = EkfEstimator(self.origin, self.params)
            self._on_new_simulation(why)
        try:
            state = self.estimator.update(msg, odometry)
        except (ValueError, OverflowError):
            self.rejected += 1
            self.sim.send_controls(msg.time_usec, self.motors, self.autopilot.armed, self.payload.aux)
            return
        if state is None:  # the EKF is aligning: motors off (in the air: hover thrust until it starts)
            if getattr(self.estimator, "in_air_pending", False):
                from mavreact.estimation.in_air import hover_motors
                self.sim.send_controls(msg.time_usec, hover_motors(self.params), True)
            else:
                self.sim.send_controls(msg.time_usec, ZERO4, False)
            return
        ap = self.autopilot
        if self._home_pending:  # the first state of a new simulation: its home, and a take-over in the air
            self._home_pending = False
            ap.on_first_state(state)
        first = not self._ever_state
        self._ever_state = True
        fly_setpoint = self.config.fly_setpoint
        if fly_setpoint is not None and not self._setpoint_started:
            check = ap.preflight_check
            if check is None or check() is None:  # on the EKF: once it is ready, as arming would be
                self._setpoint_started = True
                ap.state = state
                ap.home_ned_m = tuple(state.pos_ned_m)
                ap.fly_setpoint(fly_setpoint)
        elif first and self.persistence is not None:  # a restart under a flying vehicle takes its flight back
            ap.state = state
            ap.on_first_state(state)
            self.persistence.resume_in_air(state)
        t_s = state.t_s
        if self.position_failsafe is not None and periodic_due(self._next_commander_s, t_s, COMMANDER_PERIOD_S):
            # at the rate of PX4's commander checks (COMMANDER_MONITORING_INTERVAL, 10 ms), not each step
            self._next_commander_s = next_tick(self._next_commander_s, t_s, COMMANDER_PERIOD_S)
            self.position_failsafe.step(t_s, self.estimator.health)
        ref = ap.step(state)
        attitude = None
        if ref.__class__ is AttitudeTarget:  # attitude / body-rate set-points: the law's attitude part
            attitude, ref = ref, None
        payload = self.payload
        if ref is not None:
            ref = payload.aim(ref, state)  # the heading to a region of interest
        self.reference = ref
        self.attitude_target = attitude
        if ref is None and attitude is None:
            motors = ZERO4
            self.control_output = None
        else:
            p = self.params
            if attitude is None:
                ctrl = p.controller
                if ctrl is not self._controller:
                    self._on_controller_change(ctrl)
                ref = self._with_integral(ref, state, ctrl)
            out = controls(state, ref, attitude, p)  # inside the flight envelope (control_step)
            self.control_output = out
            motors = mix(out[0], out[1], out[2], out[3], p.mixer_geometry)
            if not math.isfinite(motors[0] + motors[1] + motors[2] + motors[3]):  # each in [0, 1] or NaN
                motors = ZERO4
        time_usec = msg.time_usec
        self.sim.send_controls(time_usec, motors, ap.armed, payload.aux)
        self.motors = motors
        payload.step(state)
        law_log = self.law_log
        if law_log is not None and ref is not None and law_log.due(time_usec):
            out = self.control_output
            law_log.record(time_usec, ref.pos_ned_m, state.pos_ned_m, out[0], out[1:4],
                           self._mission_item_flown(), int(ap.landing_phase()), self._controller.name.code)
        estimator_log = self.estimator_log
        if estimator_log is not None and estimator_log.due(time_usec):
            estimator_log.record(time_usec, self.estimator)
        services = self.services
        if services._on_state:
            services.on_state(state, self)
        if self.timing is not None:
            self.timing[0].append(t0)
            self.timing[1].append(time.perf_counter() - t0)
        exit_after_s = self.config.exit_after_s
        if exit_after_s is not None and t_s >= exit_after_s:
            self._stop = True

    def _on_new_simulation(self, why: str) -> None:
        """The simulator was restarted under us (``sim_watch``): a new vehicle on the ground, said at
        once; its home is taken from the first state the estimator gives (``_home_pending``)."""
        was = "armed in " + self.autopilot.mode.label if self.autopilot.armed else "disarmed"
        self.autopilot.on_new_simulation()
        self._home_pending = True
        self.mission.on_new_simulation()
        self.statustext(f"new simulation ({why}): a new vehicle, {was} before; now disarmed, new home, "
                        "mission kept", 4)

    def _with_integral(self, ref, state, ctrl):
        """``ref`` carrying the reactive laws' bounded integral term when RCT_KI > 0 and the
        vehicle is armed in the air (``mavreact.control.integral``); reset on the ground, when
        off, and for SE(3), so it never winds up before a takeoff."""
        p = self.params
        ki = p["RCT_KI"]
        ap = self.autopilot
        if ki <= 0.0 or ctrl.name is ControllerName.SE3 or not (ap.armed and ap.in_air):
            self._integral = None
            return ref
        gains = IntegralGains(ki, p["RCT_IMAX"])
        integ = self._integral
        if integ is None:
            integ = self._integral = PositionIntegral(gains)
            self._integral_t_s = state.t_s
        elif integ.gains != gains:
            integ.gains = gains
        dt = min(max(state.t_s - self._integral_t_s, 0.0), 0.1)  # one control period (a gap is not integrated)
        self._integral_t_s = state.t_s
        integ.update(state.pos_ned_m, ref.pos_ned_m, dt)
        return integ.applied(ref)

    def _on_controller_change(self, ctrl) -> None:
        """A new controller (or new settings) flies from this step on: say which, with its bounds."""
        previous, self._controller = self._controller, ctrl
        if previous is None or previous.name is not ctrl.name:
            self.statustext(f"controller {ctrl.describe()}", 5 if previous is not None else 6)

    def _on_sim_readable(self, data: bytes | None = None) -> None:
        t0 = time.perf_counter()
        msgs, lost = self.sim.receive(data)
        for m in msgs:
            kind = m.__class__
            if kind is HilStateQuaternion:
                # spin for the next state only while states come back quickly (``--speed max``)
                self._spin = time.perf_counter() - self._controls_sent < SPIN_WHEN_ANSWERED_S and self._poll.allowed
                self.on_state(m, self._odometry, t0)
                if not self.catch_up_later:
                    self.estimator.catch_up()  # the EKF's covariance work, while the simulator integrates
                self._controls_sent = t0 = time.perf_counter()
                self._odometry = None
            elif kind is HilSensor:
                m = self.sensors.on_hil_sensor(m)
                if m is not None and self.estimator.reads_sensors:
                    self.estimator.on_imu(imu_from_hil(self._calibrated(m)))  # CAL_* applied, as PX4's EKF gets it
            elif kind is HilGps:
                m = self.sensors.on_hil_gps(m)
                if m is not None and self.estimator.reads_sensors:
                    self.estimator.on_gps(self.sensors.gps)
            elif kind is Odometry:
                self._odometry = m
            elif kind is StatusText:  # the simulator's own word (a motor failed, a crash): passed on
                self.statustext(m.text, m.severity)
            elif kind is CommandAck and m.result != 0:  # the simulator refused a forwarded command
                self.statustext(f"simulator refused command {m.command} (result {m.result})", 4)
        if msgs:
            self.sim.last_rx_wall = self.wall()
            if self._sim_lost_reported:
                self._sim_lost_reported = False
                self.statustext("sim link regained", 5)
        if lost:
            self._report_sim_lost("sim link closed")

    def _report_bad_input(self, now: float) -> None:
        text = self._input_report.update(now, self.input_totals())
        if text is not None:
            self.statustext(text, 4)

    def _report_sim_lost(self, why: str) -> None:
        if self._ever_state and not self._sim_lost_reported:
            self._sim_lost_reported = True
            self.statustext(f"{why}: no vehicle state", 2)

    # ------------------------------------------------------------------ timers (wall clock)
    def _timers(self, now: float) -> None:
        links = self.links
        status = (self.autopilot.mode, self.autopilot.armed)
        if status != self._heartbeat_status:
            # a mode or arming change goes out at once, not at the next 1 Hz beat: at 50x real
            # time a whole landing lasts less than a second of wall time
            self._heartbeat_status = status
            for lk in links:
                lk.streams.send_soon("HEARTBEAT")
        stale = self._ever_state and not self.sim_alive()
        held = self.persistence is not None and self.persistence.holding_telemetry(now)
        built: dict = {}  # each stream built once per tick, whichever links it is due on
        for lk in () if held else links:
            due = lk.receivable(lk.streams.due(now))  # none where nobody listens (an absent peer: the heartbeat)
            if not due:
                continue  # the schedule moves on either way: a listener that comes gets the next ones
            lk.hold()  # the tick's frames of this link together (the bus: one publication)
            try:
                for name in due:
                    if stale and name in STATE_STREAMS:
                        continue  # the last state is not reported as fresh while the sim link is down
                    if self._home_pending and name in NEW_SIMULATION_HELD:
                        continue  # a new simulation: nothing of the old one goes out until its first state
                    if name not in built:
                        built[name] = self._stream_messages(name)
                    for m in built[name]:
                        lk.send_message(m)
            finally:
                lk.flush()
        self.payload.tick(now)
        self.autopilot.tick_wall(now)
        self.failsafe.tick(now)
        if self.persistence is not None:
            self.persistence.tick(now)
        self.services.tick(now)
        if periodic_due(self._next_input_report, now, INPUT_REPORT_PERIOD_S):
            # the rates are over a second; no need to add them up each tick
            self._next_input_report = next_tick(self._next_input_report, now, INPUT_REPORT_PERIOD_S)
            self._report_bad_input(now)
        if self.sim.connected and self._ever_state and not self.sim_alive():
            self._report_sim_lost("sim link lost")
        try:
            self.mission.tick(now)
        except Exception as exc:
            self.rejected += 1
            log.warning("mission service tick failed: %s", exc)
        self._next_timer = min(now + TIMER_PERIOD_S, self.payload.next_deadline(),
                               *(lk.streams.next_deadline() for lk in links))

    def _stream_messages(self, name: str) -> tuple:
        """The messages of stream ``name`` now (none while its builder has nothing to say)."""
        try:
            msg = STREAMS[name][1](self)
        except Exception as exc:  # a telemetry bug must not take the autopilot down
            self.telemetry_errors += 1
            if self.telemetry_errors <= 3:
                log.warning("telemetry %s failed: %r", name, exc)
            return ()
        if msg is None:
            return ()
        return tuple(msg) if isinstance(msg, list) else (msg,)

    # ------------------------------------------------------------------ the loop
    def stop(self, *_args) -> None:
        self._stop = True

    def delay_timers(self, delay_s: float) -> None:
        """Start the wall-clock timers (telemetry, failsafe checks) ``delay_s`` from now: the
        vehicles of one process take their turns instead of all sending at once."""
        self._next_timer = self.wall() + delay_s

    @property
    def next_timer_s(self) -> float:
        """When (``wall()`` seconds) the wall-clock timers (telemetry, failsafe checks) are next due."""
        return self._next_timer

    @property
    def stopping(self) -> bool:
        """Asked to stop (a signal, or ``--exit-after`` reached)."""
        return self._stop

    def run(self) -> None:
        settle_gc()
        try:
            while not self._stop:
                self.run_once(TIMER_PERIOD_S)
        finally:
            self.close()

    def run_once(self, max_wait_s: float) -> None:
        sim = self.sim
        if self._spin and sim.connected:
            # lockstep at speed: the next state is usually a few tens of µs away; catch it
            # without sleeping, and look at the ground links at most every GROUND_POLL_S.
            self._spin = False
            try:
                data = self._poll.recv(sim.sock)
            except OSError:
                data = None
            if data is not None:
                self._on_sim_readable(data)
                now = self.wall()
                if now < self._next_ground_poll and now < self._next_timer:
                    return
                max_wait_s = 0.0
        self._next_ground_poll = self.wall() + GROUND_POLL_S
        rlist, wlist, timeout = self.select_lists(max_wait_s)
        try:
            readable, writable, _ = select.select(rlist, wlist, [], timeout)
        except InterruptedError:
            return
        self.serve_ready(readable, writable)

    def select_lists(self, max_wait_s: float) -> tuple[list, list, float]:
        """What to wait for: (readable candidates, writable candidates, timeout s). A group of
        vehicles in one process (``mavreact.vehicle.group``) waits for all of theirs at once."""
        sim = self.sim
        sim.poll_connect()
        now = time.perf_counter()
        poll_at = math.inf
        rlist = []
        for lk in self.links:
            if lk.fileno() is None:
                continue
            if lk.flooded(now):  # read after a control step, not a wake-up per datagram
                poll_at = self._next_flood_poll + FLOODED_POLL_S  # (a wake of its own only if no state comes)
                rlist += lk.waitables()[1:]  # its admitted peers' own sockets are still waited on
            else:
                rlist += lk.waitables()
        if sim.fileno() is not None and not sim.want_write():
            rlist.append(sim)
        wlist = [sim] if sim.want_write() else []
        return rlist, wlist, max(0.0, min(max_wait_s, self._next_timer - self.wall(), poll_at - now))

    def serve_ready(self, readable, writable) -> None:
        """Handle what ``select`` found ready (the sim link first), then the timers if due."""
        self.serve_sim(readable, writable)
        self.serve_ground(readable)

    def serve_sim(self, readable, writable) -> None:
        """The sim link's part of ``serve_ready``: connection progress and states (control steps)."""
        sim = self.sim
        if sim in writable:
            sim.finish_connect()
        if sim in readable:
            self._on_sim_readable()

    def serve_ground(self, readable) -> None:
        """The ground links' part of ``serve_ready``, then the timers (telemetry, failsafes) if due."""
        now = time.perf_counter()
        stepped = self._last_step_perf > self._last_ground_perf  # a control step came in this wake-up
        self._last_ground_perf = now
        poll = now >= self._next_flood_poll or (stepped and now >= self._next_flood_poll - 0.5 * FLOODED_POLL_S)
        if poll:
            self._next_flood_poll = now + FLOODED_POLL_S
        for lk in self.links:
            if lk.ready_in(readable) or lk.fileno() is None or (poll and lk.flooded(now)):
                for msg, address in lk.received():
                    self.handle(msg, lk, address)
        now = self.wall()
        if now >= self._next_timer:
            self._timers(now)

    def close(self) -> None:
        """Close the sim link, every ground link and the law log (once; later calls do nothing)."""
        self.sim.close()
        if self.persistence is not None:
            self.persistence.close()  # the last signing timestamps, as the spec asks at shutdown
            self.persistence = None
        self.params.close()  # the last parameter change (--params FILE) written
        if self.law_log is not None:
            self.law_log.close()
        if self.estimator_log is not None:
            self.estimator_log.close()
        self.services.close()
        self.payload.close()
        links, self.links = self.links, []
        for lk in links:
            try:
                lk.close()
            except Exception as exc:
                log.warning("closing link %s failed: %s", lk.name, exc)

    # ------------------------------------------------------------------ ground messages
    def admits(self, inbound: Inbound) -> bool:
        """Does ``inbound`` admit its sender to the link's telemetry list? A HEARTBEAT does; with
        signing on, only a frame with a good, fresh signature."""
        if self.signing is not None:
            return inbound.verdict is self._verdict_good
        return inbound.name == "HEARTBEAT"

    def handle(self, msg, link, address=None) -> None:
        """One ground message (from ``address`` on ``link``) to its handler in the registry."""
        name = msg.get_type()
        handler = self.registry.message(name)
        if handler is None:
            return
        # once per message: the replay check remembers timestamps
        verdict = self.signing.check(msg.get_msgbuf()) if self.signing is not None else None
        inbound = Inbound(msg, link, address, verdict)
        if address is not None and (self.admits(inbound) or link.is_peer(address)):
            link.admit(address)  # admitted by its heartbeat; kept by every valid frame (an upload sends no heartbeats)
        self._answering = inbound  # a request is answered to its sender, admitted or not
        try:
            handler(self.ctx, inbound)
        except (ValueError, TypeError, OverflowError, struct_error) as exc:
            self.rejected += 1
            if self.rejected <= 20:
                log.warning("rejected %s: %s", name, exc)
        except Exception as exc:  # a handler bug on odd input must not take the autopilot down
            self.rejected += 1
            log.warning("%s handler failed: %r", name, exc)
        finally:
            self._answering = None
