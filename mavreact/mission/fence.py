"""Geofence geometry in the vehicle's local NED frame: pure functions, no IO.

``fence_from_items`` turns stored fence items (``mavreact.mission.fence_items``) into
``FenceArea`` shapes, north/east metres from the local origin. The rule is PX4's
(``navigator/geofence.cpp``, ``isInsidePolygonOrCircle``): a point is inside the fence when it
is inside every inclusion area and outside every exclusion area; an empty fence contains
everything. Polygons use PNPOLY (edges on the north/east plane, not self-intersecting),
circles the horizontal distance to their centre. Fence altitudes are not used (PX4's neither):
the vertical limit is ``GF_MAX_VER_DIST`` above home.

``braking_distance_m`` is PX4's multicopter stopping distance
(``GeofenceBreachAvoidance::computeBrakingDistanceMultirotor``): time-optimal, jerk-limited,
from the current speed and an acceleration that may still push towards the fence.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from sitl.geodesy import Home, geodetic_to_ned
from sitl.units import e7_to_deg

from . import fence_items as fi
from .items import MissionItem

Ne = tuple[float, float]


@dataclass(frozen=True)
class FenceArea:
    """One inclusion or exclusion area: a polygon (``vertices_ne_m``) or a circle."""

    command: int
    first_seq: int
    vertices_ne_m: tuple[Ne, ...] = ()
    center_ne_m: Ne | None = None
    radius_m: float = 0.0

    @property
    def inclusion(self) -> bool:
        return self.command in fi.INCLUSION_COMMANDS

    @property
    def is_circle(self) -> bool:
        return self.center_ne_m is not None

    @property
    def label(self) -> str:
        kind = "inclusion" if self.inclusion else "exclusion"
        shape = f"circle (r {self.radius_m:g} m)" if self.is_circle else f"polygon of {len(self.vertices_ne_m)} vertices"
        return f"{kind} {shape} at item {self.first_seq}"

    def covers(self, north_m: float, east_m: float) -> bool:
        """Is the point inside the shape (whatever its kind)?"""
        if self.center_ne_m is not None:
            dn, de = north_m - self.center_ne_m[0], east_m - self.center_ne_m[1]
            return dn * dn + de * de < self.radius_m * self.radius_m
        return inside_polygon(self.vertices_ne_m, north_m, east_m)

    def allows(self, north_m: float, east_m: float) -> bool:
        """Does this area allow the point (inside an inclusion, outside an exclusion)?"""
        return self.covers(north_m, east_m) == self.inclusion


@dataclass(frozen=True)
class Fence:
    areas: tuple[FenceArea, ...] = ()
    return_point_ne_m: Ne | None = None

    @property
    def empty(self) -> bool:
        return not self.areas

    def contains(self, north_m: float, east_m: float) -> bool:
        return all(a.allows(north_m, east_m) for a in self.areas)

    def violated_by(self, north_m: float, east_m: float) -> list[FenceArea]:
        return [a for a in self.areas if not a.allows(north_m, east_m)]

    def without(self, areas) -> Fence:
        drop = {a.first_seq for a in areas}
        return Fence(tuple(a for a in self.areas if a.first_seq not in drop), self.return_point_ne_m)


def inside_polygon(vertices: tuple[Ne, ...], north_m: float, east_m: float) -> bool:
    """PNPOLY (W. R. Franklin), as PX4's ``Geofence::insidePolygon`` runs it."""
    inside = False
    j = len(vertices) - 1
    for i in range(len(vertices)):
        ni, ei = vertices[i]
        nj, ej = vertices[j]
        if (ei >= east_m) != (ej >= east_m) and north_m <= (nj - ni) * (east_m - ei) / (ej - ei) + ni:
            inside = not inside
        j = i
    return inside


def _ne(item: MissionItem, origin: Home) -> Ne:
    n, e, _ = geodetic_to_ned(e7_to_deg(item.x), e7_to_deg(item.y), origin.alt_m, origin)
    return (n, e)


def fence_from_items(items, origin: Home) -> Fence:
    """The shapes of validated fence items, in NED around ``origin``."""
    areas: list[FenceArea] = []
    ret = None
    i = 0
    while i < len(items):
        it = items[i]
        if it.command in fi.POLYGON_COMMANDS:
            n = int(it.param1)
            areas.append(FenceArea(it.command, it.seq, tuple(_ne(v, origin) for v in items[i:i + n])))
            i += max(1, n)
            continue
        if it.command in fi.CIRCLE_COMMANDS:
            areas.append(FenceArea(it.command, it.seq, center_ne_m=_ne(it, origin), radius_m=float(it.param1)))
        elif it.command == fi.FENCE_RETURN_POINT:
            ret = _ne(it, origin)
        i += 1
    return Fence(tuple(areas), ret)


def distance_to_leave_m(fence: Fence, north_m: float, east_m: float, bearing_rad: float, limit_m: float,
                        allowed=None) -> float:
    """How far (m, within 0.25 m) the point can move along ``bearing_rad`` (from north towards
    east) before ``allowed(n, e)`` (default: inside the fence) turns false; ``limit_m`` if it
    stays allowed that far. Assumes the start is allowed and one crossing in the range."""
    ok = allowed or fence.contains
    cn, se = math.cos(bearing_rad), math.sin(bearing_rad)
    if ok(north_m + cn * limit_m, east_m + se * limit_m):
        return limit_m
    lo, hi = 0.0, limit_m
    while hi - lo > 0.25:
        mid = 0.5 * (lo + hi)
        if ok(north_m + cn * mid, east_m + se * mid):
            lo = mid
        else:
            hi = mid
    return lo


def braking_distance_m(speed_m_s: float, accel_now_m_s2: float, accel_max_m_s2: float, jerk_m_s3: float) -> float:
    """Distance (m) to stop from ``speed`` with the acceleration ``accel_now`` (still pushing
    forward, >= 0) brought to a braking deceleration of at most ``accel_max`` at jerk ``jerk``:
    the time-optimal jerk-limited stop PX4's ``VelocitySmoothing`` predicts."""
    v0, a0 = max(0.0, speed_m_s), max(0.0, accel_now_m_s2)
    a, j = accel_max_m_s2, jerk_m_s3
    t1 = a0 / j  # the forward acceleration ramps down to zero
    x1 = v0 * t1 + a0 * t1 * t1 / 2.0 - j * t1 ** 3 / 6.0
    v1 = v0 + a0 * a0 / (2.0 * j)
    if v1 <= 0.0:
        return x1
    if v1 >= a * a / j:  # trapezoidal deceleration: ramp to -a, hold, ramp back
        duration = v1 / a + a / j
    else:  # triangular: the peak deceleration sqrt(v1 j) stays below a
        duration = 2.0 * math.sqrt(v1 / j)
    return x1 + v1 * duration / 2.0  # symmetric velocity profile: mean speed v1 / 2
