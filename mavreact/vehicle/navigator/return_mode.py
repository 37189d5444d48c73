"""Return mode's flight: the destination ``mavreact.vehicle.navigator.rtl_destination.choose`` picks for ``RTL_TYPE``,
flown as PX4 flies it for a multicopter.

- home, a rally point: climb to ``RTL_RETURN_ALT`` above the destination (or stay higher),
  fly over it, land (``plans.return_plan``);
- here (type 5 without rally points): land;
- the mission landing (types 1, 3): the mission flown from its landing start (the
  ``DO_LAND_START``, else the ``NAV_LAND``) to its touchdown;
- the mission path (types 2, 4): the mission flown on from the current item to its landing;
- the reverse mission (types 2, 4 without a landing): back through the mission's waypoints
  already flown, then home, then land.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from mavreact.mission import commands, geo
from mavreact.mission.items import (
    GLOBAL_FRAMES,
    NAV_LAND,
    NAV_TAKEOFF,
)
from mavreact.vehicle.navigator import rtl_destination as rtl
from mavreact.vehicle.navigator.plan import LandPlan, Limits, Plan, SegmentPlan, ThenPlan, Vec3, return_plan, segment

if TYPE_CHECKING:
    from mavreact.estimation.state import VehicleState

SEV_INFO = 6


class MissionPathPlan(Plan):
    """Return along the mission: the mission service flies from ``start_seq`` on."""

    def __init__(self, mission, start_seq: int) -> None:
        self.mission = mission
        mission.start_from(start_seq)
        self._last: tuple | None = None

    def sample(self, t_s: float, state: VehicleState) -> tuple[Vec3, Vec3, Vec3]:
        ref = self.mission.reference(t_s, state, as_return=True)
        if ref is None:  # the mission ended without a landing: hold where it ended
            if self._last is None:
                self._last = tuple(state.pos_ned_m)
            return self._last, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        return tuple(ref.pos_ned_m), tuple(ref.vel_ned_m_s), tuple(ref.acc_ned_m_s2)

    def done(self, t_s: float, state: VehicleState) -> bool:
        return False


class ReturnPlanner:
    """Builds Return mode's plan. ``vehicle`` gives ``mission`` (the mission service, or None),
    ``origin`` and ``home_geodetic()``."""

    def __init__(self, vehicle) -> None:
        self.vehicle = vehicle
        self.last: rtl.Destination | None = None

    # ------------------------------------------------------------------ facts
    def item_position_ned(self, item):
        """Where a mission item flies to (NED m), or None (no position, or no home yet)."""
        home = self.vehicle.home_geodetic()
        spec = commands.get(item.command)
        if spec is None or spec.kind is not commands.Kind.NAV or spec.position is commands.Position.NONE:
            return None  # a DO item, a delay, a return: no point of the path
        if item.frame in GLOBAL_FRAMES and not geo.has_horizontal(item):
            return None
        try:
            return geo.item_ned(item, home, self.vehicle.origin)
        except ValueError:
            return None

    def rally_points_ned(self) -> list[tuple]:
        mission = self.vehicle.mission
        if mission is None:
            return []
        home = self.vehicle.home_geodetic()
        out = []
        for it in mission.stores.rally.items:
            try:
                out.append(geo.item_ned(it, home, self.vehicle.origin))
            except ValueError:
                continue
        return out

    def destination(self, autopilot) -> rtl.Destination:
        mission = self.vehicle.mission
        items = mission.store.items if mission is not None else ()
        landing = rtl.mission_landing(items, self.item_position_ned)
        current = mission.current_seq if mission is not None else 0
        rtl_type = int(autopilot.params["RTL_TYPE"])
        return rtl.choose(rtl_type, autopilot._pos(), autopilot.home_ned_m, self.rally_points_ned(), landing,
                          current, bool(items))

    # ------------------------------------------------------------------ the plan
    def plan(self, autopilot, dest: rtl.Destination):
        p = autopilot.params
        pos, t = autopilot._pos(), autopilot.t_s
        limits = Limits.from_params(p)
        if dest.kind in ("home", "rally"):
            return return_plan(pos, dest.point_ned_m, t, p["RTL_RETURN_ALT"], limits, limits.land_speed_m_s)
        if dest.kind == "here":
            return LandPlan(pos, t, limits.land_speed_m_s)
        if dest.kind in ("mission landing", "mission path"):
            return MissionPathPlan(self.vehicle.mission, dest.index)
        return self._reverse_plan(autopilot, dest.index)

    def _reverse_plan(self, autopilot, current_seq: int):
        """Back through the position items before ``current_seq``, then home, then land."""
        p = autopilot.params
        limits = Limits.from_params(p)
        points = [self.item_position_ned(it) for it in self.vehicle.mission.store.items[:current_seq]
                  if it.command not in (NAV_TAKEOFF, NAV_LAND)]
        points = [q for q in reversed(points) if q is not None]
        home = autopilot.home_ned_m
        last_z = points[-1][2] if points else min(autopilot._pos()[2], home[2] - p["RTL_RETURN_ALT"])
        points.append((home[0], home[1], last_z))
        segments, here, t = [], autopilot._pos(), autopilot.t_s
        for q in points:
            seg = segment(here, q, t, limits)
            segments.append(seg)
            here, t = q, seg.end_time_s
        return ThenPlan(SegmentPlan(segments), lambda t_end, end: LandPlan(end, t_end, limits.land_speed_m_s))

    def start(self, autopilot):
        """Enter Return mode towards the ``RTL_TYPE`` destination; (MavResult, reason)."""
        from mavreact.protocol.modes import FlightMode
        from mavreact.vehicle.commander.state_machine import MavResult
        if autopilot.home_ned_m is None:
            return MavResult.DENIED, "return denied: no home position"
        dest = self.destination(autopilot)
        if dest.kind in ("mission landing", "mission path", "reverse mission") and self.vehicle.mission is None:
            dest = rtl.Destination("home", tuple(autopilot.home_ned_m))
        plan = self.plan(autopilot, dest)
        self.last = dest
        autopilot._enter(FlightMode.RETURN, plan)
        autopilot.statustext(f"return to {dest.describe()}", SEV_INFO)
        return MavResult.ACCEPTED, ""
