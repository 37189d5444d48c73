"""The vehicle's parameter table: the reactive law's gains, the mixer's rotor model and the
flight limits, each with a default, a valid range and a unit.

Names follow PX4 where PX4 has the parameter (``MPC_*``, ``MIS_*``, ``RTL_*``, ``COM_*``);
the reactive law's own parameters carry a ``RCT_`` prefix, the mixer's ``MIX_``. Each parameter
has a type, as PX4's do: ``integer=True`` declares ``MAV_PARAM_TYPE_INT32`` (enumerations, flags,
ids), otherwise ``MAV_PARAM_TYPE_REAL32``. On the wire an INT32 travels byte-wise in the float
field (PX4's ``MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE``: the int32's four bytes, not its
value cast to float), see ``mavreact.protocol.param_wire``. A change is visible to
the next control step: consumers read ``table.version`` and rebuild what depends on it.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from pathlib import Path

from mavreact.atomic_file import LatestWriter
from mavreact.control.controllers import ControllerConfig, ControllerName
from mavreact.control.feedforward import DEFAULT_FEEDFORWARD, FeedForward
from mavreact.control.gains import Gains, Saturation, ThrustLaw
from mavreact.control.mixer import PAPER_QUAD_GEOMETRY, MixerGeometry
from mavreact.control.se3 import LEE2010, SE3Gains
from mavreact.errors import UserError
from mavreact.estimation.params import SPECS as _ESTIMATOR_SPECS
from mavreact.protocol.param_wire import (
    MAV_PARAM_TYPE_INT32,
    MAV_PARAM_TYPE_REAL32,
)
from mavreact.vehicle.services import battery
from mavreact.vehicle.services.dataman import write_atomic
from mavreact.vehicle.simlink import correction as sensor_cal
from mavreact.vehicle.simlink import weather as sim_weather


@dataclass(frozen=True)
class ParamSpec:
    name: str
    default: float
    min: float
    max: float
    unit: str
    description: str
    integer: bool = False

    @property
    def param_type(self) -> int:
        """The declared MAV_PARAM_TYPE: INT32 for integers, REAL32 otherwise."""
        return MAV_PARAM_TYPE_INT32 if self.integer else MAV_PARAM_TYPE_REAL32

    def coerce(self, value: float) -> float:
        """The stored form of a valid value: an ``int`` for INT32, a float for REAL32 (kept in
        double precision: the defaults are the paper's exact gains; the wire rounds to float32)."""
        return int(value) if self.integer else float(value)

    def check(self, value: float) -> str | None:
        """None if ``value`` is valid, else a one-line reason."""
        if not math.isfinite(value):
            return f"{self.name} must be finite, got {value!r}"
        if value < self.min or value > self.max:
            return f"{self.name}={value:g} outside [{self.min:g}, {self.max:g}] {self.unit}".rstrip()
        if self.integer and value != int(value):
            return f"{self.name} must be an integer, got {value:g}"
        return None


_g = Gains()
_m = PAPER_QUAD_GEOMETRY
_ff = DEFAULT_FEEDFORWARD
_se3 = LEE2010

SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("RCT_KP", _g.k_p, 0.01, 50.0, "1/s", "reactive law k_p (eq. 16/34)"),
    ParamSpec("RCT_KD", _g.k_d, 0.01, 50.0, "N s/m", "reactive law k_d = k_v (eq. 16/34)"),
    ParamSpec("RCT_KW", _g.k_omega, 0.01, 50.0, "N m s/rad", "body-rate damping k_omega (eq. 21)"),
    ParamSpec("RCT_ALPHA", _g.alpha, 0.1, 100.0, "N", "saturation bound alpha (eq. 19/20)"),
    ParamSpec("RCT_DELTA", _g.delta, 1e-4, 10.0, "N", "direction regulariser Delta (eq. 19/20)"),
    ParamSpec("RCT_KF", _g.k_f, 0.01, 10.0, "1/N", "saturation rate k_f (eq. 19)"),
    ParamSpec("RCT_KE", _g.k_e, 0.01, 50.0, "N m", "heading gain k_e (case 2 yaw law)"),
    ParamSpec("RCT_THR_LAW", 0, 0, 1, "", "thrust law: 0 norm (eq. 32), 1 projection (eq. 31)", True),
    ParamSpec("RCT_SAT", 0, 0, 1, "", "saturation: 0 exponential (eq. 19), 1 hard (eq. 20)", True),
    ParamSpec("RCT_MASS", 4.34, 0.1, 100.0, "kg", "vehicle mass the law uses"),
    ParamSpec("RCT_YAW_HOLD", 1, 0, 1, "", "1: hold the heading (yaw law), 0: damp yaw rate only", True),
    ParamSpec("RCT_KI", 0.0, 0.0, 6.0, "N/(m s)",
              "integral term k_i of the reactive laws (0: off, the paper's law; mavreact.control.integral)"),
    ParamSpec("RCT_IMAX", 30.0, 0.1, 100.0, "N", "the integral term's bound |I| (anti-windup clamp)"),
    ParamSpec("RCT_CTRL", 0, 0, 2, "", "controller: 0 reactive (paper), 1 reactive with feed-forward, 2 SE(3) (Lee 2010)",
              True),
    ParamSpec("RCT_FF_WMAX", _ff.rate_max_rad_s, 0.0, 10.0, "rad/s", "feed-forward body rate cap (RCT_CTRL 1)"),
    ParamSpec("RCT_FF_TMAX", _ff.torque_max_nm, 0.0, 10.0, "N m", "feed-forward torque cap (RCT_CTRL 1)"),
    ParamSpec("RCT_FF_KP", _ff.k_p, 0.01, 50.0, "1/s", "feed-forward law's tracking k_p (eq. 34, RCT_CTRL 1)"),
    ParamSpec("RCT_FF_KD", _ff.k_d, 0.01, 100.0, "N s/m", "feed-forward law's tracking k_d (eq. 34, RCT_CTRL 1)"),
    ParamSpec("RCT_FF_KA", _ff.k_a, 0.01, 50.0, "", "feed-forward law's injection gain k_a (1: the paper's, RCT_CTRL 1)"),
    ParamSpec("RCT_FF_AMAX", _ff.accel_max_m_s2, 0.1, 100.0, "m/s^2", "feed-forward law's cap on the feedback force / m (RCT_CTRL 1)"),
    ParamSpec("RCT_JXX", _se3.inertia_kg_m2[0], 1e-4, 100.0, "kg m^2", "inertia J_xx the feed-forward and SE(3) assume"),
    ParamSpec("RCT_JYY", _se3.inertia_kg_m2[1], 1e-4, 100.0, "kg m^2", "inertia J_yy the feed-forward and SE(3) assume"),
    ParamSpec("RCT_JZZ", _se3.inertia_kg_m2[2], 1e-4, 100.0, "kg m^2", "inertia J_zz the feed-forward and SE(3) assume"),
    ParamSpec("SE3_KX", _se3.k_x_per_kg, 0.01, 200.0, "N/m/kg", "SE(3) position gain k_x / m (Lee 2010: 16)"),
    ParamSpec("SE3_KV", _se3.k_v_per_kg, 0.01, 200.0, "N s/m/kg", "SE(3) velocity gain k_v / m (Lee 2010: 5.6)"),
    ParamSpec("SE3_KR", _se3.k_r, 0.01, 200.0, "N m/rad", "SE(3) attitude gain k_R (Lee 2010: 8.81)"),
    ParamSpec("SE3_KW", _se3.k_omega, 0.01, 200.0, "N m s/rad", "SE(3) rate gain k_Omega (Lee 2010: 2.54)"),
    ParamSpec("MIX_CT", _m.thrust_coefficient_n_per_rad_s2, 1e-7, 1e-2, "N/(rad/s)^2", "rotor thrust coefficient c_T"),
    ParamSpec("MIX_CQ", _m.torque_coefficient_nm_per_rad_s2, 1e-9, 1e-3, "N m/(rad/s)^2", "rotor torque coefficient c_Q"),
    ParamSpec("MIX_ARM", _m.arm_length_m, 0.01, 5.0, "m", "arm length d_r"),
    ParamSpec("MIX_SMIN", _m.rotor_speed_min_rad_s, 0.0, 5000.0, "rad/s", "rotor speed at command 0"),
    ParamSpec("MIX_SMAX", _m.rotor_speed_max_rad_s, 1.0, 10000.0, "rad/s", "rotor speed at command 1"),
    ParamSpec("MPC_XY_CRUISE", 5.0, 0.1, 30.0, "m/s", "horizontal speed of auto modes"),
    ParamSpec("MPC_Z_V_AUTO_UP", 3.0, 0.1, 10.0, "m/s", "climb speed of auto modes"),
    ParamSpec("MPC_Z_V_AUTO_DN", 1.5, 0.1, 10.0, "m/s", "descent speed of auto modes"),
    ParamSpec("MPC_ACC_HOR", 3.0, 0.1, 20.0, "m/s^2", "acceleration limit of auto trajectories"),
    ParamSpec("MPC_JERK_AUTO", 4.0, 0.1, 100.0, "m/s^3", "jerk limit of auto trajectories"),
    ParamSpec("MPC_TKO_SPEED", 1.5, 0.1, 10.0, "m/s", "takeoff climb speed"),
    ParamSpec("MPC_LAND_SPEED", 0.7, 0.1, 5.0, "m/s", "landing descent speed"),
    ParamSpec("MIS_TAKEOFF_ALT", 2.5, 0.5, 500.0, "m", "takeoff altitude above home"),
    ParamSpec("RTL_RETURN_ALT", 30.0, 0.0, 500.0, "m", "return altitude above home"),
    ParamSpec("RTL_TYPE", 0, 0, 6, "", "return destination: 0 closest of home/rally, 1 mission landing or rally, "
              "2 mission path to landing else reverse, 3 closest of home/rally/mission landing, "
              "4 mission path, closest of landing or home, 5 rally points only, 6 home (no battery: as 0)", True),
    ParamSpec("GF_ACTION", 2, 0, 5, "", "geofence breach action: 0 none, 1 warning, 2 hold, 3 return, "
              "4 terminate (motors off), 5 land", True),
    ParamSpec("GF_MAX_HOR_DIST", 0.0, 0.0, 10000.0, "m", "geofence: max horizontal distance from home (0: off)"),
    ParamSpec("GF_MAX_VER_DIST", 0.0, 0.0, 10000.0, "m", "geofence: max height above home (0: off)"),
    ParamSpec("GF_PREDICT", 1, 0, 1, "", "geofence: 1 act on the breach predicted from velocity and braking "
              "distance, 0 on the breach itself", True),
    ParamSpec("NAV_ACC_RAD", 2.0, 0.05, 200.0, "m", "acceptance radius of waypoints"),
    ParamSpec("COM_DISARM_LAND", 2.0, 0.0, 60.0, "s", "auto-disarm this long after touchdown"),
    ParamSpec("COM_DISARM_PRFLT", 10.0, 0.0, 600.0, "s", "auto-disarm if not taken off after arming"),
    ParamSpec("COM_OF_LOSS_T", 1.0, 0.0, 60.0, "s",
              "offboard: the last set-point must be younger than this to enter or stay in offboard (wall time)"),
    ParamSpec("COM_DL_LOSS_T", 10.0, 0.0, 300.0, "s",
              "ground-station heartbeat loss before a mission/offboard flight returns (wall time; 0: off)"),
    ParamSpec("LNDMC_Z_VEL_MAX", 0.25, 0.01, 5.0, "m/s", "vertical speed below which a landing is touchdown"),
    # flight modes for MAVSDK / QGC (offboard, orbit, follow-me, manual sticks): PX4's names and defaults
    ParamSpec("MPC_XY_VEL_MAX", 12.0, 0.0, 20.0, "m/s", "horizontal speed cap of offboard and manual modes"),
    ParamSpec("MPC_Z_VEL_MAX_UP", 3.0, 0.5, 8.0, "m/s", "climb speed cap of offboard and manual modes"),
    ParamSpec("MPC_Z_VEL_MAX_DN", 1.5, 0.5, 4.0, "m/s", "descent speed cap of offboard and manual modes"),
    ParamSpec("MPC_TILTMAX_AIR", 45.0, 20.0, 89.0, "deg", "flight envelope: tilt limit of the thrust direction, every controller and mode"),
    ParamSpec("MPC_THR_MIN", 0.12, 0.05, 1.0, "", "flight envelope: least collective thrust (of full thrust)"),
    ParamSpec("MPC_THR_MAX", 1.0, 0.0, 1.0, "", "flight envelope: most collective thrust (of full thrust)"),
    ParamSpec("FD_FAIL_R", 60.0, 0.0, 180.0, "deg", "failure detector: roll beyond this is an attitude failure (0: off)"),
    ParamSpec("FD_FAIL_P", 60.0, 0.0, 180.0, "deg", "failure detector: pitch beyond this is an attitude failure (0: off)"),
    ParamSpec("FD_FAIL_R_TTRI", 0.3, 0.02, 5.0, "s", "failure detector: roll beyond FD_FAIL_R this long triggers"),
    ParamSpec("FD_FAIL_P_TTRI", 0.3, 0.02, 5.0, "s", "failure detector: pitch beyond FD_FAIL_P this long triggers"),
    ParamSpec("CBRK_FLIGHTTERM", 121212, 0, 121212, "", "flight termination circuit breaker: 121212 off (an attitude failure warns)", True),
    ParamSpec("COM_SPOOLUP_TIME", 1.0, 0.0, 30.0, "s", "an attitude failure within this + 3 s of arming disarms"),
    ParamSpec("MPC_ACC_UP_MAX", 4.0, 2.0, 15.0, "m/s^2", "upward acceleration cap"),
    ParamSpec("MPC_ACC_DOWN_MAX", 3.0, 2.0, 15.0, "m/s^2", "downward acceleration cap"),
    ParamSpec("MPC_XY_P", 0.95, 0.0, 2.0, "1/s", "position gain: offboard/follow position error to velocity"),
    ParamSpec("MPC_Z_P", 1.0, 0.1, 1.5, "1/s", "vertical position gain: position error to velocity"),
    ParamSpec("MPC_VEL_MANUAL", 10.0, 3.0, 20.0, "m/s", "position mode: horizontal speed at full stick"),
    ParamSpec("MPC_MAN_TILT_MAX", 35.0, 0.0, 90.0, "deg", "altitude/stabilized mode: tilt at full stick"),
    ParamSpec("MPC_MAN_Y_MAX", 150.0, 0.0, 400.0, "deg/s", "manual modes: yaw rate at full stick"),
    ParamSpec("MPC_HOLD_DZ", 0.1, 0.0, 1.0, "", "manual modes: stick deadzone"),
    ParamSpec("MPC_XY_MAN_EXPO", 0.6, 0.0, 1.0, "", "position mode: horizontal stick expo"),
    ParamSpec("MPC_Z_MAN_EXPO", 0.6, 0.0, 1.0, "", "position/altitude mode: throttle stick expo"),
    ParamSpec("MPC_YAW_EXPO", 0.6, 0.0, 1.0, "", "manual modes: yaw stick expo"),
    ParamSpec("MPC_THR_HOVER", 0.5, 0.1, 0.8, "", "stabilized mode: normalised thrust at mid throttle"),
    ParamSpec("MPC_MANTHR_MIN", 0.08, 0.0, 1.0, "", "stabilized mode: normalised thrust at zero throttle"),
    ParamSpec("COM_RC_LOSS_T", 0.5, 0.0, 35.0, "s", "manual modes: MANUAL_CONTROL older than this is lost (wall time)"),
    ParamSpec("NAV_RCL_ACT", 2, 0, 3, "", "manual-control loss in a manual mode: 0 none, 1 hold, 2 return, 3 land",
              True),
    ParamSpec("MC_ORBIT_RAD_MAX", 1000.0, 1.0, 10000.0, "m", "largest orbit radius DO_ORBIT accepts"),
    ParamSpec("FLW_TGT_HT", 8.0, 8.0, 1000.0, "m", "follow-me: height above home (or the target)"),
    ParamSpec("FLW_TGT_DST", 8.0, 1.0, 1000.0, "m", "follow-me: horizontal distance from the target"),
    ParamSpec("FLW_TGT_FA", 180.0, -180.0, 180.0, "deg",
              "follow-me: angle from the target's course, clockwise (0 in front, 180 behind)"),
    ParamSpec("FLW_TGT_RS", 0.1, 0.0, 1.0, "", "follow-me: target filter, lower is more responsive"),
    ParamSpec("FLW_TGT_ALT_M", 0, 0, 2, "", "follow-me altitude: 0 above home, 1 above terrain, 2 target's", True),
    ParamSpec("FLW_TGT_MAX_VEL", 5.0, 0.0, 20.0, "m/s", "follow-me: tangential speed cap around the target"),
    ParamSpec("SDLOG_MODE", 0, -1, 2, "", "flight log: 0 arm to disarm, 1 boot to disarm, 2 boot to shutdown, -1 off",
              True),
    # what QGroundControl requires of a PX4 vehicle (PX4's mavlink_parameters.cpp lists them)
    ParamSpec("SYS_PARAM_VER", 1, 0, 2 ** 31 - 1, "", "parameter set version", True),
    ParamSpec("UAVCAN_ENABLE", 0, 0, 3, "", "UAVCAN/DroneCAN (0: off, no CAN bus here)", True),
    # sensor calibration, PX4's names (mavreact.vehicle.simlink.correction applies them)
    *(ParamSpec(*row) for row in sensor_cal.param_rows()),
    # the simulated battery and PX4's low-battery failsafe (mavreact.vehicle.services.battery)
    *(ParamSpec(*row) for row in battery.param_rows()),
    # the simulator's weather, ArduPilot's SIM_WIND_* names (mavreact.vehicle.simlink.weather)
    *(ParamSpec(*row) for row in sim_weather.param_rows()),
) + tuple(ParamSpec(*row) for row in _ESTIMATOR_SPECS)  # EKF2_*, COM_ARM_EKF_*, SYS_FAILURE_EN
SPECS_BY_NAME: dict[str, ParamSpec] = {s.name: s for s in SPECS}


def checked_value(spec: ParamSpec, text: str) -> float:
    """``text`` read as a value of ``spec``, coerced to its type: ValueError saying why not
    (not a number, not finite, out of range, not an integer). Callers add where it came from."""
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{spec.name} value {text!r} is not a number") from None
    reason = spec.check(value)
    if reason is not None:
        raise ValueError(reason)
    return spec.coerce(value)


class SetResult(enum.Enum):
    OK = "ok"
    UNKNOWN = "unknown"
    REFUSED = "refused"          # outside the range (or not finite / not an integer)
    WRONG_TYPE = "wrong type"    # a PARAM_SET whose param_type is not the declared one


class ParamTable:
    """Ordered parameter values with validation; ``version`` counts accepted changes."""

    def __init__(self, specs: tuple[ParamSpec, ...] = SPECS, path: str | Path | None = None,
                 sysid: int = 1, defaults: dict | None = None, writer=None) -> None:
        """``defaults``: values that replace the built-in defaults (an airframe's battery), before
        the file at ``path`` is loaded over them. ``writer``: the ``atomic_file.LatestWriter`` that
        saves ``path`` after each change (None: one of the table's own; the control loop that
        handles a PARAM_SET never waits for the disk, as PX4 saves its parameters off the
        control path)."""
        self.specs = {s.name: s for s in specs}
        self.names = [s.name for s in specs]
        self.values = {s.name: s.coerce(s.default) for s in specs}
        self.values.update(defaults or {})
        self.sysid = sysid  # the vehicle id written in the parameter file (QGC's column 1)
        self.version = 0
        self.path = Path(path) if path is not None else None
        self._own_writer = writer is None and self.path is not None
        self.writer = LatestWriter("params-writer") if self._own_writer else writer
        self._derived: tuple | None = None
        if self.path is not None and self.path.exists():
            self.values.update(load_file(self.path, self.specs))

    def __getitem__(self, name: str) -> float:
        return self.values[name]

    def __len__(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        return self.names.index(name)

    def set(self, name: str, value: float, param_type: int | None = None) -> tuple[SetResult, str]:
        """Set one value; returns (result, reason). ``param_type`` (a PARAM_SET's) must be the
        declared type when given. A refused value leaves the table as it was."""
        spec = self.specs.get(name)
        if spec is None:
            return SetResult.UNKNOWN, f"unknown parameter {name!r}"
        if param_type is not None and param_type != spec.param_type:
            declared = "INT32" if spec.integer else "REAL32"
            return SetResult.WRONG_TYPE, f"{name} is {declared}, got MAV_PARAM_TYPE {param_type}"
        value = float(value)
        reason = spec.check(value)
        if reason is not None:
            return SetResult.REFUSED, reason
        value = spec.coerce(value)
        if self.values[name] != value:
            self.values[name] = value
            self.version += 1
            self._derived = None
            if self.path is not None:
                self.writer.hand(self.path, file_text(self))
        return SetResult.OK, ""

    def close(self) -> None:
        """Write the last change and stop the table's own writer (at exit)."""
        if self._own_writer:
            self.writer.close()

    # what the control loop needs, rebuilt after a change
    def _build(self) -> tuple:
        v = self.values
        gains = Gains(k_p=v["RCT_KP"], k_d=v["RCT_KD"], k_omega=v["RCT_KW"], alpha=v["RCT_ALPHA"],
                      delta=v["RCT_DELTA"], k_f=v["RCT_KF"], k_e=v["RCT_KE"],
                      thrust_law=ThrustLaw.PROJ if v["RCT_THR_LAW"] == 1 else ThrustLaw.NORM,
                      saturation=Saturation.HARD if v["RCT_SAT"] == 1 else Saturation.EXP)
        geometry = MixerGeometry(v["MIX_CT"], v["MIX_CQ"], v["MIX_ARM"], v["MIX_SMIN"], max(v["MIX_SMAX"], v["MIX_SMIN"] + 1.0))
        inertia = (v["RCT_JXX"], v["RCT_JYY"], v["RCT_JZZ"])
        controller = ControllerConfig(
            ControllerName.from_code(int(v["RCT_CTRL"])), gains,
            FeedForward(inertia, v["RCT_FF_WMAX"], v["RCT_FF_TMAX"], v["RCT_FF_KP"], v["RCT_FF_KD"], v["RCT_FF_KA"],
                        v["RCT_FF_AMAX"]),
            SE3Gains(v["SE3_KX"], v["SE3_KV"], v["SE3_KR"], v["SE3_KW"], inertia))
        from mavreact.control.attitude import max_thrust_n
        from mavreact.control.envelope import Envelope
        envelope = Envelope.from_params(v["MPC_TILTMAX_AIR"], v["MPC_THR_MIN"], v["MPC_THR_MAX"], max_thrust_n(geometry))
        return gains, geometry, controller, envelope

    @property
    def gains(self) -> Gains:
        if self._derived is None:
            self._derived = self._build()
        return self._derived[0]

    @property
    def mixer_geometry(self) -> MixerGeometry:
        if self._derived is None:
            self._derived = self._build()
        return self._derived[1]

    @property
    def controller(self) -> ControllerConfig:
        """The controller ``RCT_CTRL`` selects, with its settings (``mavreact.control.controllers``)."""
        if self._derived is None:
            self._derived = self._build()
        return self._derived[2]

    @property
    def envelope(self):
        """The flight envelope (``mavreact.control.envelope.Envelope``) of ``MPC_TILTMAX_AIR``,
        ``MPC_THR_MIN`` and ``MPC_THR_MAX``."""
        if self._derived is None:
            self._derived = self._build()
        return self._derived[3]

    @property
    def mass_kg(self) -> float:
        return self.values["RCT_MASS"]


def load_file(path: Path, specs: dict[str, ParamSpec]) -> dict[str, float]:
    """Read ``NAME VALUE`` lines (MAVProxy style) or QGC's ``SYS COMP NAME VALUE TYPE``; ``#``
    starts a comment. Unknown names, invalid values and a QGC type column that is not the
    declared type are errors naming file and line."""
    from mavreact import input_file
    text = input_file.read_text(path, "params", f"parameter file {path}")
    values: dict[str, float] = {}
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        fields = line.replace(",", " ").split()
        type_text = None
        if len(fields) == 2:
            name, value_text = fields
        elif len(fields) == 5:
            name, value_text, type_text = fields[2], fields[3], fields[4]
        else:
            raise UserError(f"{path}:{lineno}: expected 'NAME VALUE', got {raw.strip()!r}")
        spec = specs.get(name)
        if spec is None:
            raise UserError(f"{path}:{lineno}: unknown parameter {name!r}")
        if type_text is not None and type_text != str(spec.param_type):
            raise UserError(f"{path}:{lineno}: {name} has MAV_PARAM_TYPE {type_text!r}, "
                            f"declared {spec.param_type} ({'INT32' if spec.integer else 'REAL32'})")
        try:
            values[name] = checked_value(spec, value_text)
        except ValueError as exc:
            raise UserError(f"{path}:{lineno}: {exc}") from None
    return values


def save_file(path: Path, table: ParamTable) -> None:
    """Write every value with its type, in QGroundControl's parameter file format (tab-separated
    ``SYS COMP NAME VALUE TYPE``, which QGC and MAVProxy load), atomically: a temp file renamed
    over ``path``."""
    write_atomic(Path(path), file_text(table))


def file_text(table: ParamTable) -> str:
    """The table in QGroundControl's parameter file format (``save_file``'s text)."""
    lines = [f"# Onboard parameters for Vehicle {table.sysid:d} (mavreact)", "#",
             "# Vehicle-Id Component-Id Name Value Type"]
    for name in table.names:
        spec, value = table.specs[name], table.values[name]
        text = str(int(value)) if spec.integer else f"{value:.9g}"
        lines.append(f"{table.sysid}\t1\t{name}\t{text}\t{spec.param_type}")
    return "\n".join(lines) + "\n"
