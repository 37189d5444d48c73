"""The on-board flight log, as PX4's logger writes it: one ULog file per arming (``SDLOG_MODE``
0, PX4's default: from arming until disarming; 1: from the first state until disarming; 2:
from the first state until the controller stops; -1: off), in the vehicle's log directory
laid out as PX4's ``/fs/microsd/log``: ``<dir>/<YYYY-MM-DD>/<HH_MM_SS>.ulg`` (UTC wall time at
the start of the file).

Topics (PX4's names and fields where PX4 has them), sampled at ``LOG_RATE_HZ`` of sim time:
``vehicle_attitude``, ``vehicle_angular_velocity``, ``vehicle_local_position``,
``vehicle_global_position``, ``vehicle_local_position_setpoint`` (the law's p_d, ṗ_d, p̈_d),
``actuator_motors`` (normalised commands), ``actuator_outputs`` (PWM µs, as SERVO_OUTPUT_RAW),
``sensor_combined`` (the HIL_SENSOR readings), ``vehicle_status`` (arming and PX4 nav state),
``battery_status`` (when the vehicle has a battery) and ``reactive_law`` (thrust T, torque τ,
position error ||p_d - p||, the mission item flown), all at PX4's default-profile attitude rate
(20 Hz; the law's own 50 Hz log is ``--law-csv``). Parameters are logged at the start and on
every change; STATUSTEXTs as ULog text messages. Timestamps are sim time (µs), as PX4 SITL's
lockstep clock.
"""
from __future__ import annotations

import datetime as _dt
import logging
import math
from pathlib import Path

from mavreact.log_file import LogFile
from mavreact.protocol import codec
from mavreact.vehicle.logger.ulog import ULogWriter

log = logging.getLogger(__name__)  # the CLI decides where it goes and how much (-v, -q)

LOG_RATE_HZ = 20.0  # PX4's default logger profile: vehicle_attitude every 50 ms, positions every 100 ms
IDLE_CHECK_US = 1_000_000  # between flights, SDLOG_MODE is looked at once per sim second
SUFFIX = ".ulg"

# PX4's vehicle_status.nav_state of each flight mode (by FlightMode name)
NAV_STATE = {"MANUAL": 0, "ALTCTL": 1, "POSCTL": 2, "MISSION": 3, "HOLD": 4, "RETURN": 5, "ACRO": 10,
             "OFFBOARD": 14, "STABILIZED": 15, "TAKEOFF": 17, "LAND": 18, "FOLLOW_TARGET": 19,
             "PRECLAND": 20, "ORBIT": 21}
ARMING_STANDBY, ARMING_ARMED = 1, 2
_ZERO12 = (0.0,) * 12

F = "float"
TOPICS = {
    "vehicle_attitude": [("uint64_t", "timestamp", 1), (F, "q", 4)],
    "vehicle_angular_velocity": [("uint64_t", "timestamp", 1), (F, "xyz", 3)],
    "vehicle_local_position": [("uint64_t", "timestamp", 1), (F, "x", 1), (F, "y", 1), (F, "z", 1),
                               (F, "vx", 1), (F, "vy", 1), (F, "vz", 1), (F, "heading", 1)],
    "vehicle_global_position": [("uint64_t", "timestamp", 1), ("double", "lat", 1), ("double", "lon", 1),
                                (F, "alt", 1)],
    "vehicle_local_position_setpoint": [("uint64_t", "timestamp", 1), (F, "x", 1), (F, "y", 1), (F, "z", 1),
                                        (F, "vx", 1), (F, "vy", 1), (F, "vz", 1), (F, "acceleration", 3)],
    "actuator_motors": [("uint64_t", "timestamp", 1), (F, "control", 4)],
    "actuator_outputs": [("uint64_t", "timestamp", 1), ("uint32_t", "noutputs", 1), (F, "output", 16)],
    "sensor_combined": [("uint64_t", "timestamp", 1), (F, "gyro_rad", 3), (F, "accelerometer_m_s2", 3)],
    "vehicle_status": [("uint64_t", "timestamp", 1), ("uint8_t", "arming_state", 1), ("uint8_t", "nav_state", 1)],
    "battery_status": [("uint64_t", "timestamp", 1), (F, "voltage_v", 1), (F, "current_a", 1),
                       (F, "discharged_mah", 1), (F, "remaining", 1), ("uint8_t", "warning", 1)],
    "reactive_law": [("uint64_t", "timestamp", 1), (F, "thrust_n", 1), (F, "torque_nm", 3), (F, "pos_err_m", 1),
                     ("int32_t", "mission_item", 1)],
}


def log_path(log_dir: Path, when_utc: _dt.datetime) -> Path:
    """``<dir>/<YYYY-MM-DD>/<HH_MM_SS>.ulg``; a second file in the same second gets ``_1``, ``_2``."""
    day = Path(log_dir) / when_utc.strftime("%Y-%m-%d")
    stem = when_utc.strftime("%H_%M_%S")
    path, n = day / (stem + SUFFIX), 0
    while path.exists():
        n += 1
        path = day / f"{stem}_{n}{SUFFIX}"
    return path


class FlightLogger:
    """A vehicle service (``services.Services``): writes the flight log from the control steps."""

    def __init__(self, log_dir: str | Path, params, sysid: int, clock_utc=None) -> None:
        self.log_dir = Path(log_dir)
        self.params = params
        self.sysid = sysid
        self.clock_utc = clock_utc or (lambda: _dt.datetime.now(_dt.UTC))
        self.writer: ULogWriter | None = None
        self.path: Path | None = None
        self.files_written: list[Path] = []
        self._file = None
        self._period_us = int(1e6 / LOG_RATE_HZ)
        self._next_us = 0
        self._param_version = None
        self._param_values: dict = {}
        self._was_armed = False
        self._failed = False
        self.vehicle = None

    # ------------------------------------------------------------------ file life
    def _mode(self) -> int:
        try:
            return int(self.params["SDLOG_MODE"])
        except KeyError:
            return 0

    def _open(self, t_us: int) -> None:
        path = log_path(self.log_dir, self.clock_utc())
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            self._file = LogFile(path, self._write_failed)
        except OSError as exc:
            self._write_failed(f"{exc.strerror}: not logging to {path}")
            return
        from mavreact import __version__
        self.path = path
        w = ULogWriter(self._file, t_us)
        w.info("sys_name", "mavreact")
        w.info("ver_sw", __version__)
        w.info("ver_hw", "SITL")
        w.info("sys_mcu", "mavreact controller (Python)")
        w.info("sys_uuid", f"mavreact-sysid-{self.sysid}")
        w.info("time_ref_utc", 0)
        self._topics = {name: w.add_topic(name, fields) for name, fields in TOPICS.items()}
        for name in self.params.names:
            spec = self.params.specs[name]
            w.param(name, self.params[name], spec.integer)
        self._param_values = dict(self.params.values)
        self._param_version = self.params.version
        w.start_data()
        if not self._file.failed:
            self.writer = w
        self._next_us = t_us

    def _write_failed(self, text: str) -> None:
        """A write (or the open) failed: this file stops, what it holds is kept (cut to whole
        messages), no other file is started in this run, and it is said once, as PX4's logger
        stops on a write error; the flight goes on."""
        if self._failed:
            return
        self._failed = True
        self.writer = None  # nothing more goes to this file
        log.warning("flight log %s", text)
        if self.vehicle is not None:
            self.vehicle.statustext(f"[logger] {text}", 2)

    def _close(self) -> None:
        if self._file is not None:
            self._file.close()
            self.files_written.append(self.path)
        self._file = self.writer = None

    def close(self) -> None:
        self._close()

    @property
    def active_path(self) -> Path | None:
        """The file being written (None between flights)."""
        return self.path if self.writer is not None else None

    def flush(self) -> None:
        if self._file is not None:
            self._file.flush()

    # ------------------------------------------------------------------ the service hooks
    def on_state(self, state, vehicle) -> None:
        t_us = state.time_usec
        armed = vehicle.autopilot.armed
        if armed is self._was_armed and t_us < self._next_us:
            return  # the common case: nothing to write on this control step
        self.vehicle = vehicle
        if self.writer is None:
            if self._file is not None:  # stopped by a write error
                self._close()
            mode = self._mode()
            if mode >= 0 and not self._failed and (armed and not self._was_armed
                                                   or (mode in (1, 2) and not self.files_written)):
                self._open(t_us)
            else:
                self._next_us = t_us + IDLE_CHECK_US  # look at SDLOG_MODE again in a while
        else:
            mode = self._mode()
            if (mode in (0, 1) and self._was_armed and not armed) or mode < 0:
                self._sample(state, vehicle, t_us)
                self._close()
                self._next_us = t_us + IDLE_CHECK_US
        self._was_armed = armed
        if self.writer is not None and t_us >= self._next_us:
            self._sample(state, vehicle, t_us)

    def text(self, severity: int, text: str) -> None:
        if self.writer is not None and self.vehicle is not None:
            t = self.vehicle.autopilot.state
            self.writer.text(severity, t.time_usec if t is not None else 0, text)

    def _sample(self, state, v, t_us: int) -> None:
        self._next_us = t_us + self._period_us
        w, tp = self.writer, self._topics
        if self.params.version != self._param_version:
            for name, value in self.params.values.items():
                if self._param_values.get(name) != value:
                    w.param(name, value, self.params.specs[name].integer)
            self._param_values = dict(self.params.values)
            self._param_version = self.params.version
        q = state.q
        yaw = math.atan2(2.0 * (q[0] * q[3] + q[1] * q[2]), 1.0 - 2.0 * (q[2] * q[2] + q[3] * q[3]))
        row = w.row
        rows = [row(tp["vehicle_attitude"], t_us, *q),
                row(tp["vehicle_angular_velocity"], t_us, *state.omega_b_rad_s),
                row(tp["vehicle_local_position"], t_us, *state.pos_ned_m, *state.vel_ned_m_s, yaw),
                row(tp["vehicle_global_position"], t_us, state.lat_deg, state.lon_deg, state.alt_m)]
        ref = v.reference
        if ref is not None:
            rows.append(row(tp["vehicle_local_position_setpoint"], t_us, *ref.pos_ned_m, *ref.vel_ned_m_s,
                            *ref.acc_ned_m_s2))
        m0, m1, m2, m3 = v.motors
        pwm = codec.motor_to_pwm_us
        rows.append(row(tp["actuator_motors"], t_us, m0, m1, m2, m3))
        rows.append(row(tp["actuator_outputs"], t_us, 4, pwm(m0), pwm(m1), pwm(m2), pwm(m3), *_ZERO12))
        imu = v.sensors.imu
        if imu is not None:
            rows.append(row(tp["sensor_combined"], imu.time_usec, *imu.gyro_frd_rad_s, *imu.acc_frd_m_s2))
        ap = v.autopilot
        rows.append(row(tp["vehicle_status"], t_us, ARMING_ARMED if ap.armed else ARMING_STANDBY,
                        NAV_STATE.get(ap.mode.name, 0)))
        battery = v.battery
        rows.append(row(tp["battery_status"], t_us, battery.voltage_v, battery.current_a, battery.discharged_mah,
                        battery.remaining, battery.warning))
        out = v.control_output
        if out is not None:
            err = math.dist(ref.pos_ned_m, state.pos_ned_m) if ref is not None else math.nan
            item = v._mission_item_flown()
            rows.append(row(tp["reactive_law"], t_us, out[0], out[1], out[2], out[3], err, item))
        w.write_rows(rows)
