"""Where Return mode goes, by ``RTL_TYPE``, as PX4's ``RTL::setRtlTypeAndDestination`` /
``findRtlDestination`` / ``findClosestSafePoint`` choose it (navigator/rtl.cpp). Pure.

- 0: the closest of home and the rally points, direct.
- 1: the closest of the mission landing and the rally points (home only when there is neither).
- 2: the mission path to its landing when the mission has one, else the reverse mission path
  home, else home direct. Rally points are not considered.
- 3: the closest of home, the mission landing and the rally points, direct.
- 4: the mission landing along the mission if it is fewer items ahead than the mission's start
  is behind, else the reverse mission path home (home direct without a mission).
- 5: the closest rally point only; without one, land where the vehicle is.
- 6: home if the battery allows, else the closest rally point; this vehicle has no battery
  estimate, so (as PX4 without one) the closest of home and the rally points.

A rally point must be ``MIN_DIST_M`` closer than the best so far to win, and one within
``HOME_ASSOCIATION_M`` of home is ignored unless the type is 5 or 6 (PX4's constants). The
mission landing is the mission's first ``NAV_LAND``; it starts at the ``DO_LAND_START`` before
it, or at the landing itself (PX4's ``land_start_index``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

MIN_DIST_M = 2.0  # PX4's MIN_DIST_THRESHOLD
HOME_ASSOCIATION_M = 10.0  # PX4's kLandApproachAssociationDistanceM
NAV_LAND, NAV_VTOL_LAND, DO_LAND_START = 21, 85, 189


@dataclass(frozen=True)
class MissionLanding:
    """The mission's landing: the item the landing sequence starts at and where it lands (NED)."""

    start_seq: int
    land_seq: int
    land_ned_m: tuple


@dataclass(frozen=True)
class Destination:
    """``kind``: "home", "rally", "mission landing", "mission path", "reverse mission" or "here";
    ``point_ned_m`` where it lands (None for the mission-based kinds); ``index`` of the rally
    point or the mission item to start from."""

    kind: str
    point_ned_m: tuple | None = None
    index: int = -1

    def describe(self) -> str:
        if self.kind == "rally":
            return f"rally point {self.index}"
        if self.kind in ("mission landing", "mission path"):
            return f"{self.kind} from item {self.index}"
        return self.kind


def mission_landing(items, position_of) -> MissionLanding | None:
    """The landing of a mission (``position_of(item)`` gives an item's NED or None)."""
    start = None
    last_pos = None
    for it in items:
        if it.command == DO_LAND_START and start is None:
            start = it.seq
        p = position_of(it)
        if it.command in (NAV_LAND, NAV_VTOL_LAND):
            where = p if p is not None else last_pos
            if where is None:
                return None
            return MissionLanding(start if start is not None else it.seq, it.seq, where)
        if p is not None:
            last_pos = p
    return None


def _dist(a, b) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


def closest_rally(rtl_type: int, pos, home, rally, min_dist: float) -> int:
    best, index = min_dist, -1
    for k, point in enumerate(rally):
        far_from_home = home is None or _dist(home, point) > HOME_ASSOCIATION_M
        if far_from_home or rtl_type in (5, 6):
            d = _dist(pos, point)
            if d + MIN_DIST_M < best:
                best, index = d, k
    return index


def choose(rtl_type: int, pos, home, rally, landing: MissionLanding | None, current_seq: int = 0,
           has_mission: bool = False) -> Destination:
    """The destination of a return from ``pos`` (all NED, m; ``rally`` a list of points)."""
    home_dest = Destination("home", tuple(home))
    if rtl_type == 2:
        if landing is not None:
            return Destination("mission path", None, current_seq)
        return Destination("reverse mission", None, current_seq) if has_mission else home_dest
    if rtl_type == 4:
        if landing is not None and landing.start_seq - current_seq < current_seq:
            return Destination("mission path", None, current_seq)
        return Destination("reverse mission", None, current_seq) if has_mission else home_dest
    dest = home_dest
    min_dist = math.inf
    if rtl_type != 5:
        if rtl_type != 1:
            min_dist = _dist(pos, home)
        if (rtl_type in (1, 3) or math.isinf(min_dist)) and landing is not None:
            d = _dist(pos, landing.land_ned_m)
            if d + MIN_DIST_M < min_dist:
                min_dist = d
                dest = Destination("mission landing", landing.land_ned_m, landing.start_seq)
    k = closest_rally(rtl_type, pos, home, rally, min_dist)
    if k >= 0:
        return Destination("rally", tuple(rally[k]), k)
    if rtl_type == 5:
        return Destination("here", tuple(pos))
    return dest
