"""DO_SET_ROI's modes as PX4's navigator takes them: 4 (target) is ACCEPTED and replaces the
region of interest by none (nothing in PX4 tracks a target: vmount leaves it a TODO, the
heading follows only a location), with a STATUSTEXT saying so; a mode MAVLink does not define
is UNSUPPORTED."""
from __future__ import annotations

from types import SimpleNamespace

from pymavlink.dialects.v20 import common as mavlink

from mavreact.vehicle.commander.state_machine import MavResult
from mavreact.vehicle.link.commands import Command
from mavreact.vehicle.payload.commands import COMMANDS, set_roi


class Payload:
    def __init__(self):
        self.roi_ned_m, self.roi_next_waypoint, self.events = (5.0, 5.0, 0.0), False, []

    def set_roi(self, roi):
        self.roi_ned_m = roi

    def set_roi_next_waypoint(self, yaw_offset_rad=0.0):
        self.roi_ned_m, self.roi_next_waypoint, self.yaw_offset_rad = None, True, yaw_offset_rad

    def event(self, kind, detail, severity=6):
        self.events.append((kind, detail))


def roi(mode):
    return Command(mavlink.MAV_CMD_DO_SET_ROI, (float(mode), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), 0, False)


def test_that_mode_4_is_accepted_as_px4_does_and_aims_at_nothing_any_more():
    v = SimpleNamespace(payload=Payload())
    assert set_roi(v, roi(mavlink.MAV_ROI_TARGET), None)[0] is MavResult.ACCEPTED
    assert v.payload.roi_ned_m is None
    assert "mode 4 (target) accepted as PX4 does" in v.payload.events[-1][1]


def test_that_a_mode_mavlink_does_not_define_is_unsupported():
    v = SimpleNamespace(payload=Payload())
    result, reason = set_roi(v, roi(7), None)
    assert result is MavResult.UNSUPPORTED and "0 to 4" in reason and v.payload.roi_ned_m == (5.0, 5.0, 0.0)


def test_that_roi_next_waypoint_with_an_offset_turns_the_heading_by_the_yaw_offset():
    v = SimpleNamespace(payload=Payload())
    cmd = Command(mavlink.MAV_CMD_DO_SET_ROI_WPNEXT_OFFSET, (0.0, 0.0, 0.0, 0.0, -10.0, 0.0, 90.0), 2, True)
    assert COMMANDS[mavlink.MAV_CMD_DO_SET_ROI_WPNEXT_OFFSET](v, cmd, None)[0] is MavResult.ACCEPTED
    assert v.payload.roi_next_waypoint and abs(v.payload.yaw_offset_rad - 1.5707963) < 1e-6
