"""MAV_CMD_DO_SET_HOME as PX4's commander (param1 = 1: here; else lat/lon/alt, finite or
DENIED), from a COMMAND_LONG and from a mission item: the mission's later relative-altitude
items stand on the new home and a return goes there. Real Autopilot, MissionService and
command handler, on an ideal vehicle that is where its reference is."""
from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from mavreact.estimation.state import LocalFrame
from mavreact.mission.geo import ned_to_global_item_xy
from mavreact.mission.items import FRAME_GLOBAL_RELATIVE_ALT_INT, FRAME_MISSION, MissionItem
from mavreact.mission.validate import validate_item as check_item
from mavreact.protocol.modes import FlightMode
from mavreact.vehicle.commander.state_machine import Autopilot, MavResult
from mavreact.vehicle.link.commands import Command, do_set_home, from_mission_item
from mavreact.vehicle.link.mission_protocol import MissionService
from mavreact.vehicle.services.params import ParamTable
from sitl.geodesy import DEFAULT_HOME, Home

ORIGIN = Home(*DEFAULT_HOME)
SET_HOME, WP = 179, 16


class Vehicle:
    """What the handler and the mission service read of a vehicle."""

    def __init__(self):
        self.params = ParamTable()
        self.texts, self.sent = [], []
        self.autopilot = Autopilot(self.params, statustext=self.statustext)
        self.estimator = SimpleNamespace(frame=LocalFrame(ORIGIN))
        self.origin, self.sysid, self.terrain = ORIGIN, 1, None

    @property
    def home(self):
        h = self.autopilot.home_ned_m
        return None if h is None else Home(*self.estimator.frame.to_geodetic(h))

    def home_alt_m(self):
        return ORIGIN.alt_m - self.autopilot.home_ned_m[2]

    def statustext(self, text, severity=6):
        self.texts.append(text)

    def send_named(self, name, link=None):
        self.sent.append(name)
        return True

    def send(self, msg, link=None, to=None):
        pass

    def requester(self):
        return None

    def write_allowed(self, inbound):
        return True

    def run_command(self, cmd):
        return do_set_home(self, cmd, None) if cmd.command == SET_HOME else (MavResult.UNSUPPORTED, "")


def flying(pos=(10.0, 5.0, -10.0)):
    v = Vehicle()
    v.autopilot.state = SimpleNamespace(t_s=0.0, pos_ned_m=pos, vel_ned_m_s=(0.0, 0.0, 0.0), q=(1.0, 0.0, 0.0, 0.0))
    v.autopilot.home_ned_m = (0.0, 0.0, 0.0)
    return v


def command(param1=0.0, lat=math.nan, lon=math.nan, alt=math.nan, frame=0):
    return Command(SET_HOME, (param1, 0.0, 0.0, 0.0, lat, lon, alt), frame, True)


def test_that_set_home_takes_here_or_the_given_point_and_refuses_what_is_not_a_point():
    v = flying()
    assert do_set_home(v, command(1.0), None)[0] is MavResult.ACCEPTED
    assert v.autopilot.home_ned_m == (10.0, 5.0, -10.0) and v.sent == ["HOME_POSITION"]
    lat, lon, _ = v.estimator.frame.to_geodetic((100.0, -50.0, 0.0))
    assert do_set_home(v, command(0.0, lat, lon, ORIGIN.alt_m + 3.0), None)[0] is MavResult.ACCEPTED
    assert v.autopilot.home_ned_m == pytest.approx((100.0, -50.0, -3.0), abs=1e-3)
    result, reason = do_set_home(v, command(0.0), None)
    assert result is MavResult.DENIED and "finite" in reason
    assert do_set_home(v, command(0.0, 91.0, 0.0, 0.0), None)[0] is MavResult.DENIED
    v.autopilot.state = None
    assert do_set_home(v, command(1.0), None)[0] is MavResult.TEMPORARILY_REJECTED


def test_that_the_loader_takes_set_home_here_anywhere_and_a_point_only_in_a_global_frame():
    assert check_item(MissionItem(3, FRAME_MISSION, SET_HOME, param1=1.0), 5, None).ok
    assert not check_item(MissionItem(3, FRAME_MISSION, SET_HOME, param1=0.0), 5, None).ok
    x, y = ned_to_global_item_xy(10.0, 10.0, ORIGIN)
    assert check_item(MissionItem(3, FRAME_GLOBAL_RELATIVE_ALT_INT, SET_HOME, x=x, y=y, z=0.0), 5, None).ok
    assert not check_item(MissionItem(3, FRAME_GLOBAL_RELATIVE_ALT_INT, SET_HOME, x=0, y=0, z=0.0), 5, None).ok


def test_that_a_mission_set_home_moves_home_for_the_items_after_it_and_for_the_return():
    def at(seq, n, e, z):
        x, y = ned_to_global_item_xy(n, e, ORIGIN)
        return MissionItem(seq, FRAME_GLOBAL_RELATIVE_ALT_INT, WP, x=x, y=y, z=z)
    items = [at(0, 20.0, 0.0, 10.0), MissionItem(1, FRAME_MISSION, SET_HOME, param1=1.0), at(2, 20.0, 20.0, 5.0)]
    v = flying((0.0, 0.0, -10.0))
    service = MissionService(v, stream_current=False)
    assert service.store.load(items).ok
    v.autopilot.mission, v.autopilot.armed = service, True
    v.autopilot.landed = v.autopilot.landed.IN_AIR
    v.autopilot.set_mode(FlightMode.MISSION, 0.0)
    state, t, path = v.autopilot.state, 0.0, []
    while t < 120.0 and v.autopilot.mode is FlightMode.MISSION:
        ref = v.autopilot.step(state)
        path.append(tuple(ref.pos_ned_m))
        t += 0.02
        state = SimpleNamespace(t_s=t, pos_ned_m=tuple(ref.pos_ned_m), vel_ned_m_s=tuple(ref.vel_ned_m_s),
                                q=(1.0, 0.0, 0.0, 0.0))
    assert v.autopilot.home_ned_m == pytest.approx((20.0, 0.0, -10.0), abs=0.01)  # where item 1 was reached
    assert path[-1] == pytest.approx((20.0, 20.0, -15.0), abs=0.01)  # 5 m above the new home, not the old one
    assert any("home set" in text for text in v.texts)
    assert from_mission_item(items[1]).params[0] == 1.0
