"""Smooth desired trajectories for the tracking law (34): position, velocity, acceleration.

``MinJerkSegment`` flies a straight line from rest to rest along the minimum-jerk quintic
s(τ) = D (10τ³ − 15τ⁴ + 6τ⁵). Its peaks are known in closed form — speed 1.875 D/T,
acceleration 5.7735 D/T² (at τ = 1/2 − √3/6), jerk 60 D/T³ (at the ends) — so the duration T
is the shortest that keeps all three within their limits. The curve is C², its jerk is bounded,
and it starts and ends with zero velocity and acceleration.

Every trajectory also gives its jerk and snap (``jerk_snap(t_s)``), which the feed-forward
controllers turn into the body rate and angular acceleration the reference needs.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import cast

Vec3 = tuple[float, float, float]

PEAK_SPEED = 1.875  # max ds/dτ / D
PEAK_ACCEL = 10.0 / math.sqrt(3.0)  # max d²s/dτ² / D = 5.7735
PEAK_JERK = 60.0  # max d³s/dτ³ / D
ZERO3: Vec3 = (0.0, 0.0, 0.0)


def speed_limit_along(direction: Vec3, v_xy_m_s: float, v_up_m_s: float, v_down_m_s: float) -> float:
    """The largest speed along ``direction`` (NED) whose horizontal part stays within ``v_xy``
    and whose vertical part within ``v_up`` (climbing, −z) or ``v_down`` (descending, +z)."""
    dx, dy, dz = direction
    n = math.sqrt(dx * dx + dy * dy + dz * dz)
    if n == 0.0:
        return v_xy_m_s
    h = math.sqrt(dx * dx + dy * dy) / n
    v = abs(dz) / n
    limit = math.inf
    if h > 0.0:
        limit = v_xy_m_s / h
    if v > 0.0:
        limit = min(limit, (v_up_m_s if dz < 0 else v_down_m_s) / v)
    return limit


def min_jerk_profile(tau, duration_s):
    """The minimum-jerk quintic at normalised time ``tau`` in [0, 1] of a segment lasting
    ``duration_s``: (s, ds/dt, d²s/dt²), the fraction of the way flown and its rates.
    Arithmetic only, so ``tau`` may be a numpy array (the batch campaign's runs)."""
    t2 = tau * tau
    return (t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2), 30.0 * t2 * (1.0 - 2.0 * tau + t2) / duration_s,
            60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2) / (duration_s * duration_s))


def min_jerk_jerk_snap(tau, duration_s):
    """The quintic's third and fourth time derivatives (d³s/dt³, d⁴s/dt⁴) at ``tau`` (inside
    the segment; they are zero outside it). Arithmetic only, as ``min_jerk_profile``."""
    T = duration_s
    return (60.0 - 360.0 * tau + 360.0 * tau * tau) / (T * T * T), (-360.0 + 720.0 * tau) / (T * T * T * T)


@dataclass(frozen=True)
class MinJerkSegment:
    """Rest-to-rest straight line ``p0 -> p1`` (NED, m) starting at sim time ``t0_s``."""

    p0_ned_m: Vec3
    p1_ned_m: Vec3
    t0_s: float
    v_max_m_s: float
    a_max_m_s2: float
    j_max_m_s3: float
    duration_s: float = field(init=False)
    length_m: float = field(init=False)

    def __post_init__(self) -> None:
        for name in ("v_max_m_s", "a_max_m_s2", "j_max_m_s3"):
            value = getattr(self, name)
            if not (value > 0.0 and math.isfinite(value)):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        d = math.dist(self.p0_ned_m, self.p1_ned_m)
        if d == 0.0:
            duration = 0.0
        else:
            duration = max(PEAK_SPEED * d / self.v_max_m_s,
                           math.sqrt(PEAK_ACCEL * d / self.a_max_m_s2),
                           (PEAK_JERK * d / self.j_max_m_s3) ** (1.0 / 3.0))
        object.__setattr__(self, "duration_s", duration)
        object.__setattr__(self, "length_m", d)

    @property
    def end_time_s(self) -> float:
        return self.t0_s + self.duration_s

    def jerk_snap(self, t_s: float) -> tuple[Vec3, Vec3]:
        """Desired jerk (m/s³) and snap (m/s⁴), NED, at sim time ``t_s`` (zero outside the
        segment; the jerk steps to 60 D/T³ at its ends, as the quintic's does)."""
        if self.duration_s == 0.0 or not self.t0_s < t_s < self.end_time_s:
            return ZERO3, ZERO3
        d3s, d4s = min_jerk_jerk_snap((t_s - self.t0_s) / self.duration_s, self.duration_s)
        p0, p1 = self.p0_ned_m, self.p1_ned_m
        d = (p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2])
        return (d3s * d[0], d3s * d[1], d3s * d[2]), (d4s * d[0], d4s * d[1], d4s * d[2])

    def sample(self, t_s: float) -> tuple[Vec3, Vec3, Vec3]:
        """Desired position (m), velocity (m/s), acceleration (m/s²), NED, at sim time ``t_s``."""
        p0, p1 = self.p0_ned_m, self.p1_ned_m
        if self.duration_s == 0.0 or t_s >= self.end_time_s:
            return cast(Vec3, tuple(p1)), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        if t_s <= self.t0_s:
            return cast(Vec3, tuple(p0)), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        s, ds, dds = min_jerk_profile((t_s - self.t0_s) / self.duration_s, self.duration_s)
        d = (p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2])
        return (
            (p0[0] + s * d[0], p0[1] + s * d[1], p0[2] + s * d[2]),
            (ds * d[0], ds * d[1], ds * d[2]),
            (dds * d[0], dds * d[1], dds * d[2]),
        )
