"""Return mode's plans on a real Autopilot: RTL_TYPE 2 without a mission landing flies the
mission back (the waypoints already flown, newest first), then home, then lands; type 0 picks
the far rally point when it is the closer; with a mission landing, type 1 flies the mission
from the landing start. Sampled on sim time."""
from __future__ import annotations

from types import SimpleNamespace

import pytest

from mavreact.mission.geo import ned_to_global_item_xy
from mavreact.mission.items import (
    FRAME_GLOBAL_RELATIVE_ALT_INT,
    NAV_LAND,
    NAV_TAKEOFF,
    NAV_WAYPOINT,
    MissionItem,
)
from mavreact.mission.store import MissionStores
from mavreact.protocol.modes import FlightMode
from mavreact.vehicle.commander.state_machine import Autopilot
from mavreact.vehicle.navigator.plan import LandPlan
from mavreact.vehicle.navigator.return_mode import MissionPathPlan, ReturnPlanner
from mavreact.vehicle.services.params import ParamTable
from sitl.geodesy import DEFAULT_HOME, Home

HOME = Home(*DEFAULT_HOME)


def item(seq, n, e, z=10.0, command=NAV_WAYPOINT, mission_type=0):
    x, y = ned_to_global_item_xy(n, e, HOME)
    return MissionItem(seq, FRAME_GLOBAL_RELATIVE_ALT_INT, command, x=x, y=y, z=z, mission_type=mission_type)


class Mission:
    def __init__(self, items, rally=(), current=0):
        self.stores = MissionStores()
        assert self.stores.mission.load(items).ok
        assert self.stores.rally.load(list(rally)).ok
        self.store = self.stores.mission
        self.current_seq = current
        self.started = None

    def start_from(self, seq):
        self.started = seq

    def reference(self, t_s, state, as_return=False):
        return None


def flying(params=None, **kw):
    table = ParamTable()
    for name, value in (params or {}).items():
        table.set(name, value)
    ap = Autopilot(table)
    ap.state = SimpleNamespace(t_s=100.0, pos_ned_m=kw.get("pos", (40.0, 20.0, -10.0)), vel_ned_m_s=(0.0, 0.0, 0.0))
    ap.armed, ap.home_ned_m = True, (0.0, 0.0, 0.0)
    return ap


def vehicle(mission):
    return SimpleNamespace(mission=mission, origin=HOME, home_geodetic=lambda: HOME)


def test_that_type_2_without_a_landing_flies_the_mission_back_then_lands_home():
    mission = Mission([item(0, 0, 0, command=NAV_TAKEOFF), item(1, 20, 0), item(2, 20, 20), item(3, 40, 20)],
                      current=3)
    ap = flying({"RTL_TYPE": 2})
    planner = ReturnPlanner(vehicle(mission))
    assert planner.start(ap)[0] == 0 and ap.mode is FlightMode.RETURN and planner.last.kind == "reverse mission"
    plan, seen, t = ap.plan, [], 100.0
    while t < 400.0 and not isinstance(plan.current(t), LandPlan):
        seen.append(plan.sample(t, None)[0])
        t += 0.5
    def near(p):
        return any(abs(q[0] - p[0]) < 0.3 and abs(q[1] - p[1]) < 0.3 for q in seen)
    assert near((20.0, 20.0)) and near((20.0, 0.0)) and near((0.0, 0.0))
    first_b = next(k for k, q in enumerate(seen) if abs(q[0] - 20) < 0.3 and abs(q[1] - 20) < 0.3)
    first_a = next(k for k, q in enumerate(seen) if abs(q[0] - 20) < 0.3 and abs(q[1]) < 0.3)
    assert first_b < first_a  # newest first
    land = plan.current(t)
    assert isinstance(land, LandPlan) and land.start[:2] == pytest.approx((0.0, 0.0), abs=1e-6)


def test_that_type_0_takes_a_rally_point_and_type_1_the_mission_landing():
    rally = [item(0, 45.0, 30.0, 5.0, command=5100, mission_type=2)]
    mission = Mission([item(0, 0, 0, command=NAV_TAKEOFF), item(1, 40, 20), item(2, 60, 20, 0.0, command=NAV_LAND)],
                      rally, current=1)
    ap = flying({"RTL_TYPE": 0})
    planner = ReturnPlanner(vehicle(mission))
    planner.start(ap)
    assert planner.last.kind == "rally" and planner.last.point_ned_m[:2] == pytest.approx((45.0, 30.0), abs=0.05)
    ap = flying({"RTL_TYPE": 1}, pos=(58.0, 20.0, -10.0))
    planner.start(ap)
    assert planner.last.kind == "mission landing" and isinstance(ap.plan, MissionPathPlan) and mission.started == 2
