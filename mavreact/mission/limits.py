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
    max_xy_m_s: float = 12.0  # the vehicle's speed caps: no mode's speed exceeds them (MPC_XY_VEL_MAX,
    max_up_m_s: float = 3.0  # MPC_Z_VEL_MAX_UP, MPC_Z_VEL_MAX_DN, as PX4's PositionControl::setConstraints)
    max_down_m_s: float = 1.5

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            low_ok = value >= 0 if name == "rtl_altitude_m" else value > 0
            finite = math.isfinite(value) or (name.startswith("max_") and value == math.inf)
            if not (isinstance(value, (int, float)) and finite and low_ok):
                raise ValueError(f"mission limit {name} must be a finite number > 0, got {value!r}")

    @classmethod
    def from_params(cls, params) -> Limits:
        """From a parameter table indexed by PX4 names (``mavreact.vehicle.services.params``), the
        auto speeds within the speed caps every mode keeps: cruise within ``MPC_XY_VEL_MAX``, climb
        and takeoff within ``MPC_Z_VEL_MAX_UP``, descent and landing within ``MPC_Z_VEL_MAX_DN``."""
        xy, up, down = params["MPC_XY_VEL_MAX"], params["MPC_Z_VEL_MAX_UP"], params["MPC_Z_VEL_MAX_DN"]
        xy = xy if xy > 0 else math.inf  # PX4: MPC_XY_VEL_MAX 0 leaves the horizontal speed to the modes
        return cls(min(params["MPC_XY_CRUISE"], xy), min(params["MPC_Z_V_AUTO_UP"], up),
                   min(params["MPC_Z_V_AUTO_DN"], down), min(params["MPC_TKO_SPEED"], up),
                   min(params["MPC_LAND_SPEED"], down), params["MPC_ACC_HOR"], params["MPC_JERK_AUTO"],
                   params["NAV_ACC_RAD"], params["RTL_RETURN_ALT"], xy, up, down)

    def speed_along(self, p0, p1) -> float:
        """The fastest speed (m/s) along p0 -> p1 within the cruise, climb and descent speeds."""
        from .trajectory import speed_limit_along
        d = (p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2])
        return speed_limit_along(d, self.cruise_speed_m_s, self.climb_speed_m_s, self.descent_speed_m_s)
