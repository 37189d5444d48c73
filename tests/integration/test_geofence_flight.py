"""A mission flown into a geofence by the real controller + sitl (--speed max): the action
``GF_ACTION`` names is taken before the fence, checked on the telemetry positions against the
fence geometry. Hold stops short inside the fence; warning only flies on through it; return
with a rally point closer than home lands at the rally point, not at home. Fence, rally points
and mission go up with the ground mission client, one mission type each."""
from __future__ import annotations

import math

import pytest
from pymavlink import mavutil
from vehicle_helpers import Client, start_pair

from mavreact.ground import mission_client
from mavreact.mission import fence_items as fi
from mavreact.mission.geo import ned_to_global_item_xy
from mavreact.mission.items import (
    FRAME_GLOBAL,
    FRAME_GLOBAL_RELATIVE_ALT_INT,
    MISSION_TYPE_FENCE,
    MISSION_TYPE_RALLY,
    NAV_LAND,
    NAV_TAKEOFF,
    NAV_WAYPOINT,
    MissionItem,
)
from sitl.geodesy import DEFAULT_HOME, Home

pytestmark = [pytest.mark.integration, pytest.mark.slow]
HOME = Home(*DEFAULT_HOME)
FENCE_HALF_M = 30.0  # the inclusion square: north and east within +-30 m of home
MAV_CMD_MISSION_START, MAV_CMD_COMPONENT_ARM_DISARM = 300, 400


def at(seq, north, east, z=10.0, command=NAV_WAYPOINT, frame=FRAME_GLOBAL_RELATIVE_ALT_INT, **kw):
    x, y = ned_to_global_item_xy(north, east, HOME)
    return MissionItem(seq, frame, command, x=x, y=y, z=z, **kw)


def square_fence():
    corners = [(-FENCE_HALF_M, -FENCE_HALF_M), (-FENCE_HALF_M, FENCE_HALF_M), (FENCE_HALF_M, FENCE_HALF_M),
               (FENCE_HALF_M, -FENCE_HALF_M)]
    return [at(k, n, e, 0.0, fi.FENCE_POLYGON_INCLUSION, FRAME_GLOBAL, param1=4.0, autocontinue=0,
               mission_type=MISSION_TYPE_FENCE) for k, (n, e) in enumerate(corners)]


def fly_into_fence(processes, instance, params: dict, rally=(), until_north_m=math.inf):
    """Take off, head 60 m north (the fence is at 30 m), record until the vehicle settles
    (holding still, or landed and disarmed) or passes ``until_north_m``."""
    start_pair(processes, instance)
    c = Client(instance)
    c.connect()
    for name, value in params.items():
        assert c.set_param(name, value).param_value == pytest.approx(value)
    mission = [at(0, 0, 0, 10.0, NAV_TAKEOFF), at(1, 60.0, 0.0, 10.0), at(2, 60.0, 0.0, 0.0, NAV_LAND)]
    for items, kind in ((mission, 0), (square_fence(), MISSION_TYPE_FENCE), (list(rally), MISSION_TYPE_RALLY)):
        c.drain()
        outcome = mission_client.upload(c.conn, items, mission_type=kind)
        assert outcome.ok, outcome.message()
    assert c.command(MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    assert c.command(MAV_CMD_MISSION_START) == 0
    track, texts = [], []
    seen_armed = armed = False
    mode = ""
    while True:
        m = c.wait(lambda m: m.get_type() in ("LOCAL_POSITION_NED", "STATUSTEXT", "HEARTBEAT"), 60, "flight")
        if m.get_type() == "STATUSTEXT":  # long texts come as chunks sharing an id
            if m.id and m.chunk_seq > 0 and texts:
                texts[-1] += m.text
            else:
                texts.append(m.text)
        elif m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:  # the autopilot, not the camera
            armed = bool(m.base_mode & 128)
            mode = mavutil.mode_string_v10(m)
        elif m.get_type() == "LOCAL_POSITION_NED":
            track.append((m.time_boot_ms / 1000.0, m.x, m.y, m.z, math.sqrt(m.vx ** 2 + m.vy ** 2 + m.vz ** 2)))
        t_now = track[-1][0] if track else 0.0
        seen_armed = seen_armed or armed
        if track and (t_now > 150.0 or (seen_armed and not armed) or track[-1][1] > until_north_m):
            break
        if track and any("geofence" in t for t in texts) and t_now > 10.0:
            recent = [p for p in track if p[0] > t_now - 8.0]
            if mode == "LOITER" and recent[0][0] < t_now - 7.0 and max(p[4] for p in recent) < 0.3:
                break
    # FENCE_STATUS and SYS_STATUS come at 1 Hz of wall time: at --speed max the flight settles
    # within a second of the breach, so take samples sent after it
    c.wait_type("FENCE_STATUS", 5)
    c.wait_type("SYS_STATUS", 5)
    c.close()
    return track, texts, dict(c.last)


def test_that_hold_stops_short_of_the_fence(processes, instance):
    track, texts, last = fly_into_fence(processes, instance, {"GF_ACTION": 2})
    assert any("geofence breach predicted" in t and "holding" in t for t in texts), texts
    north_max = max(p[1] for p in track)
    assert 15.0 < north_max < FENCE_HALF_M, north_max  # never crossed the fence, yet flew most of the way
    n_end, e_end = track[-1][1:3]
    assert abs(e_end) < 1.0 and n_end < FENCE_HALF_M - 1.0 and track[-1][4] < 0.3  # holding inside
    bit = 1 << 20  # MAV_SYS_STATUS_GEOFENCE: present, enabled, healthy again (the breach was avoided)
    status = last["SYS_STATUS"]
    assert status.onboard_control_sensors_present & status.onboard_control_sensors_enabled & bit
    assert status.onboard_control_sensors_health & bit
    fence = last["FENCE_STATUS"]
    assert fence.breach_count == 1 and fence.breach_type == 3 and fence.breach_status == 0


def test_that_warning_only_flies_through(processes, instance):
    track, texts, _ = fly_into_fence(processes, instance, {"GF_ACTION": 1}, until_north_m=45.0)
    assert any("geofence breach predicted" in t and "warning only" in t for t in texts), texts
    assert max(p[1] for p in track) > 45.0  # it went on, out of the fence


def test_that_return_goes_to_the_closer_rally_point_and_lands_there(processes, instance):
    rally = [at(0, 25.0, 8.0, 5.0, fi.RALLY_POINT, autocontinue=0, mission_type=MISSION_TYPE_RALLY)]
    track, texts, _ = fly_into_fence(processes, instance, {"GF_ACTION": 3, "RTL_TYPE": 0, "RTL_RETURN_ALT": 5.0},
                                     rally)
    assert any("return to rally point 0" in t for t in texts), texts
    assert max(p[1] for p in track) < FENCE_HALF_M
    n_end, e_end, d_end, speed = track[-1][1:]
    assert math.hypot(n_end - 25.0, e_end - 8.0) < 1.5, (n_end, e_end)  # at the rally point, 26 m from home
    assert abs(d_end) < 0.5 and speed < 0.3  # on the ground
