"""The stages a mission item is flown as: each gives a desired (p, v, a) and says when it is done.

A stage is created when the one before it ends, from the sim time and the point where the
desired trajectory stands then, so the reference the tracking law (34) sees is continuous.

- ``Goto``: a rest-to-rest ``MinJerkSegment`` to a target; done when the segment has ended and
  the vehicle is within the acceptance radius.
- ``Hold``: stay at a point until a sim time.
- ``Circle``: a ``LoiterCircle`` (the paper's case 2 form); done when its turns are flown.
- ``Descend``: sink at the landing speed until touchdown is detected.

Every stage also gives the reference's jerk and snap (``jerk_snap(t_s)``) for the
feed-forward controllers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

from .loiter import LoiterCircle
from .trajectory import MinJerkSegment, speed_limit_along

Vec3 = tuple[float, float, float]
ZERO: Vec3 = (0.0, 0.0, 0.0)

# Touchdown: the vehicle has stopped sinking although the reference is below it.
TOUCHDOWN_SPEED_M_S = 0.2
TOUCHDOWN_TIME_S = 1.0
TOUCHDOWN_REF_BELOW_M = 0.5
DESCENT_REF_MAX_BELOW_M = 1.0  # the descending reference never leads the vehicle by more
DESCENT_RAMP_S = 1.0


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
        """From a parameter table indexed by PX4 names (``mavreact.vehicle.params``)."""
        return cls(params["MPC_XY_CRUISE"], params["MPC_Z_V_AUTO_UP"], params["MPC_Z_V_AUTO_DN"],
                   params["MPC_TKO_SPEED"], params["MPC_LAND_SPEED"], params["MPC_ACC_HOR"],
                   params["MPC_JERK_AUTO"], params["NAV_ACC_RAD"], params["RTL_RETURN_ALT"])


class Goto:
    def __init__(self, start_ned_m: Vec3, target_ned_m: Vec3, t0_s: float, limits: Limits, radius_m: float) -> None:
        direction = cast(Vec3, tuple(b - a for a, b in zip(start_ned_m, target_ned_m)))
        v = speed_limit_along(direction, limits.cruise_speed_m_s, limits.climb_speed_m_s, limits.descent_speed_m_s)
        self.segment = MinJerkSegment(cast(Vec3, tuple(start_ned_m)), cast(Vec3, tuple(target_ned_m)), t0_s, v, limits.accel_m_s2,
                                      limits.jerk_m_s3)
        self.target_ned_m: Vec3 = cast(Vec3, tuple(target_ned_m))
        self.radius_m = radius_m

    def sample(self, t_s: float):
        return self.segment.sample(t_s)

    def jerk_snap(self, t_s: float):
        return self.segment.jerk_snap(t_s)

    def done(self, t_s: float, pos_ned_m: Vec3, vel_ned_m_s: Vec3) -> bool:
        return t_s >= self.segment.end_time_s and math.dist(pos_ned_m, self.target_ned_m) <= self.radius_m

    @property
    def end_ned_m(self) -> Vec3:
        return self.target_ned_m


class Hold:
    def __init__(self, point_ned_m: Vec3, until_s: float) -> None:
        self.point_ned_m: Vec3 = cast(Vec3, tuple(point_ned_m))
        self.until_s = until_s

    def sample(self, t_s: float):
        return self.point_ned_m, ZERO, ZERO

    def jerk_snap(self, t_s: float):
        return ZERO, ZERO

    def done(self, t_s: float, pos_ned_m: Vec3, vel_ned_m_s: Vec3) -> bool:
        return t_s >= self.until_s

    @property
    def end_ned_m(self) -> Vec3:
        return self.point_ned_m


class Circle:
    def __init__(self, circle: LoiterCircle) -> None:
        self.circle = circle

    def sample(self, t_s: float):
        return self.circle.sample(t_s)

    def jerk_snap(self, t_s: float):
        return self.circle.jerk_snap(t_s)

    def done(self, t_s: float, pos_ned_m: Vec3, vel_ned_m_s: Vec3) -> bool:
        return t_s >= self.circle.end_time_s

    @property
    def end_ned_m(self) -> Vec3:
        return self.circle.exit_point_ned_m


class Descend:
    """Sink from ``start`` at ``speed`` (velocity ramped in over ``DESCENT_RAMP_S`` by the
    quintic smoothstep) until touchdown: speed below ``TOUCHDOWN_SPEED_M_S`` for
    ``TOUCHDOWN_TIME_S`` while the reference is ``TOUCHDOWN_REF_BELOW_M`` below the vehicle."""

    def __init__(self, start_ned_m: Vec3, t0_s: float, speed_m_s: float) -> None:
        self.start_ned_m: Vec3 = cast(Vec3, tuple(start_ned_m))
        self.t0_s = t0_s
        self.speed_m_s = speed_m_s
        self._still_since_s: float | None = None
        self._floor_down_m = math.inf  # the reference is kept within reach of the vehicle
        self._last_pos = self.start_ned_m

    def _free(self, t_s: float) -> tuple[float, float, float]:
        t = max(t_s - self.t0_s, 0.0)
        v, tr = self.speed_m_s, DESCENT_RAMP_S
        if t < tr:
            u = t / tr
            u2 = u * u
            s = u2 * u * (10.0 - 15.0 * u + 6.0 * u2)
            big_s = u2 * u2 * (2.5 - 3.0 * u + u2)
            ds = 30.0 * u2 * (1.0 - 2.0 * u + u2) / tr
            return v * tr * big_s, v * s, v * ds
        return v * tr * 0.5 + v * (t - tr), v, 0.0

    def jerk_snap(self, t_s: float):
        """Jerk and snap of the velocity ramp (zero once at speed, or held at the floor)."""
        t = t_s - self.t0_s
        tr = DESCENT_RAMP_S
        if not 0.0 < t < tr or self.start_ned_m[2] + self._free(t_s)[0] > self._floor_down_m:
            return ZERO, ZERO
        u, v = t / tr, self.speed_m_s
        return ((0.0, 0.0, v * (60.0 * u - 180.0 * u * u + 120.0 * u ** 3) / (tr * tr)),
                (0.0, 0.0, v * (60.0 - 360.0 * u + 360.0 * u * u) / (tr * tr * tr)))

    def sample(self, t_s: float):
        dz, vz, az = self._free(t_s)
        n, e, d0 = self.start_ned_m
        down = d0 + dz
        if down > self._floor_down_m:
            down, az = self._floor_down_m, 0.0
        return (n, e, down), (0.0, 0.0, vz), (0.0, 0.0, az)

    def done(self, t_s: float, pos_ned_m: Vec3, vel_ned_m_s: Vec3) -> bool:
        self._floor_down_m = pos_ned_m[2] + DESCENT_REF_MAX_BELOW_M
        self._last_pos = cast(Vec3, tuple(pos_ned_m))
        ref_down = self.sample(t_s)[0][2]
        speed = math.sqrt(sum(v * v for v in vel_ned_m_s))
        if speed < TOUCHDOWN_SPEED_M_S and ref_down - pos_ned_m[2] >= TOUCHDOWN_REF_BELOW_M:
            if self._still_since_s is None:
                self._still_since_s = t_s
            return t_s - self._still_since_s >= TOUCHDOWN_TIME_S
        self._still_since_s = None
        return False

    @property
    def end_ned_m(self) -> Vec3:
        return self._last_pos
