"""``mission show``'s table: leg distances and the flight-time estimate, against hand sums."""
from __future__ import annotations

import io
import math
from pathlib import Path

from rich.console import Console

from mavreact.mission import items as mi
from mavreact.mission.files import read_mission_file
from mavreact.mission.items import MissionItem
from mavreact.mission.summary import FlightLimits, format_duration, render_summary, summarize

REPO = Path(__file__).resolve().parents[3]
LOCAL = mi.FRAME_LOCAL_NED


def _local_distance_m(lat1, lon1, lat2, lon2):
    """Short-range distance on the WGS-84 ellipsoid from its local radii of curvature."""
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    phi = math.radians((lat1 + lat2) / 2)
    w = math.sqrt(1 - e2 * math.sin(phi) ** 2)
    meridian, normal = a * (1 - e2) / w**3, a / w
    dn = meridian * math.radians(lat2 - lat1)
    de = normal * math.cos(phi) * math.radians(lon2 - lon1)
    return math.hypot(dn, de)


def test_that_square_legs_match_an_independent_ellipsoidal_distance():
    mf = read_mission_file(REPO / "mission_files" / "square.waypoints")
    s = summarize(mf.items, mf.home)
    corners = [it for it in mf.items if it.command == mi.NAV_WAYPOINT]
    for a, b, leg in zip(corners, corners[1:], s.legs[2:]):
        assert abs(leg.distance_m - _local_distance_m(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg)) < 0.005
    assert abs(s.legs[0].distance_m - 10.0) < 1e-6  # takeoff: straight up 10 m
    assert abs(s.legs[1].distance_m - math.hypot(10, 10)) < 0.05


def test_that_time_is_distance_over_speed_plus_holds_with_climb_and_descent_limits():
    items = [MissionItem(0, LOCAL, mi.NAV_TAKEOFF, z=-12.0),
             MissionItem(1, LOCAL, mi.NAV_WAYPOINT, param1=4.0, x=30.0, y=40.0, z=-12.0),
             MissionItem(2, LOCAL, mi.NAV_LAND, x=30.0, y=40.0, z=0.0)]
    s = summarize(items, limits=FlightLimits(cruise_m_s=5.0, climb_m_s=3.0, descend_m_s=2.0))
    assert [round(leg.distance_m, 9) for leg in s.legs] == [12.0, 50.0, 12.0]
    assert math.isclose(s.total_time_s, 12 / 3 + (50 / 5 + 4) + 12 / 2)


def test_that_do_jump_repeats_and_do_change_speed_are_counted():
    items = [MissionItem(0, LOCAL, mi.NAV_WAYPOINT, x=0.0, y=0.0, z=0.0),
             MissionItem(1, LOCAL, mi.NAV_WAYPOINT, x=10.0, y=0.0, z=0.0),
             MissionItem(2, mi.FRAME_MISSION, mi.DO_JUMP, param1=0.0, param2=2.0),
             MissionItem(3, mi.FRAME_MISSION, mi.DO_CHANGE_SPEED, param1=1.0, param2=2.0, param3=-1.0),
             MissionItem(4, LOCAL, mi.NAV_WAYPOINT, x=10.0, y=10.0, z=0.0)]
    s = summarize(items, limits=FlightLimits(cruise_m_s=5.0))
    # 3 passes of 0 -> 10 -> back; the last hop after the speed change at 2 m/s.
    assert [leg.visits for leg in s.legs] == [3, 3, 3, 1, 1]
    assert math.isclose(s.total_distance_m, 10 + 10 + 10 + 10 + 10 + 10)
    assert math.isclose(s.total_time_s, 50 / 5 + 10 / 2)


def test_that_a_loiter_circle_counts_its_turns():
    items = [MissionItem(0, LOCAL, mi.NAV_LOITER_TURNS, param1=2.0, param3=-10.0, x=0.0, y=0.0, z=0.0)]
    s = summarize(items, limits=FlightLimits(cruise_m_s=1.5))
    assert math.isclose(s.total_distance_m, 10.0 + 2 * 2 * math.pi * 10.0)
    assert math.isclose(s.total_time_s, s.total_distance_m / 1.5)


def test_that_the_rendered_table_lists_every_item_and_the_totals():
    mf = read_mission_file(REPO / "mission_files" / "paper_case2.waypoints")
    out = io.StringIO()
    Console(file=out, width=160, color_system=None).print(render_summary(summarize(mf.items, mf.home), "case 2"))
    text = out.getvalue()
    for word in ("TAKEOFF", "DO_CHANGE_SPEED", "LOITER_TURNS", "LAND", "2 turns, radius 10 m counter-clockwise",
                 "ground speed 1.5 m/s", "4 items", "about 1 min"):
        assert word in text
    assert format_duration(3725) == "1 h 02 min" and format_duration(65) == "1 min 05 s"
