"""Mission item positions around home against pymap3d's independent WGS-84 conversion."""
from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mavreact.mission import geo
from mavreact.mission.items import (
    FRAME_GLOBAL,
    FRAME_GLOBAL_INT,
    FRAME_GLOBAL_RELATIVE_ALT,
    FRAME_GLOBAL_RELATIVE_ALT_INT,
    FRAME_LOCAL_NED,
    FRAME_MISSION,
    NAV_LAND,
    NAV_WAYPOINT,
    MissionItem,
)
from sitl.geodesy import Home

pymap3d = pytest.importorskip("pymap3d", reason="pymap3d is the reference conversion (test extra)")

HOMES = [Home(47.397742, 8.545594, 488.0), Home(-33.86, 151.21, 20.0), Home(64.1, -21.9, 5.0), Home(0.5, -78.0, 2800.0)]


@settings(max_examples=150, deadline=None)
@given(home=st.sampled_from(HOMES), bearing=st.floats(0, 2 * math.pi), dist=st.floats(0, 1000.0),
       rel_alt=st.floats(-50.0, 500.0), frame=st.sampled_from([FRAME_GLOBAL_INT, FRAME_GLOBAL_RELATIVE_ALT_INT]))
def test_that_global_items_land_within_1_cm_of_the_reference_within_1_km(home, bearing, dist, rel_alt, frame):
    # Fixture: a point dist metres from home, rounded to the degE7 integers an item carries.
    lat, lon, _ = pymap3d.ned2geodetic(dist * math.cos(bearing), dist * math.sin(bearing), 0.0,
                                       home.lat_deg, home.lon_deg, home.alt_m)
    x, y = int(round(lat * 1e7)), int(round(lon * 1e7))
    z = rel_alt if frame == FRAME_GLOBAL_RELATIVE_ALT_INT else home.alt_m + rel_alt
    item = MissionItem(0, frame, NAV_WAYPOINT, x=x, y=y, z=z)
    # Test
    n, e, d = geo.item_ned(item, home)
    # Assert: horizontal against the reference at home's height (the tangent plane the
    # vehicle flies in); vertical is the altitude difference by definition.
    rn, re, _ = pymap3d.geodetic2ned(x / 1e7, y / 1e7, home.alt_m, home.lat_deg, home.lon_deg, home.alt_m)
    assert math.hypot(n - rn, e - re) < 0.01
    assert d == pytest.approx(-rel_alt, abs=1e-9)


def test_that_relative_and_amsl_frames_differ_by_home_altitude():
    home = HOMES[0]
    rel = MissionItem(0, FRAME_GLOBAL_RELATIVE_ALT, NAV_WAYPOINT, x=473980000, y=85460000, z=10.0)
    amsl = rel.replace(frame=FRAME_GLOBAL, z=home.alt_m + 10.0)
    assert geo.item_ned(rel, home) == pytest.approx(geo.item_ned(amsl, home), abs=1e-9)
    assert geo.down_m(rel, home) == pytest.approx(-10.0)


def test_that_local_ned_items_are_taken_as_metres():
    item = MissionItem(0, FRAME_LOCAL_NED, NAV_WAYPOINT, x=5.0, y=5.0, z=-10.0)
    assert geo.item_ned(item, None) == (5.0, 5.0, -10.0)


def test_that_zero_lat_lon_means_no_horizontal_position():
    item = MissionItem(0, FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_LAND, x=0, y=0, z=0.0)
    assert geo.horizontal_ned(item, HOMES[0]) is None
    assert not geo.has_horizontal(item)
    assert geo.horizontal_ned(MissionItem(0, FRAME_MISSION, NAV_LAND), HOMES[0]) is None


def test_that_global_items_without_home_are_refused_with_a_reason():
    item = MissionItem(3, FRAME_GLOBAL_INT, NAV_WAYPOINT, x=473980000, y=85460000, z=500.0)
    with pytest.raises(ValueError, match="item 3.*home"):
        geo.item_ned(item, None)


def test_that_ned_to_global_item_xy_round_trips_to_the_degE7_quantum():
    home = HOMES[0]
    x, y = geo.ned_to_global_item_xy(123.4, -567.8, home)
    n, e = geo.horizontal_ned(MissionItem(0, FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_WAYPOINT, x=x, y=y), home)
    assert abs(n - 123.4) < 0.012 and abs(e + 567.8) < 0.012  # 1e-7 deg is 1.1 cm of latitude


def test_that_items_are_placed_in_the_origin_frame_when_home_is_elsewhere():
    origin = HOMES[0]
    # home 30 m north, 20 m east and 2 m above the origin
    lat, lon, _ = pymap3d.ned2geodetic(30.0, 20.0, 0.0, origin.lat_deg, origin.lon_deg, origin.alt_m)
    home = Home(lat, lon, origin.alt_m + 2.0)
    assert geo.home_ned(home, origin) == pytest.approx((30.0, 20.0, -2.0), abs=1e-6)
    rel = MissionItem(0, FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_WAYPOINT, x=int(round(lat * 1e7)), y=int(round(lon * 1e7)), z=10.0)
    n, e, d = geo.item_ned(rel, home, origin)
    assert math.hypot(n - 30.0, e - 20.0) < 0.012 and d == pytest.approx(-12.0)
    amsl = rel.replace(frame=FRAME_GLOBAL, z=origin.alt_m + 5.0)
    assert geo.down_m(amsl, home, origin) == pytest.approx(-5.0)
    local = MissionItem(0, FRAME_LOCAL_NED, NAV_WAYPOINT, x=1.0, y=2.0, z=-3.0)
    assert geo.item_ned(local, home, origin) == (1.0, 2.0, -3.0)  # LOCAL_NED is measured from the origin
