"""The one set of trajectory limits of the vehicle's automatic flight (missions and the
position modes), read from the parameter table by PX4's names."""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Limits:
    """Trajectory limits (SI): horizontal cruise, climb, descent, takeoff and landing speeds,
    acceleration, jerk, the default acceptance radius (item param2 = 0) and the RTL altitude
    above home. Defaults are the vehicle parameters' (PX4's names in ``from_params``)."""

    cruise_speed_m_s: float = 5.0
    climb_speed_m_s: float = 3.0
    descent_speed_m_s: float = 1.5
    takeoff_speed_m_s: float = 1.5
    land_speed_m_s: float = 0.7
    accel_m_s2: float = 3.0
    jerk_m_s3: float = 4.0
    acceptance_radius_m: float = 2.0
    rtl_altitude_m: float = 30.0

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            low_ok = value >= 0 if name == "rtl_altitude_m" else value > 0
            if not (isinstance(value, (int, float)) and math.isfinite(value) and low_ok):
                raise ValueError(f"mission limit {name} must be a finite number > 0, got {value!r}")

    @classmethod
    def from_params(cls, params) -> Limits:
        """From a parameter table indexed by PX4 names (``mavreact.vehicle.services.params``)."""
        return cls(params["MPC_XY_CRUISE"], params["MPC_Z_V_AUTO_UP"], params["MPC_Z_V_AUTO_DN"],
                   params["MPC_TKO_SPEED"], params["MPC_LAND_SPEED"], params["MPC_ACC_HOR"],
                   params["MPC_JERK_AUTO"], params["NAV_ACC_RAD"], params["RTL_RETURN_ALT"])

    def speed_along(self, p0, p1) -> float:
        """The fastest speed (m/s) along p0 -> p1 within the cruise, climb and descent speeds."""
        from .trajectory import speed_limit_along
        d = (p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2])
        return speed_limit_along(d, self.cruise_speed_m_s, self.climb_speed_m_s, self.descent_speed_m_s)
