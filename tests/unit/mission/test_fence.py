"""Geofence geometry, PX4's braking distance and RTL_TYPE destinations, against independent
computations: the polygon rule on shapes whose inside is known, the braking
distance by integrating the jerk-limited stop numerically, RTL choices by hand."""
from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from mavreact.mission import fence_items as fi
from mavreact.mission.fence import (
    Fence,
    FenceArea,
    braking_distance_m,
    distance_to_leave_m,
    fence_from_items,
)
from mavreact.mission.geo import ned_to_global_item_xy
from mavreact.mission.items import FRAME_GLOBAL, MissionItem
from mavreact.vehicle.navigator import rtl_destination as rtl
from mavreact.vehicle.navigator.geofence import BrakePlan
from sitl.geodesy import DEFAULT_HOME, Home

HOME = Home(*DEFAULT_HOME)
SQUARE = ((-10.0, -10.0), (-10.0, 10.0), (10.0, 10.0), (10.0, -10.0))


def vertex(seq, n, e, command=fi.FENCE_POLYGON_INCLUSION, count=4):
    x, y = ned_to_global_item_xy(n, e, HOME)
    return MissionItem(seq, FRAME_GLOBAL, command, autocontinue=0, param1=float(count), x=x, y=y, mission_type=1)


def test_that_inclusion_and_exclusion_combine_as_px4():
    fence = Fence((FenceArea(fi.FENCE_POLYGON_INCLUSION, 0, SQUARE),
                   FenceArea(fi.FENCE_CIRCLE_EXCLUSION, 4, center_ne_m=(5.0, 5.0), radius_m=2.0)))
    assert fence.contains(0.0, 0.0)
    assert not fence.contains(11.0, 0.0)  # outside the inclusion
    assert not fence.contains(5.5, 5.0)  # inside the exclusion
    assert fence.contains(5.0, 7.5)
    assert Fence().contains(1e6, 1e6)  # an empty fence holds everything


def test_that_items_become_shapes_in_ned():
    items = [vertex(k, n, e) for k, (n, e) in enumerate(SQUARE)]
    x, y = ned_to_global_item_xy(0.0, 20.0, HOME)
    items.append(MissionItem(4, FRAME_GLOBAL, fi.FENCE_CIRCLE_INCLUSION, param1=5.0, x=x, y=y, mission_type=1))
    fence = fence_from_items(items, HOME)
    assert len(fence.areas) == 2
    for (n, e), (n0, e0) in zip(fence.areas[0].vertices_ne_m, SQUARE):
        assert n == pytest.approx(n0, abs=0.02) and e == pytest.approx(e0, abs=0.02)
    assert fence.areas[1].center_ne_m == pytest.approx((0.0, 20.0), abs=0.02)
    assert not fence.contains(0.0, 0.0)  # inside the square but not in the circle: both inclusions must hold


@given(st.floats(-20, 20), st.floats(-20, 20))
def test_that_a_square_polygon_is_the_box(n, e):
    area = FenceArea(fi.FENCE_POLYGON_INCLUSION, 0, SQUARE)
    if abs(abs(n) - 10) > 1e-6 and abs(abs(e) - 10) > 1e-6:
        assert area.covers(n, e) == (abs(n) < 10 and abs(e) < 10)


def test_that_the_distance_to_leave_finds_the_boundary():
    fence = Fence((FenceArea(fi.FENCE_POLYGON_INCLUSION, 0, SQUARE),))
    assert distance_to_leave_m(fence, 0.0, 0.0, 0.0, 50.0) == pytest.approx(10.0, abs=0.3)
    assert distance_to_leave_m(fence, 0.0, 0.0, math.pi / 4, 50.0) == pytest.approx(10 * math.sqrt(2), abs=0.3)
    assert distance_to_leave_m(fence, 0.0, 0.0, 0.0, 5.0) == 5.0


def _integrated_stop(v0, a0, a_max, j, dt=1e-4):
    """Bang-bang jerk to stop: lower the acceleration at -j until braking hard enough that
    ramping back at +j ends at v = 0 (what a time-optimal controller does)."""
    x, v, a = 0.0, v0, a0
    while v > 0 or a > 0:
        # velocity still gained if the acceleration were ramped to 0 now at jerk +j (a < 0)
        if a < 0 and v - a * a / (2 * j) <= 0:
            jerk = j
        elif a > -a_max:
            jerk = -j
        else:
            jerk = 0.0
        a = max(-a_max, a + jerk * dt)
        v += a * dt
        x += v * dt
        if v <= 0 and a >= 0:
            break
    return x


@pytest.mark.parametrize("v0, a0", [(5.0, 3.0), (1.0, 3.0), (0.0, 3.0), (8.0, 0.0), (0.5, 0.0)])
def test_that_the_braking_distance_is_the_jerk_limited_stop(v0, a0):
    assert braking_distance_m(v0, a0, 3.0, 4.0) == pytest.approx(_integrated_stop(v0, a0, 3.0, 4.0), rel=0.02, abs=0.02)


def test_that_the_brake_plan_stops_at_its_point_without_reversing():
    plan = BrakePlan.stopping((0.0, 0.0, -10.0), (5.0, 0.0, 0.0), (4.0, 0.0, -10.0), 100.0)
    speeds = [plan.sample(100.0 + k * 0.05, None)[1][0] for k in range(60)]
    assert plan.sample(100.0, None)[1] == pytest.approx((5.0, 0.0, 0.0))
    assert min(speeds) >= -1e-9 and plan.sample(200.0, None)[0] == (4.0, 0.0, -10.0)


RALLY = [(40.0, 0.0, -5.0), (5.0, 3.0, -5.0)]  # the second is within 10 m of home


def test_that_rtl_type_0_takes_the_closest_of_home_and_far_rally_points():
    d = rtl.choose(0, (30.0, 0.0, -10.0), (0.0, 0.0, 0.0), RALLY, None)
    assert d.kind == "rally" and d.index == 0
    d = rtl.choose(0, (8.0, 0.0, -10.0), (0.0, 0.0, 0.0), RALLY, None)
    assert d.kind == "home"  # the rally point near home is ignored, the far one is further than home


def test_that_rtl_types_1_3_and_5_weigh_the_mission_landing_and_rally_points():
    landing = rtl.MissionLanding(4, 5, (60.0, 0.0, 0.0))
    pos, home = (50.0, 0.0, -10.0), (0.0, 0.0, 0.0)
    assert rtl.choose(1, pos, home, [], landing) == rtl.Destination("mission landing", (60.0, 0.0, 0.0), 4)
    assert rtl.choose(1, (1.0, 0.0, -10.0), home, [], landing).kind == "mission landing"  # home not considered
    assert rtl.choose(3, (1.0, 0.0, -10.0), home, [], landing).kind == "home"
    assert rtl.choose(3, pos, home, RALLY, landing).kind == "mission landing"
    assert rtl.choose(3, (38.0, 0.0, -10.0), home, RALLY, landing).kind == "rally"
    assert rtl.choose(0, pos, home, [], landing).kind == "home"  # type 0 never takes the mission landing
    assert rtl.choose(5, pos, home, [], landing).kind == "here"
    assert rtl.choose(5, (6.0, 0.0, -10.0), home, RALLY, None).index == 1  # type 5 takes rally points near home


def test_that_rtl_type_2_and_4_follow_the_mission():
    landing = rtl.MissionLanding(8, 9, (60.0, 0.0, 0.0))
    assert rtl.choose(2, (0, 0, 0), (0, 0, 0), RALLY, landing, 3, True).kind == "mission path"
    assert rtl.choose(2, (0, 0, 0), (0, 0, 0), RALLY, None, 3, True).kind == "reverse mission"
    assert rtl.choose(2, (0, 0, 0), (0, 0, 0), RALLY, None, 0, False).kind == "home"
    assert rtl.choose(4, (0, 0, 0), (0, 0, 0), [], landing, 6, True).kind == "mission path"  # 2 ahead < 6 behind
    assert rtl.choose(4, (0, 0, 0), (0, 0, 0), [], landing, 2, True).kind == "reverse mission"


def test_that_the_mission_landing_starts_at_do_land_start():
    items = [MissionItem(0, 3, 22), MissionItem(1, 3, 16), MissionItem(2, 2, 189), MissionItem(3, 3, 16),
             MissionItem(4, 3, 21)]
    where = {1: (10.0, 0.0, -5.0), 3: (20.0, 0.0, -5.0)}
    landing = rtl.mission_landing(items, lambda it: where.get(it.seq))
    assert landing == rtl.MissionLanding(2, 4, (20.0, 0.0, -5.0))
    assert rtl.mission_landing(items[:4], lambda it: where.get(it.seq)) is None  # no landing: none


@pytest.mark.parametrize("command", sorted(fi.CIRCLE_COMMANDS | fi.POLYGON_COMMANDS | {fi.RALLY_POINT}))
def test_that_a_fence_or_rally_item_at_latitude_and_longitude_0_0_is_accepted_as_px4_does(command):
    item = MissionItem(0, FRAME_GLOBAL, command, param1=3.0 if command in fi.POLYGON_COMMANDS else 10.0,
                       x=0, y=0, mission_type=2 if command == fi.RALLY_POINT else 1)
    check = fi.validate_rally_item if command == fi.RALLY_POINT else fi.validate_fence_item
    assert check(item, 3).ok
