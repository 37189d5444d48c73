"""NAV_SPLINE_WAYPOINT's geometry, in one place for the executor (what the vehicle flies) and
the report (what it draws). Pure.

A spline item is a quintic Hermite leg (``stages.SplineLeg``) from where the trajectory stands
(moving as it does) to the item's point. It is flown through, at the cruise speed along the
Catmull-Rom tangent (from the leg's start towards the following point), when the next item
with a position is a spline item too and this one holds for no time; otherwise it ends at rest.
That next item is ``commands.next_position_item`` (a question of the command table).
"""
from __future__ import annotations

import math

from .items import NAV_SPLINE_WAYPOINT, MissionItem
from .limits import Limits
from .stages import SplineLeg

Vec3 = tuple[float, float, float]
ZERO: Vec3 = (0.0, 0.0, 0.0)
SAMPLES_PER_LEG = 60  # points drawn along each leg


def flown_through(item: MissionItem, following: MissionItem | None) -> bool:
    """Does the vehicle pass ``item``'s point without stopping (the next point a spline too)?"""
    return item.param1 <= 0 and following is not None and following.command == NAV_SPLINE_WAYPOINT


def through_velocity(p0: Vec3, p2: Vec3, speed_m_s: float) -> Vec3:
    """The Catmull-Rom tangent at the middle point of p0 -> p1 -> p2, at ``speed_m_s``."""
    d = tuple(b - a for a, b in zip(p0, p2))
    norm = math.sqrt(sum(c * c for c in d))
    if norm <= 1e-6:
        return ZERO
    return tuple(speed_m_s * c / norm for c in d)  # type: ignore[return-value]


def leg(p0: Vec3, v0: Vec3, p1: Vec3, p2: Vec3 | None, t0_s: float, limits: Limits) -> SplineLeg:
    """The leg from ``p0`` (moving at ``v0``) to ``p1``, flown through towards ``p2`` (None: to rest)."""
    v1 = through_velocity(p0, p2, limits.cruise_speed_m_s) if p2 is not None else ZERO
    return SplineLeg(p0, v0, p1, v1, t0_s, limits, limits.acceptance_radius_m)


def leg_points(segment: SplineLeg, samples: int = SAMPLES_PER_LEG) -> list[Vec3]:
    """Points along a leg, from just after its start to its end (for a figure)."""
    return [tuple(segment.sample(segment.t0_s + segment.duration_s * k / samples)[0]) for k in range(1, samples + 1)]
