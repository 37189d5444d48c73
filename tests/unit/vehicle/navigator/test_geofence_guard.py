"""The vehicle's geofence guard on hand-made states: a breach predicted from velocity and
braking distance (not only the position), every GF_ACTION, GF_MAX_HOR_DIST / GF_MAX_VER_DIST,
GF_PREDICT 0, once per breach, PX4's load checks (an area without home is dropped), and the
telemetry bits."""
from __future__ import annotations

from types import SimpleNamespace

import pytest

from mavreact.mission import fence_items as fi
from mavreact.mission.fence import braking_distance_m
from mavreact.mission.geo import ned_to_global_item_xy
from mavreact.mission.items import FRAME_GLOBAL, MissionItem
from mavreact.mission.store import MissionStores
from mavreact.vehicle.link.fence_status import GEOFENCE_BIT, fence_status, geofence_bits
from mavreact.vehicle.navigator.geofence import GeofenceGuard
from mavreact.vehicle.services.params import ParamTable
from sitl.geodesy import DEFAULT_HOME, Home

HOME = Home(*DEFAULT_HOME)
HALF = 30.0


class Autopilot:
    def __init__(self):
        self.home_ned_m = (0.0, 0.0, 0.0)
        self.armed, self.in_air = True, True
        self.calls = []

    def geofence_hold(self, point):
        self.calls.append(("hold", point))

    def return_to_launch(self):
        self.calls.append(("return",))
        return 0, ""

    def land(self):
        self.calls.append(("land",))

    def disarm(self, force, reason=""):
        self.calls.append(("disarm", force, reason))


def square(half=HALF, command=fi.FENCE_POLYGON_INCLUSION, north=0.0):
    corners = [(north - half, -half), (north - half, half), (north + half, half), (north + half, -half)]
    return [MissionItem(k, FRAME_GLOBAL, command, autocontinue=0, param1=4.0, x=ned_to_global_item_xy(n, e, HOME)[0],
                        y=ned_to_global_item_xy(n, e, HOME)[1], mission_type=1) for k, (n, e) in enumerate(corners)]


def guard(fence=(), **params):
    table = ParamTable()
    for name, value in params.items():
        table.set(name, value)
    stores = MissionStores()
    assert stores.fence.load(list(fence)).ok
    texts = []
    return GeofenceGuard(stores, HOME, table, lambda text, sev=6: texts.append((sev, text))), texts


def state(t, north, vn=0.0, down=-10.0, vd=0.0):
    return SimpleNamespace(t_s=t, pos_ned_m=(north, 0.0, down), vel_ned_m_s=(vn, 0.0, vd))


def fly(g, ap, samples):
    for s in samples:
        g.step(ap, s)


def test_that_a_breach_is_predicted_a_braking_distance_ahead_and_hold_stops_inside():
    g, texts = guard(square())
    ap = Autopilot()
    brake = braking_distance_m(5.0, 3.0, 3.0, 4.0) + 0.2 * 5.0
    fly(g, ap, [state(0.0, 0.0, 5.0), state(1.0, HALF - brake - 0.5, 5.0)])
    assert ap.calls == []  # the stopping point is still inside
    fly(g, ap, [state(2.0, HALF - brake + 0.5, 5.0)])
    assert [c[0] for c in ap.calls] == ["hold"]
    n, _e, d = ap.calls[0][1]
    assert HALF - brake + 0.5 < n < HALF and d == -10.0  # ahead, but short of the fence
    assert "breach predicted" in texts[-1][1] and "holding" in texts[-1][1] and texts[-1][0] == 2
    fly(g, ap, [state(2.2, HALF - brake + 0.6, 5.0), state(2.4, HALF - brake + 0.7, 5.0)])
    assert len(ap.calls) == 1  # once per breach
    assert g.status().breach_count == 1 and g.status().breached


@pytest.mark.parametrize("action, call", [(3, "return"), (5, "land"), (4, "disarm")])
def test_that_gf_action_picks_the_action(action, call):
    g, _texts = guard(square(), GF_ACTION=action)
    ap = Autopilot()
    fly(g, ap, [state(0.0, 0.0), state(1.0, HALF - 1.0, 5.0)])
    assert [c[0] for c in ap.calls] == [call]
    if call == "disarm":
        assert ap.calls[0][1] is True  # flight termination: motors off in the air


def test_that_warning_only_warns_and_none_checks_nothing():
    g, texts = guard(square(), GF_ACTION=1)
    ap = Autopilot()
    fly(g, ap, [state(0.0, 0.0), state(1.0, HALF - 1.0, 5.0)])
    assert ap.calls == [] and "warning only" in texts[-1][1] and texts[-1][0] == 4
    g, texts = guard(square(), GF_ACTION=0)
    fly(g, ap, [state(0.0, 0.0), state(1.0, HALF + 5.0, 5.0)])
    assert ap.calls == [] and not g.status().enabled


def test_that_without_prediction_only_the_position_counts():
    g, _ = guard(square(), GF_PREDICT=0)
    ap = Autopilot()
    fly(g, ap, [state(0.0, 0.0), state(1.0, HALF - 1.0, 5.0)])
    assert ap.calls == []
    fly(g, ap, [state(2.0, HALF + 0.5, 5.0)])
    assert [c[0] for c in ap.calls] == ["hold"]


def test_that_distance_and_height_limits_work_without_a_fence():
    g, texts = guard(GF_MAX_HOR_DIST=50.0, GF_MAX_VER_DIST=20.0)
    ap = Autopilot()
    fly(g, ap, [state(0.0, 0.0), state(1.0, 40.0, 5.0)])
    assert ap.calls and "GF_MAX_HOR_DIST" in texts[-1][1]
    point = ap.calls[0][1]
    assert 40.0 < point[0] < 50.0
    g, texts = guard(GF_MAX_VER_DIST=20.0)
    ap = Autopilot()
    fly(g, ap, [state(0.0, 0.0, down=-10.0), state(1.0, 0.0, down=-17.0, vd=-3.0)])  # climbing at 3 m/s
    assert ap.calls and "GF_MAX_VER_DIST" in texts[-1][1]
    assert -20.0 < ap.calls[0][1][2] < -17.0  # stops below the ceiling


def test_that_on_the_ground_nothing_acts_and_an_area_without_home_is_dropped():
    g, texts = guard(square(north=200.0))  # a square that does not contain home
    ap = Autopilot()
    fly(g, ap, [state(0.0, 0.0), state(1.0, 0.0, 5.0)])
    assert ap.calls == [] and any("does not contain home" in t for _, t in texts)
    assert not g.status().enabled
    g, texts = guard(square())
    ap.in_air = False
    fly(g, ap, [state(0.0, 0.0), state(1.0, HALF + 5.0)])
    assert ap.calls == [] and g.status().breached  # a breach on the ground is reported, not acted on


def test_that_sys_status_and_fence_status_follow_the_guard():
    g, _ = guard(square())
    vehicle = SimpleNamespace(geofence=g)
    assert geofence_bits(vehicle) == (0, 0, GEOFENCE_BIT) and fence_status(vehicle) is None  # not checked yet
    fly(g, Autopilot(), [state(0.0, 0.0)])
    assert geofence_bits(vehicle) == (GEOFENCE_BIT, GEOFENCE_BIT, GEOFENCE_BIT)
    fly(g, Autopilot(), [state(1.0, HALF + 1.0)])
    assert geofence_bits(vehicle) == (GEOFENCE_BIT, GEOFENCE_BIT, 0)
    msg = fence_status(vehicle)
    assert (msg.breach_status, msg.breach_count, msg.breach_type, msg.breach_time) == (1, 1, 3, 1000)


def test_that_mission_items_outside_the_fence_are_named_once():
    g, texts = guard(square())
    north = {0: 0.0, 1: 60.0, 2: 10.0}
    g.item_position_ned = lambda it: (north[it.seq], 0.0, -10.0)
    assert g.stores.mission.load([MissionItem(k, 3, 16, x=473977420, y=85455940, z=10.0) for k in range(3)]).ok
    fly(g, Autopilot(), [state(0.0, 0.0), state(1.0, 0.0)])
    warned = [t for _, t in texts if "outside the fence" in t]
    assert warned == ["geofence: mission item(s) 1 outside the fence; GF_ACTION 2 (holding) will act on the way"]
