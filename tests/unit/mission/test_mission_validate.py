"""Per-item MAV_MISSION_RESULT verdicts: each names the field that is wrong and why."""
from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink

from mavreact.mission.items import (
    DO_CHANGE_SPEED,
    DO_JUMP,
    FRAME_GLOBAL,
    FRAME_GLOBAL_RELATIVE_ALT_INT,
    FRAME_LOCAL_NED,
    FRAME_MISSION,
    NAV_LAND,
    NAV_LOITER_TIME,
    NAV_LOITER_TURNS,
    NAV_RETURN_TO_LAUNCH,
    NAV_TAKEOFF,
    NAV_WAYPOINT,
    MissionItem,
)
from mavreact.mission.validate import MissionResult as R
from mavreact.mission.validate import flight_problem, result_name, validate_item, validate_mission
from sitl.geodesy import Home

HOME = Home(47.397742, 8.545594, 488.0)
LAT, LON = 473977420, 85455940


def wp(**kw):
    base = dict(seq=0, frame=FRAME_GLOBAL_RELATIVE_ALT_INT, command=NAV_WAYPOINT, x=LAT, y=LON, z=10.0)
    base.update(kw)
    return MissionItem(**base)


def test_that_the_enum_matches_mavlinks_numbers():
    assert R.INVALID_PARAM1 == mavlink.MAV_MISSION_INVALID_PARAM1 == 6
    assert R.INVALID_PARAM7 == 12 and R.INVALID_SEQUENCE == 13 and R.DENIED == 14
    assert result_name(R.NO_SPACE) == "MAV_MISSION_NO_SPACE"


@pytest.mark.parametrize("item, result, words", [
    (wp(param1=-1.0), R.INVALID_PARAM1, "hold time"),
    (wp(param1=math.nan), R.INVALID_PARAM1, "hold time"),
    (wp(param2=-0.5), R.INVALID_PARAM2, "acceptance radius"),
    (wp(param4=math.inf), R.INVALID_PARAM4, "yaw"),
    (wp(x=910000000), R.INVALID_PARAM5_X, "latitude"),
    (wp(y=-1810000000), R.INVALID_PARAM6_Y, "longitude"),
    (wp(z=math.nan), R.INVALID_PARAM7, "altitude"),
    (wp(frame=FRAME_MISSION), R.UNSUPPORTED_FRAME, "frame 2"),
    (wp(frame=9), R.UNSUPPORTED_FRAME, "frame 9"),
    (wp(command=216, frame=FRAME_MISSION), R.UNSUPPORTED, "216 DO_SPRAYER, ArduPilot only"),
    (wp(command=mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION), R.UNSUPPORTED, "geofence"),
    (wp(command=mavlink.MAV_CMD_DO_VTOL_TRANSITION, frame=FRAME_MISSION, param1=4.0), R.INVALID_PARAM1, "quadrotor"),
    (wp(command=mavlink.MAV_CMD_NAV_ARC_WAYPOINT), R.UNSUPPORTED, "quadrotor"),
    (wp(command=mavlink.MAV_CMD_CONDITION_YAW, frame=FRAME_MISSION, param1=math.nan), R.INVALID_PARAM1, "NaN"),
    (wp(command=NAV_TAKEOFF, z=0.0), R.INVALID_PARAM7, "takeoff altitude"),
    (wp(command=NAV_TAKEOFF, frame=FRAME_LOCAL_NED, x=0.0, y=0.0, z=5.0), R.INVALID_PARAM7, "< 0 in NED"),
    (wp(command=NAV_LOITER_TURNS, param1=0.0, param3=10.0), R.INVALID_PARAM1, "turns"),
    (wp(command=NAV_LOITER_TURNS, param1=2.0, param3=0.0), R.INVALID_PARAM3, "radius"),
    (wp(command=NAV_LOITER_TIME, param1=-3.0), R.INVALID_PARAM1, "loiter time"),
    (wp(command=DO_CHANGE_SPEED, frame=FRAME_MISSION, param1=7.0, param2=3.0), R.INVALID_PARAM1, "speed type"),
    (wp(command=DO_CHANGE_SPEED, frame=FRAME_MISSION, param1=1.0, param2=0.0), R.INVALID_PARAM2, "speed"),
    (wp(seq=2, command=DO_JUMP, frame=FRAME_MISSION, param1=5.0, param2=1.0), R.INVALID_PARAM1, "jump target"),
    (wp(seq=2, command=DO_JUMP, frame=FRAME_MISSION, param1=2.0, param2=1.0), R.INVALID_PARAM1, "itself"),
    (wp(seq=2, command=DO_JUMP, frame=FRAME_MISSION, param1=0.0, param2=1.5), R.INVALID_PARAM2, "repeat"),
])
def test_that_each_bad_field_gets_its_result_and_a_reason(item, result, words):
    verdict = validate_item(item, count=4, home=HOME)
    assert verdict.result is result
    assert words in verdict.reason and f"item {item.seq}" in verdict.reason


@pytest.mark.parametrize("item", [
    wp(), wp(param4=math.nan), wp(param3=math.nan),  # unused params: stored as they are
    wp(command=NAV_TAKEOFF, x=0, y=0, z=10.0, param4=math.nan),
    wp(command=NAV_LAND, x=0, y=0, z=0.0),
    wp(command=NAV_LOITER_TURNS, param1=2.0, param3=-10.0),
    wp(command=NAV_RETURN_TO_LAUNCH, frame=FRAME_MISSION, x=0, y=0, z=0.0),
    wp(command=DO_CHANGE_SPEED, frame=FRAME_MISSION, param1=1.0, param2=-1.0),
    wp(command=DO_CHANGE_SPEED, frame=FRAME_GLOBAL_RELATIVE_ALT_INT, param1=0.0, param2=1.5),
    wp(seq=3, command=DO_JUMP, frame=FRAME_MISSION, param1=0.0, param2=-1.0),
    wp(frame=FRAME_LOCAL_NED, x=5.0, y=5.0, z=-10.0),
    wp(autocontinue=0),  # PX4's navigator holds at it until the mission is continued
])
def test_that_good_items_are_accepted(item):
    assert validate_item(item, count=4, home=HOME).ok


def test_that_distance_is_not_checked_without_home():
    assert validate_item(wp(x=LAT + 10000000), count=1, home=None).ok


def test_that_a_mission_out_of_sequence_is_invalid_sequence():
    items = [wp(seq=0), wp(seq=2)]
    verdict = validate_mission(items, HOME)
    assert verdict.result is R.INVALID_SEQUENCE and "position 1" in verdict.reason
    assert validate_mission([wp(seq=0), wp(seq=1)], HOME).ok


def test_that_distance_and_amsl_takeoff_are_checked_at_mission_start_not_on_upload():
    far = wp(x=LAT + 1000000)  # 0.1 deg = 11 km north
    low = wp(command=NAV_TAKEOFF, frame=FRAME_GLOBAL, z=480.0)  # AMSL, below home's 488 m
    assert validate_item(far, count=1, home=HOME).ok and validate_item(low, count=1, home=HOME).ok  # stored, as PX4
    assert "km from home" in flight_problem([far], HOME)
    assert "above home" in flight_problem([low], HOME)
    assert flight_problem([wp()], HOME) == ""
