"""Return mode by RTL_TYPE on the real controller + sitl (--speed max), from a mission flown
part way: type 1 flies the mission's landing (from its landing start) and touches down
there, not at home; type 5 with a rally point lands at the rally point. Checked on the
telemetry positions."""
from __future__ import annotations

import math

import pytest
from pymavlink import mavutil
from test_geofence_flight import at
from vehicle_helpers import Client, start_pair

from mavreact.ground import mission_client
from mavreact.mission import fence_items as fi
from mavreact.mission.items import (
    FRAME_MISSION,
    MISSION_TYPE_RALLY,
    NAV_LAND,
    NAV_TAKEOFF,
    MissionItem,
)

pytestmark = [pytest.mark.integration, pytest.mark.slow]
MAV_CMD_MISSION_START, MAV_CMD_COMPONENT_ARM_DISARM, MAV_CMD_NAV_RETURN_TO_LAUNCH = 300, 400, 20
DO_LAND_START = 189
LAND_AT = (30.0, 25.0)


def return_from_mission(processes, instance, params: dict, rally=()):
    """Fly take off -> 30 m north -> DO_LAND_START -> the landing point; at item 1 command RTL;
    record until disarmed."""
    start_pair(processes, instance)
    c = Client(instance)
    c.connect()
    for name, value in params.items():
        assert c.set_param(name, value).param_value == pytest.approx(value)
    mission = [at(0, 0, 0, 8.0, NAV_TAKEOFF), at(1, 30.0, 0.0, 8.0), MissionItem(2, FRAME_MISSION, DO_LAND_START),
               at(3, *LAND_AT, 8.0), at(4, *LAND_AT, 0.0, NAV_LAND)]
    for items, kind in ((mission, 0), (list(rally), MISSION_TYPE_RALLY)):
        outcome = mission_client.upload(c.conn, items, mission_type=kind)
        assert outcome.ok, outcome.message()
    assert c.command(MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    assert c.command(MAV_CMD_MISSION_START) == 0
    c.wait(lambda m: m.get_type() == "MISSION_ITEM_REACHED" and m.seq == 1, 60, "item 1 reached")
    start = len(c.log)
    assert c.command(MAV_CMD_NAV_RETURN_TO_LAUNCH) == 0
    track, armed, seen = [], True, False
    texts = [m.text for m in c.log[start:] if m.get_type() == "STATUSTEXT"]  # the ones the command's wait read
    while True:
        m = c.wait(lambda m: m.get_type() in ("LOCAL_POSITION_NED", "STATUSTEXT", "HEARTBEAT"), 60, "return")
        if m.get_type() == "STATUSTEXT":
            texts.append(m.text)
        elif m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:
            armed = bool(m.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
            seen = seen or mavutil.mode_string_v10(m) == "RTL"
        elif m.get_type() == "LOCAL_POSITION_NED":
            track.append((m.x, m.y, m.z))
        if seen and not armed:
            break
    c.close()
    return track, texts


def test_that_rtl_type_1_lands_at_the_mission_landing(processes, instance):
    track, texts = return_from_mission(processes, instance, {"RTL_TYPE": 1})
    assert any("return to mission landing from item 2" in t for t in texts), texts  # the DO_LAND_START
    n, e, d = track[-1]
    assert math.hypot(n - LAND_AT[0], e - LAND_AT[1]) < 1.5 and abs(d) < 0.5, track[-1]


def test_that_rtl_type_5_lands_at_the_rally_point(processes, instance):
    rally = [at(0, 10.0, -15.0, 5.0, fi.RALLY_POINT, autocontinue=0, mission_type=MISSION_TYPE_RALLY)]
    track, texts = return_from_mission(processes, instance, {"RTL_TYPE": 5, "RTL_RETURN_ALT": 3.0}, rally)
    assert any("return to rally point 0" in t for t in texts), texts
    n, e, d = track[-1]
    assert math.hypot(n - 10.0, e + 15.0) < 1.5 and abs(d) < 0.5, track[-1]
