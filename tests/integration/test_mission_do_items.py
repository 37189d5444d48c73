"""A mission's DO items reach the vehicle's command handler as they are flown (PX4's navigator
publishes a vehicle_command for them): MAVSDK's DO_GIMBAL_MANAGER_CONFIGURE, a camera start
and stop, and ArduPilot-style DO items in a global frame; the mission flies on to its end and
the camera really took pictures between the two camera items."""
from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import common as mavlink
from vehicle_helpers import Client, start_pair, upload_items

from mavreact.mission.geo import ned_to_global_item_xy
from mavreact.mission.items import FRAME_GLOBAL_RELATIVE_ALT, FRAME_MISSION, MissionItem
from sitl.geodesy import DEFAULT_HOME, Home

pytestmark = pytest.mark.integration
HOME = Home(*DEFAULT_HOME)
REL = FRAME_GLOBAL_RELATIVE_ALT


def at(seq, north, east, command=mavlink.MAV_CMD_NAV_WAYPOINT, z=8.0):
    x, y = ned_to_global_item_xy(north, east, HOME)
    return MissionItem(seq, REL, command, x=x, y=y, z=z)


def test_that_do_items_go_to_the_command_handler_and_the_mission_flies_on(processes, instance):
    start_pair(processes, instance)
    c = Client(instance)
    c.connect()
    items = [at(0, 0.0, 0.0, mavlink.MAV_CMD_NAV_TAKEOFF),
             MissionItem(1, FRAME_MISSION, mavlink.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE, param1=-2.0, param2=-2.0,
                         param3=-1.0, param4=-1.0),
             MissionItem(2, REL, mavlink.MAV_CMD_IMAGE_START_CAPTURE, param2=0.5),  # Mission Planner: any frame
             at(3, 15.0, 0.0),
             MissionItem(4, FRAME_MISSION, mavlink.MAV_CMD_IMAGE_STOP_CAPTURE),
             MissionItem(5, FRAME_MISSION, mavlink.MAV_CMD_DO_LAND_START),
             at(6, 15.0, 10.0)]
    assert upload_items(c, items) == mavlink.MAV_MISSION_ACCEPTED
    assert c.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    assert c.command(mavlink.MAV_CMD_MISSION_START) == 0
    c.wait(lambda m: m.get_type() == "MISSION_ITEM_REACHED" and m.seq == 6, 90, "the last item reached")
    shots = [m for m in c.log if m.get_type() == "CAMERA_IMAGE_CAPTURED"]
    assert len(shots) >= 2  # a picture every 0.5 s from item 2 to item 4
    texts = [m.text for m in c.log if m.get_type() == "STATUSTEXT"]
    assert not any("mission stopped" in t for t in texts), texts
    c.close()
