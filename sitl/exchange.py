"""The lockstep exchange without any IO: sim clock, vehicle state, the frames of one state.

``Exchange.frames`` holds the MAVLink bytes describing the current state (``HIL_SENSOR``,
``HIL_GPS`` when due, ``ODOMETRY`` if enabled, ``HIL_STATE_QUATERNION`` last), stamped with
``time_usec``.
``Exchange.answer(controls)`` advances one exchange step, and only when the controls answer
the current state (their ``time_usec`` equals it); anything else is ignored. Sim time is an
integer count of microseconds: it starts at 0 and moves only here, so the same sequence of
controls always gives bit-identical states and frames.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from .air import Air, Weather, motors_steps_in_air_fast
from .airframe import Airframe, load_airframe
from .canopy import canopy_open, steps_under_canopy
from .compiled import wants_jit
from .contract import MAX_INSTANCE, sim_port, vehicle_sysid
from .fastpath import motors_steps
from .geodesy import DEFAULT_HOME, Home
from .local_geodetic import LocalGeodetic
from .model import PlantParams, rotor_wrench
from .motor_faults import (
    MAV_CMD_INJECT_FAILURE,
    MAV_RESULT_ACCEPTED,
    MAV_RESULT_UNSUPPORTED,
    MAV_SEVERITY_CRITICAL,
    MAV_SEVERITY_INFO,
    MAV_SEVERITY_NOTICE,
    MAV_SEVERITY_WARNING,
    MotorFaults,
    impact,
    is_crash,
)
from .rig import Rig
from .sensor_models import RealisticSensors
from .sensors import (
    MAG_FIELD_NED_GAUSS,
    GpsSample,
    ImuSample,
    SensorNoise,
    imu_sample,
    isa_pressure_hpa,
    isa_temperature_c,
    metres_per_degree,
    specific_force_frd,
)
from .truth_log import TRUTH_RATE_HZ, TruthLog
from .wire import (
    GRIPPER_CONTROL_INDEX,
    CommandLong,
    Controls,
    Encoder,
    ParamSet,
    encode_command_ack,
    encode_statustext,
)

SIM_COMPONENT_ID = 51  # MAV_COMP_ID_USER27, the component id jMAVSim uses for the simulator
GPS_RATE_HZ = 10.0
SENSOR_MODES = ("ideal", "realistic")
MIN_NORM = 1e-9


@dataclass(frozen=True)
class SitlConfig:
    """Everything a simulator process needs (SI units; rates in Hz; speed None = max)."""

    instance: int = 0
    airframe: Airframe = field(default_factory=load_airframe)
    rate_hz: float = 250.0
    physics_rate_hz: float = 1000.0
    speed: float | None = 1.0
    home: Home = Home(*DEFAULT_HOME)
    initial_q_nb: tuple = (1.0, 0.0, 0.0, 0.0)
    initial_pos_ned_m: tuple = (0.0, 0.0, 0.0)
    seed: int = 0
    truth_csv: Path | None = None
    sensor_noise: bool = False
    sensors: str = "ideal"  # "ideal" (exact readings) or "realistic" (the airframe's [sensors] error models)
    odometry: bool = False
    payload_kg: float = 0.0  # a load in the gripper, dropped when controls[GRIPPER_CONTROL_INDEX] > 0.5
    gps_offset_us: int = 0  # the GPS fixes come this long after each whole GPS period (modulo the period)
    weather: Weather = Weather()  # the air (``sitl.air``): still, with drag off, by default
    host: str = "127.0.0.1"
    lost_timeout_s: float = 1.0
    hold_at_s: float | None = None  # the gate's first hold (``sitl.gate``, ``--hold-at``); None: none
    block_min: int = 20  # a fleet process (``sitl.fleet_server``): from this many vehicles due together, one block step
    jit: str = "auto"  # the still-air physics compiled (``sitl.compiled``): "auto" in a fleet process, "on", "off"

    @property
    def port(self) -> int:
        return sim_port(self.instance)

    @property
    def sysid(self) -> int:
        """The contract's sysid of this instance (:func:`sitl.contract.vehicle_sysid`)."""
        return vehicle_sysid(self.instance)

    @property
    def period_us(self) -> int:
        return round(1e6 / self.rate_hz)

    @property
    def substeps(self) -> int:
        return round(self.physics_rate_hz / self.rate_hz)

    def __post_init__(self) -> None:
        if not 0 <= self.instance <= MAX_INSTANCE:
            raise ValueError(f"--instance: must be in 0..{MAX_INSTANCE}, got {self.instance}")
        if self.block_min < 1:
            raise ValueError(f"--block-min: must be >= 1, got {self.block_min}")
        wants_jit(self.jit, 1)  # a known --jit
        if self.seed < 0:  # numpy's default_rng takes no negative seed (and says so when a controller connects)
            raise ValueError(f"--seed: must be >= 0, got {self.seed}")
        for name, hz in (("--rate", self.rate_hz), ("--physics-rate", self.physics_rate_hz)):
            if not (math.isfinite(hz) and hz > 0):
                raise ValueError(f"{name}: must be a positive number of Hz, got {hz}")
            if abs(1e6 / hz - round(1e6 / hz)) > 1e-6:
                raise ValueError(f"{name}: {hz:g} Hz is not a whole number of microseconds per step")
        ratio = self.physics_rate_hz / self.rate_hz
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(f"--physics-rate: {self.physics_rate_hz:g} Hz must be a whole multiple of "
                             f"--rate {self.rate_hz:g} Hz")
        if round(1e6 / self.physics_rate_hz) * self.substeps != self.period_us:
            raise ValueError("--physics-rate: physics steps must tile the exchange period in whole microseconds")
        q = self.initial_q_nb
        n = math.sqrt(sum(v * v for v in q)) if all(math.isfinite(v) for v in q) else float("nan")
        if len(q) != 4 or not n > MIN_NORM:
            raise ValueError(f"--initial-attitude: expected a non-zero finite quaternion W,X,Y,Z, got {q}")
        p = self.initial_pos_ned_m
        if len(p) != 3 or not all(math.isfinite(v) for v in p):
            raise ValueError(f"--initial-position: expected three finite numbers N,E,D, got {p}")
        if self.sensors not in SENSOR_MODES:
            raise ValueError(f"--sensors: expected one of {', '.join(SENSOR_MODES)}, got {self.sensors!r}")
        if p[2] > 0.0:
            raise ValueError(f"--initial-position: D = {p[2]:g} m is below the ground (D must be <= 0)")
        if not (math.isfinite(self.payload_kg) and 0.0 <= self.payload_kg <= self.airframe.mass_kg):
            raise ValueError(f"--payload-kg: must be 0..{self.airframe.mass_kg:g} kg (the airframe's mass), "
                             f"got {self.payload_kg}")
        h = self.home
        if not (-90.0 <= h.lat_deg <= 90.0 and -180.0 <= h.lon_deg <= 180.0 and -500.0 <= h.alt_m <= 10000.0):
            raise ValueError(f"--home: expected LAT in [-90, 90], LON in [-180, 180], ALT in [-500, 10000] m, got {tuple(h)}")

    def initial_state(self) -> tuple:
        q = self.initial_q_nb
        n = math.sqrt(sum(v * v for v in q))
        return tuple(float(v) for v in self.initial_pos_ned_m) + tuple(v / n for v in q) + (0.0,) * 10


def _unit(v: float) -> float:
    """``v`` clamped to [0, 1]; NaN becomes 0."""
    return float(v) if 0.0 <= v <= 1.0 else 1.0 if v > 1.0 else 0.0


def sanitize_controls(controls) -> tuple:
    """The first four controls clamped to [0, 1]; NaN (or a missing value) becomes 0."""
    if len(controls) >= 4:  # _unit of each, written out (every vehicle-step)
        a, b, c, d = controls[0], controls[1], controls[2], controls[3]
        return (float(a) if 0.0 <= a <= 1.0 else 1.0 if a > 1.0 else 0.0,
                float(b) if 0.0 <= b <= 1.0 else 1.0 if b > 1.0 else 0.0,
                float(c) if 0.0 <= c <= 1.0 else 1.0 if c > 1.0 else 0.0,
                float(d) if 0.0 <= d <= 1.0 else 1.0 if d > 1.0 else 0.0)
    return tuple(_unit(v) for v in controls) + (0.0,) * (4 - len(controls))


class Exchange:
    """One vehicle in lockstep: state, sim clock, sensor model, frames, optional truth log."""

    def __init__(self, config: SitlConfig, truth: TruthLog | None = None) -> None:
        self.config = config
        self.params = PlantParams.from_airframe(config.airframe)
        # the still-air physics: ``fastpath``'s, or the same compiled (``sitl.compiled``, a fleet's)
        self.motors_steps = motors_steps
        self.x = config.initial_state()
        self.exchanges = 0
        self.period_us = config.period_us
        self.substeps = config.substeps
        self.sub_us = self.period_us // self.substeps
        self.dt_s = 1.0 / config.physics_rate_hz
        self.encoder = Encoder(config.sysid, SIM_COMPONENT_ID)
        self.geo = LocalGeodetic(config.home)
        self.noise = SensorNoise(config.seed) if config.sensor_noise else None
        self.realistic = None
        gps_rate_hz = GPS_RATE_HZ
        if config.sensors == "realistic":
            self.realistic = RealisticSensors(config.airframe.sensors, self.period_us * 1e-6, config.seed)
            gps_rate_hz = config.airframe.sensors.gps_rate_hz
        self._m_per_deg = metres_per_degree(config.home.lat_deg)
        self._home_alt = config.home.alt_m
        self._odometry = config.odometry
        self._mag_ned = MAG_FIELD_NED_GAUSS
        self.gps_period_us = round(1e6 / gps_rate_hz)
        self.next_gps_us = config.gps_offset_us % self.gps_period_us
        self.truth = truth
        self.truth_period_us = round(1e6 / TRUTH_RATE_HZ)
        self.next_truth_us = 0
        self.last_truth_us = -1  # the sim time of the last truth row written
        self.last_controls = (0.0, 0.0, 0.0, 0.0)
        self._v_prev = None  # velocity at the previous exchange (the realistic IMU's delta velocity)
        self.canopy_open = False  # the parachute (``sitl.canopy``): once open, it stays open
        self.payload_attached = config.payload_kg > 0.0  # the gripper's load, part of the mass until released
        if self.payload_attached:
            self.params = self.params._replace(mass=self.params.mass + float(config.payload_kg))
        self.air = Air(config.weather, config.airframe.aero, config.seed)
        self.wind_from_deg = config.weather.wind_from_deg  # SIM_WIND_DIR, kept while the wind is calm
        self.faults = MotorFaults()  # MAV_CMD_INJECT_FAILURE of a motor (``sitl.motor_faults``)
        self.crash: tuple | None = None  # (t_s, vertical m/s, horizontal m/s, tilt deg, N, E) once crashed
        self.outbox = b""  # COMMAND_ACK / STATUSTEXT frames going out with the next state
        self.notices: list[str] = []  # lines for the simulator's stdout (the server prints them)
        self.rig = Rig()  # the calibration fixture (``sitl.rig``): holds or turns the vehicle at rest
        self.log_truth(0)
        self.frames = self._build_frames()

    @property
    def time_usec(self) -> int:
        return self.exchanges * self.period_us

    def answer(self, controls: Controls) -> bool:
        """Apply ``controls`` if they answer the current state; True when sim time advanced."""
        if controls.time_usec != self.time_usec:
            return False
        x_before = self.begin_step(controls)
        self.physics()
        self.end_step(x_before)
        return True

    def begin_step(self, controls: Controls) -> tuple:
        """The first part of ``answer`` (the controls that act, the gripper, the canopy): the
        state before the step, for ``end_step``. Between the two, the physics of the step:
        ``physics()``, or ``sitl.block`` for several vehicles at once (``block_form``)."""
        c = controls.controls
        u = sanitize_controls(c)
        if self.crash is not None:
            u = (0.0, 0.0, 0.0, 0.0)  # the wreck's motors are dead
        elif self.faults.any:
            u = self.faults.apply(u)
        self.last_controls = u
        x_before = self.x
        self._v_prev = (x_before[7], x_before[8], x_before[9])
        if not self.canopy_open and canopy_open(c):
            self.canopy_open = True
        if self.payload_attached and c[GRIPPER_CONTROL_INDEX] > 0.5:
            self.payload_attached = False  # the gripper opened: the load falls away
            self.params = self.params._replace(mass=float(self.config.airframe.mass_kg))
        return x_before

    @property
    def block_form(self) -> str | None:
        """The form of this step's physics for a block of vehicles (``sitl.block``): "still"
        (the drag-free motors model), "air" (moving air or drag on), None (under the canopy:
        this vehicle alone)."""
        if self.canopy_open:
            return None
        return "air" if self.air.active else "still"

    def physics(self) -> None:
        """The step's physics, this vehicle alone (``fastpath``; the canopy's or the air's)."""
        u1, u2, u3, u4 = self.last_controls
        p, dt = self.params, self.dt_s
        if self.canopy_open:
            t = self.time_usec
            for _ in range(self.substeps):
                self.x = steps_under_canopy(self.x, self.last_controls, p, dt, 1)
                t += self.sub_us
                self.log_truth(t)
        elif self.air.active:  # moving air, or drag on: the aerodynamic forces inside every RK4 stage
            air = self.air
            wind = air.advance(self.time_usec * 1e-6, self.x, self.period_us * 1e-6)
            if self.truth is None:
                self.x = motors_steps_in_air_fast(self.x, u1, u2, u3, u4, p, dt, self.substeps, wind, air.aero)
            else:
                t = self.time_usec
                for _ in range(self.substeps):
                    self.x = motors_steps_in_air_fast(self.x, u1, u2, u3, u4, p, dt, 1, wind, air.aero)
                    t += self.sub_us
                    self.log_truth(t)
        elif self.truth is None:
            self.x = self.motors_steps(self.x, u1, u2, u3, u4, p, dt, self.substeps, True)
        else:
            t = self.time_usec
            for _ in range(self.substeps):
                self.x = self.motors_steps(self.x, u1, u2, u3, u4, p, dt, 1, True)
                t += self.sub_us
                self.log_truth(t)

    def end_step(self, x_before: tuple) -> None:
        """The last part of ``answer``: the rig, the impact check, the clock, the next frames."""
        if self.rig.active:
            self.x = self.rig.apply(self.x, self.last_controls, self.period_us * 1e-6)
        elif self.crash is None and not self.canopy_open:  # under the canopy: a recovery, at 4.5 m/s by design
            if x_before[2] < 0.0 and self.x[2] == 0.0:  # a touchdown (``impact`` decides the rest)
                self._check_impact(x_before)
        self.exchanges += 1
        # _build_frames, its choice written out (every vehicle-step)
        self.frames = self._build_frames_plain() if self.noise is None and not self.rig.active \
            else self._build_frames_general()

    def command(self, cmd: CommandLong | ParamSet) -> None:
        """A ``COMMAND_LONG`` from the controller: ``MAV_CMD_INJECT_FAILURE`` of a motor is
        applied; the ``COMMAND_ACK`` (and a STATUSTEXT saying what failed) go out with the next state.
        A ``PARAM_SET`` of SIM_WIND_SPD / SIM_WIND_DIR / SIM_WIND_TURB changes the weather."""
        enc = self.encoder
        if cmd.__class__ is ParamSet:
            self._set_weather_param(cmd)
            return
        if cmd.command != MAV_CMD_INJECT_FAILURE:
            self.outbox += encode_command_ack(enc, cmd.command, MAV_RESULT_UNSUPPORTED)
            return
        result, text = self.faults.inject(cmd.params, self.x[13:17], self.params.s_max)
        self.outbox += encode_command_ack(enc, cmd.command, result)
        if result == MAV_RESULT_ACCEPTED:
            self.outbox += encode_statustext(enc, MAV_SEVERITY_WARNING if "ok" not in text.split()
                                             else MAV_SEVERITY_INFO, text)
        self.notices.append(f"sitl: {text} at t={self.time_usec / 1e6:.3f}s")

    def _set_weather_param(self, m: ParamSet) -> None:
        try:
            w = self.air.weather.with_sim_param(m.name, m.value, self.wind_from_deg)
        except ValueError as exc:
            self.outbox += encode_statustext(self.encoder, MAV_SEVERITY_WARNING, f"sim: {exc}"[:50])
            return
        if m.name == "SIM_WIND_DIR":
            self.wind_from_deg = m.value % 360.0
        self.air.set_weather(w)
        text = f"sim: wind {w.wind_speed_m_s:.1f} m/s from {self.wind_from_deg:.0f} deg, turb {w.turbulence}"
        self.outbox += encode_statustext(self.encoder, MAV_SEVERITY_INFO, text)
        self.notices.append(f"sitl: {m.name} = {m.value:g}: {text[5:]} at t={self.time_usec / 1e6:.3f}s")

    def _check_impact(self, x_before) -> None:
        hit = impact(x_before, self.x)
        if hit is None or not is_crash(*hit):
            return
        vz, vh, tilt = hit
        t = (self.time_usec + self.period_us) / 1e6
        self.crash = (t, vz, vh, tilt, self.x[0], self.x[1])
        t_us = self.time_usec + self.period_us
        if self.truth is not None and self.last_truth_us < t_us:  # the impact's own row, off the 100 Hz grid:
            x = self.x  # the log names the crash even if the simulator is stopped at once
            self.truth.write(t, x, rotor_wrench(x[13], x[14], x[15], x[16], self.params), self.air.wind_ned_m_s, True)
            self.last_truth_us = t_us
        text = f"crash: hit ground {vz:.1f} m/s, tilt {tilt:.0f} deg"
        self.outbox += encode_statustext(self.encoder, MAV_SEVERITY_CRITICAL, text)
        self.notices.append(f"sitl: {text}, {vh:.1f} m/s across, at N {self.x[0]:.2f} E {self.x[1]:.2f} "
                            f"m t={t:.3f}s")

    def report_speed(self, text: str, behind: bool) -> None:
        """The pacer's word on keeping up (``Pacer.keeping_up``): a STATUSTEXT with the
        next state and a line for the simulator's stdout. A notice, not a warning: the vehicle is
        not at fault, and a ground tool that reports the vehicle's last warning as the reason for
        a refusal (``fly``) must not name this."""
        self.outbox += encode_statustext(self.encoder, MAV_SEVERITY_NOTICE if behind else MAV_SEVERITY_INFO, text)
        self.notices.append(f"sitl {self.config.instance}: {text}"
                            + (" (this machine cannot keep up; lockstep slows the simulation)" if behind else "")
                            + f" at t={self.time_usec / 1e6:.3f}s")

    def prepare(self) -> None:
        """Work for the next exchange that does not wait for its controls (the realistic
        sensors' noise draws): the server calls it once the frames are out."""
        if self.realistic is not None:
            self.realistic.prepare()

    def log_truth(self, t_us: int) -> None:
        if self.truth is None or t_us < self.next_truth_us:
            return
        x = self.x
        self.truth.write(t_us / 1e6, x, rotor_wrench(x[13], x[14], x[15], x[16], self.params), self.air.wind_ned_m_s,
                         self.crash is not None)
        self.last_truth_us = t_us
        while self.next_truth_us <= t_us:
            self.next_truth_us += self.truth_period_us

    def _build_frames(self) -> bytes:
        if self.noise is None and not self.rig.active:
            return self._build_frames_plain()
        return self._build_frames_general()

    def _build_frames_general(self) -> bytes:
        x, p, t, enc = self.x, self.params, self.time_usec, self.encoder
        out = self.outbox
        self.outbox = b""
        s1, s2, s3, s4 = x[13], x[14], x[15], x[16]
        thrust = p.c_t * (s1 * s1 + s2 * s2 + s3 * s3 + s4 * s4)
        q = (x[3], x[4], x[5], x[6])
        home_alt = self.config.home.alt_m
        imu = imu_sample(x, thrust, p.mass, p.g, home_alt)
        if self.rig.active:  # held at rest: gravity's specific force alone
            imu = imu._replace(acc_frd_m_s2=specific_force_frd(q, (0.0, 0.0, 0.0), p.g))
        acc_true = imu.acc_frd_m_s2
        if self.realistic is not None:
            vp = self._v_prev
            acc = acc_true
            if vp is not None:
                # a real IMU integrates: the specific force of the velocity change over the
                # exchange, which also carries the ground's impulse at touchdown
                k = 1e6 / self.period_us
                acc = specific_force_frd(q, ((x[7] - vp[0]) * k, (x[8] - vp[1]) * k, (x[9] - vp[2]) * k), p.g)
            imu = ImuSample(*self.realistic.readings(acc, imu.gyro_frd_rad_s, imu.mag_frd_gauss,
                                                     imu.abs_pressure_hpa), imu.temperature_c)
        if self.noise is not None:
            imu = self.noise.imu(imu)
        out += enc.hil_sensor(t, imu.acc_frd_m_s2, imu.gyro_frd_rad_s, imu.mag_frd_gauss,
                             imu.abs_pressure_hpa, imu.pressure_alt_m, imu.temperature_c)
        lat, lon, alt = self.geo.to_geodetic(x[0], x[1], x[2])
        vel = (x[7], x[8], x[9])
        if t >= self.next_gps_us:
            gps = GpsSample(lat, lon, alt, vel)
            r = self.realistic
            if r is not None:
                gps = r.gps(gps, *self._m_per_deg)
            if self.noise is not None:
                gps = self.noise.gps(gps, *self._m_per_deg)
            if r is None:
                out += enc.hil_gps(t, gps.lat_deg, gps.lon_deg, gps.alt_m, gps.vel_ned_m_s)
            else:
                spec = r.spec
                out += enc.hil_gps(t, gps.lat_deg, gps.lon_deg, gps.alt_m, gps.vel_ned_m_s, r.eph_cm, r.epv_cm,
                                   spec.gps_satellites, spec.gps_fix_type)
            while self.next_gps_us <= t:
                self.next_gps_us += self.gps_period_us
        if self.config.odometry:
            out += enc.odometry(t, (x[0], x[1], x[2]), q, vel, (x[10], x[11], x[12]))
        out += enc.hil_state_quaternion(t, q, (x[10], x[11], x[12]), lat, lon, alt, vel, acc_true)
        return out

    def _build_frames_plain(self) -> bytes:
        """``_build_frames`` off the rig and without the white-noise model (every exchange of a
        flight): the same numbers in the same order, ``imu_sample``, ``ned_to_frd`` and the
        readings written out on the state's own numbers, the frames packed whole
        (``tests/unit/sitl/test_exchange.py`` holds it to the general path's bytes)."""
        p, enc = self.params, self.encoder
        pn, pe, pd, qw, qx, qy, qz, vn, ve, vd, wx, wy, wz, s1, s2, s3, s4 = self.x
        t = self.exchanges * self.period_us
        out = self.outbox
        if out:
            self.outbox = b""
        g = p.g
        cx, cy, cz = -qx, -qy, -qz  # ned_to_frd's conjugate of q
        # sensors.imu_sample: acceleration_ned's specific force, the field, the ISA barometer
        a = p.c_t * (s1 * s1 + s2 * s2 + s3 * s3 + s4 * s4) / p.mass
        ad = g - a * (1.0 - 2.0 * (qx * qx + qy * qy))
        if pd >= 0.0 and ad >= 0.0:
            fx, fy, fz = 0.0, 0.0, 0.0 - g
        else:
            fx, fy, fz = -a * (2.0 * (qx * qz + qw * qy)), -a * (2.0 * (qy * qz - qw * qx)), ad - g
        tx, ty, tz = 2.0 * (cy * fz - cz * fy), 2.0 * (cz * fx - cx * fz), 2.0 * (cx * fy - cy * fx)
        a0 = fx + qw * tx + (cy * tz - cz * ty)
        a1 = fy + qw * ty + (cz * tx - cx * tz)
        a2 = fz + qw * tz + (cx * ty - cy * tx)
        fx, fy, fz = self._mag_ned
        tx, ty, tz = 2.0 * (cy * fz - cz * fy), 2.0 * (cz * fx - cx * fz), 2.0 * (cx * fy - cy * fx)
        mx = fx + qw * tx + (cy * tz - cz * ty)
        my = fy + qw * ty + (cz * tx - cx * tz)
        mz = fz + qw * tz + (cx * ty - cy * tx)
        alt = self._home_alt - pd
        pressure = isa_pressure_hpa(alt)
        r = self.realistic
        if r is None:
            out += enc.hil_sensor_values(t, a0, a1, a2, wx, wy, wz, mx, my, mz, pressure, alt, isa_temperature_c(alt))
        else:
            vp = self._v_prev
            if vp is None:
                out += enc.hil_sensor_values(t, *r.readings_values(a0, a1, a2, wx, wy, wz, mx, my, mz, pressure),
                                             isa_temperature_c(alt))
            else:  # the specific force of the velocity change over the exchange (as above)
                k = 1e6 / self.period_us
                fx, fy, fz = (vn - vp[0]) * k, (ve - vp[1]) * k, (vd - vp[2]) * k - g
                tx, ty, tz = 2.0 * (cy * fz - cz * fy), 2.0 * (cz * fx - cx * fz), 2.0 * (cx * fy - cy * fx)
                out += enc.hil_sensor_values(t, *r.readings_values(
                    fx + qw * tx + (cy * tz - cz * ty), fy + qw * ty + (cz * tx - cx * tz),
                    fz + qw * tz + (cx * ty - cy * tx), wx, wy, wz, mx, my, mz, pressure), isa_temperature_c(alt))
        lat, lon, galt = self.geo.to_geodetic(pn, pe, pd)
        if t >= self.next_gps_us:
            vel = (vn, ve, vd)
            if r is None:
                out += enc.hil_gps(t, lat, lon, galt, vel)
            else:
                gps = r.gps(GpsSample(lat, lon, galt, vel), *self._m_per_deg)
                spec = r.spec
                out += enc.hil_gps(t, gps.lat_deg, gps.lon_deg, gps.alt_m, gps.vel_ned_m_s, r.eph_cm, r.epv_cm,
                                   spec.gps_satellites, spec.gps_fix_type)
            while self.next_gps_us <= t:
                self.next_gps_us += self.gps_period_us
        if self._odometry:
            out += enc.odometry(t, (pn, pe, pd), (qw, qx, qy, qz), (vn, ve, vd), (wx, wy, wz))
        return out + enc.hil_state_quaternion_values(t, qw, qx, qy, qz, wx, wy, wz, lat, lon, galt, vn, ve, vd,
                                                     a0, a1, a2)
