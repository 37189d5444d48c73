"""The airframe: physical data of the quadrotor, loaded from a TOML file and validated."""
from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .aero import AeroSpec, aero_spec_from_dict
from .sensor_models import SensorSpec, sensor_spec_from_dict

AIRFRAMES_DIR = Path(__file__).parent / "airframes"
DEFAULT_AIRFRAME = AIRFRAMES_DIR / "paper_quad.toml"
AIRFRAME_LIMIT_BYTES = 64 * 1024  # an airframe TOML is a few kB (mavreact/input_file.py: LIMITS["airframe"])
BATTERY_TABLE = "battery"


class AirframeError(ValueError):
    """A malformed airframe file; the message names the file and the key."""


@dataclass(frozen=True)
class Airframe:
    """Physical data of a "+" quadrotor (paper Table I and eqs. 9-13), SI units."""

    name: str
    mass_kg: float
    jxx_kg_m2: float
    jyy_kg_m2: float
    jzz_kg_m2: float
    gravity_m_s2: float
    thrust_coefficient_n_per_rad_s2: float
    torque_coefficient_nm_per_rad_s2: float
    arm_length_m: float
    rotor_speed_min_rad_s: float
    rotor_speed_max_rad_s: float
    motor_time_constant_s: float
    sensors: SensorSpec = field(default_factory=SensorSpec)  # the [sensors] table: error models
    aero: AeroSpec = field(default_factory=AeroSpec)  # the [aero] table: drag coefficients (sitl.air)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if f.name == "sensors":
                if not isinstance(self.sensors, SensorSpec):
                    raise AirframeError("sensors must be a [sensors] table")
                continue
            if f.name == "aero":
                if not isinstance(self.aero, AeroSpec):
                    raise AirframeError("aero must be an [aero] table")
                continue
            if f.name == "name":
                if not isinstance(self.name, str) or not self.name:
                    raise AirframeError("name must be a non-empty string")
                continue
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise AirframeError(f"{f.name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise AirframeError(f"{f.name} must be finite, got {value!r}")
            if f.name == "rotor_speed_min_rad_s":
                if value < 0:
                    raise AirframeError(f"{f.name} must be >= 0, got {value!r}")
            elif value <= 0:
                raise AirframeError(f"{f.name} must be > 0, got {value!r}")
            object.__setattr__(self, f.name, float(value))
        if self.rotor_speed_min_rad_s >= self.rotor_speed_max_rad_s:
            raise AirframeError("rotor_speed_min_rad_s must be below rotor_speed_max_rad_s")

    @property
    def max_thrust_n(self) -> float:
        """Collective thrust with every rotor at full speed (eq. 9)."""
        return 4.0 * self.thrust_coefficient_n_per_rad_s2 * self.rotor_speed_max_rad_s**2

    @property
    def thrust_to_weight(self) -> float:
        return self.max_thrust_n / (self.mass_kg * self.gravity_m_s2)

    @property
    def hover_rotor_speed_rad_s(self) -> float:
        return math.sqrt(self.mass_kg * self.gravity_m_s2 / (4.0 * self.thrust_coefficient_n_per_rad_s2))

    def replace(self, **changes) -> Airframe:
        return dataclasses.replace(self, **changes)


OPTIONAL_TABLES = ("sensors", "aero")
FIELD_NAMES = tuple(f.name for f in dataclasses.fields(Airframe) if f.name not in OPTIONAL_TABLES)


def airframe_from_dict(data: dict, source: str = "airframe") -> Airframe:
    """Build an airframe from a mapping; unknown and missing keys are named. The ``[battery]``
    table is the controller's (its simulated pack, ``mavreact.vehicle.services.battery``): not the plant's;
    the ``[sensors]`` table holds the error models of ``--sensors realistic``, the ``[aero]`` table
    the drag coefficients of ``sitl.air`` (zero when absent)."""
    unknown = sorted(set(data) - set(FIELD_NAMES) - set(OPTIONAL_TABLES) - {BATTERY_TABLE})
    missing = [k for k in FIELD_NAMES if k not in data]
    problems = []
    if unknown:
        problems.append("unknown key(s) " + ", ".join(unknown))
    if missing:
        problems.append("missing key(s) " + ", ".join(missing))
    if problems:
        raise AirframeError(f"{source}: " + "; ".join(problems))
    try:
        sensors = sensor_spec_from_dict(data["sensors"], source) if "sensors" in data else SensorSpec()
        aero = aero_spec_from_dict(data["aero"], source) if "aero" in data else AeroSpec()
    except ValueError as exc:
        raise AirframeError(str(exc)) from None
    try:
        return Airframe(**{k: data[k] for k in FIELD_NAMES}, sensors=sensors, aero=aero)
    except AirframeError as exc:
        raise AirframeError(f"{source}: {exc}") from None


def load_airframe(path: str | Path | None = None) -> Airframe:
    """Load and validate an airframe TOML file (default: the paper's quadrotor)."""
    path = Path(path) if path is not None else DEFAULT_AIRFRAME
    from .input_file import read_bytes
    try:
        text = read_bytes(path, AIRFRAME_LIMIT_BYTES, "airframe").decode("utf-8")
    except UnicodeDecodeError as exc:
        raise AirframeError(f"{path}: byte {exc.start}: not UTF-8 text: is this an airframe TOML file?") from None
    except ValueError as exc:  # not a regular file, too large, unreadable
        raise AirframeError(str(exc)) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise AirframeError(f"{path}: not valid TOML ({exc})") from None
    except RecursionError:
        raise AirframeError(f"{path}: not an airframe: arrays or tables nested too deeply") from None
    return airframe_from_dict(data, source=str(path))
