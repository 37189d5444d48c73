"""The stages a mission item is flown as: each gives a desired (p, v, a) and says when it is done.

A stage is created when the one before it ends, from the sim time and the point where the
desired trajectory stands then, so the reference the tracking law (34) sees is continuous.

- ``Goto``: a rest-to-rest ``MinJerkSegment`` to a target; done when the segment has ended and
  the vehicle is within the acceptance radius.
- ``Hold``: stay at a point until a sim time (for ever by default: the hold of every mode).
- ``Turn``: a ``Hold`` while the heading turns (CONDITION_YAW).
- ``SplineLeg``: a quintic Hermite leg from a point and velocity to a point and velocity
  (NAV_SPLINE_WAYPOINT), so that consecutive spline points are flown through, not stopped at.
- ``Circle``: a ``LoiterCircle`` (the paper's case 2 form); done when its turns are flown.
- ``Descend``: sink at the landing speed until touchdown is detected.

Every stage also gives the reference's jerk and snap (``jerk_snap(t_s)``) for the
feed-forward controllers.
"""
from __future__ import annotations

import math

from sitl.mathops import SCALAR

from .limits import Limits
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


class Goto:
    end_vel = ZERO

    def __init__(self, start_ned_m: Vec3, target_ned_m: Vec3, t0_s: float, limits: Limits, radius_m: float) -> None:
        direction = tuple(b - a for a, b in zip(start_ned_m, target_ned_m))
        v = speed_limit_along(direction, limits.cruise_speed_m_s, limits.climb_speed_m_s, limits.descent_speed_m_s)
        self.segment = MinJerkSegment(tuple(start_ned_m), tuple(target_ned_m), t0_s, v, limits.accel_m_s2,
                                      limits.jerk_m_s3)
        self.target_ned_m = tuple(target_ned_m)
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
    """Stay at a point until ``until_s`` (sim time; for ever by default). The one hold of the
    vehicle: mission stages call ``sample(t)`` / ``done(t, pos, vel)``, the flight modes'
    plans ``sample(t, state)`` / ``done(t, state)``."""

    end_vel = ZERO

    def __init__(self, point_ned_m: Vec3, until_s: float = math.inf) -> None:
        self.point_ned_m = tuple(point_ned_m)
        self.point = self.point_ned_m
        self.until_s = until_s

    def sample(self, t_s: float, state=None):
        return self.point_ned_m, ZERO, ZERO

    def jerk_snap(self, t_s: float, state=None):
        return ZERO, ZERO

    def done(self, t_s: float, *state) -> bool:
        return t_s >= self.until_s

    @property
    def end_ned_m(self) -> Vec3:
        return self.point_ned_m


class Turn(Hold):
    """Hold while the heading turns (the yaw law tracks the new heading); done at ``until_s``."""


class SplineLeg:
    """From ``p0`` moving at ``v0`` to ``p1`` arriving at ``v1`` (NED, SI), a quintic Hermite
    in time with zero acceleration at both ends. The duration keeps the mean speed at the
    cruise speed and the peak acceleration near ``accel_m_s2``; a leg ending at rest is done
    within ``radius_m`` of ``p1``, one flown through is done at its end time."""

    def __init__(self, p0: Vec3, v0: Vec3, p1: Vec3, v1: Vec3, t0_s: float, limits: Limits, radius_m: float) -> None:
        self.p0, self.v0, self.p1, self.v1 = tuple(p0), tuple(v0), tuple(p1), tuple(v1)
        self.t0_s = t0_s
        self.radius_m = radius_m
        chord = math.dist(p0, p1)
        direction = tuple(b - a for a, b in zip(p0, p1))
        v = speed_limit_along(direction, limits.cruise_speed_m_s, limits.climb_speed_m_s, limits.descent_speed_m_s)
        self.duration_s = max(chord / v * 1.2, math.sqrt(6.0 * chord / limits.accel_m_s2), 1e-3) if chord > 0 else 1e-3
        self.end_vel = self.v1

    def sample(self, t_s: float):
        T = self.duration_s
        u = min(max((t_s - self.t0_s) / T, 0.0), 1.0)
        u2, u3 = u * u, u * u * u
        u4, u5 = u3 * u, u3 * u * u
        h00, h10, h01, h11 = (1 - 10 * u3 + 15 * u4 - 6 * u5, u - 6 * u3 + 8 * u4 - 3 * u5,
                              10 * u3 - 15 * u4 + 6 * u5, -4 * u3 + 7 * u4 - 3 * u5)
        d00, d10, d01, d11 = (-30 * u2 + 60 * u3 - 30 * u4, 1 - 18 * u2 + 32 * u3 - 15 * u4,
                              30 * u2 - 60 * u3 + 30 * u4, -12 * u2 + 28 * u3 - 15 * u4)
        a00, a10, a01, a11 = (-60 * u + 180 * u2 - 120 * u3, -36 * u + 96 * u2 - 60 * u3,
                              60 * u - 180 * u2 + 120 * u3, -24 * u + 84 * u2 - 60 * u3)
        if t_s >= self.t0_s + T:
            return self.p1, self.v1, ZERO
        p = tuple(h00 * a + h10 * T * va + h01 * b + h11 * T * vb for a, va, b, vb in zip(self.p0, self.v0, self.p1, self.v1))
        v = tuple((d00 * a + d10 * T * va + d01 * b + d11 * T * vb) / T
                  for a, va, b, vb in zip(self.p0, self.v0, self.p1, self.v1))
        acc = tuple((a00 * a + a10 * T * va + a01 * b + a11 * T * vb) / (T * T)
                    for a, va, b, vb in zip(self.p0, self.v0, self.p1, self.v1))
        return p, v, acc

    def jerk_snap(self, t_s: float):
        T = self.duration_s
        u = (t_s - self.t0_s) / T
        if not 0.0 <= u < 1.0:
            return ZERO, ZERO
        u2 = u * u
        j = (-60 + 360 * u - 360 * u2, -36 + 192 * u - 180 * u2, 60 - 360 * u + 360 * u2, -24 + 168 * u - 180 * u2)
        k = (360 - 720 * u, 192 - 360 * u, -360 + 720 * u, 168 - 360 * u)

        def combine(w, power):
            return tuple((w[0] * a + w[1] * T * va + w[2] * b + w[3] * T * vb) / T ** power
                         for a, va, b, vb in zip(self.p0, self.v0, self.p1, self.v1))
        return combine(j, 3), combine(k, 4)

    def done(self, t_s: float, pos_ned_m: Vec3, vel_ned_m_s: Vec3) -> bool:
        if t_s < self.t0_s + self.duration_s:
            return False
        return any(self.v1) or math.dist(pos_ned_m, self.p1) <= self.radius_m

    @property
    def end_ned_m(self) -> Vec3:
        return self.p1


class Circle:
    end_vel = ZERO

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


def descent_profile(t_s, speed_m_s, xp=SCALAR):
    """How far (m), how fast (m/s) and how hard (m/s²) a descent at ``speed_m_s`` has sunk
    ``t_s`` >= 0 after it began: the speed ramped in over ``DESCENT_RAMP_S`` by the quintic
    smoothstep, then held. ``xp=ARRAY`` on numpy arrays (the batch campaign's runs)."""
    v, tr = speed_m_s, DESCENT_RAMP_S
    u = xp.minimum(t_s / tr, 1.0)
    u2 = u * u
    s = u2 * u * (10.0 - 15.0 * u + 6.0 * u2)
    big_s = u2 * u2 * (2.5 - 3.0 * u + u2)
    ds = 30.0 * u2 * (1.0 - 2.0 * u + u2) / tr
    return v * tr * big_s + v * xp.maximum(t_s - tr, 0.0), v * s, v * ds


class Descend:
    """Sink from ``start`` at ``speed`` (velocity ramped in over ``DESCENT_RAMP_S`` by the
    quintic smoothstep) until touchdown: speed below ``TOUCHDOWN_SPEED_M_S`` for
    ``TOUCHDOWN_TIME_S`` while the reference is ``TOUCHDOWN_REF_BELOW_M`` below the vehicle."""

    end_vel = ZERO

    def __init__(self, start_ned_m: Vec3, t0_s: float, speed_m_s: float, floor_down_m: float = math.inf,
                 lands: bool = True) -> None:
        self.lands = lands  # a landing (disarm at touchdown), not a payload placing
        self.start_ned_m = tuple(start_ned_m)
        self.max_down_m = floor_down_m  # never below this (NAV_PAYLOAD_PLACE's maximum descent)
        self.t0_s = t0_s
        self.speed_m_s = speed_m_s
        self._still_since_s: float | None = None
        self._floor_down_m = math.inf  # the reference is kept within reach of the vehicle
        self._last_pos = self.start_ned_m

    def _free(self, t_s: float) -> tuple[float, float, float]:
        return descent_profile(max(t_s - self.t0_s, 0.0), self.speed_m_s)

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
        if down > self.max_down_m:
            down, vz, az = self.max_down_m, 0.0, 0.0
        if down > self._floor_down_m:
            down, az = self._floor_down_m, 0.0
        return (n, e, down), (0.0, 0.0, vz), (0.0, 0.0, az)

    def done(self, t_s: float, pos_ned_m: Vec3, vel_ned_m_s: Vec3) -> bool:
        self._floor_down_m = pos_ned_m[2] + DESCENT_REF_MAX_BELOW_M
        self._last_pos = tuple(pos_ned_m)
        ref_down = self.sample(t_s)[0][2]
        if ref_down >= self.max_down_m and pos_ned_m[2] >= self.max_down_m - TOUCHDOWN_REF_BELOW_M:
            return True  # the maximum descent is reached before the ground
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
