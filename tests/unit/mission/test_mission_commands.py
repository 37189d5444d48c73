"""The command table and the items it flies: names from pymavlink, what is handed to the command
handler, and the navigation/sequencing items flown by the executor (followed by an ideal
vehicle that is where its reference is, so that the reference itself is what is measured)."""
from __future__ import annotations

import importlib.util
import math
import re
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink

from mavreact.mission import commands
from mavreact.mission.executor import Event, MissionExecutor
from mavreact.mission.items import FRAME_GLOBAL_TERRAIN_ALT, FRAME_LOCAL_NED, FRAME_MISSION, MissionItem
from mavreact.mission.summary import summarize
from sitl.geodesy import Home

REPO = Path(__file__).resolve().parents[3]
HOME = Home(47.397742, 8.545594, 488.0)
HANDED = (195, 197, 201, 205, 1000, 1001, 530, 2000, 2001, 203, 206, 214, 2500, 2501, 211, 42600, 183, 181, 182,
          184, 208)


def local(seq, cmd, x=0.0, y=0.0, z=-10.0, **kw):
    return MissionItem(seq, FRAME_LOCAL_NED, cmd, x=x, y=y, z=z, **kw)


def do(seq, cmd, **kw):
    return MissionItem(seq, FRAME_MISSION, cmd, **kw)


def follow(ex: MissionExecutor, t_max_s: float, dt_s: float = 0.02, start=(0.0, 0.0, -10.0)):
    """Fly ``ex`` with a vehicle that is always at its reference: [(t, Reference)], events."""
    pos, vel, t, out, events = tuple(start), (0.0, 0.0, 0.0), 0.0, [], []
    while t < t_max_s:
        ref = ex.reference(t, pos, vel)
        events.extend((t, e) for e in ex.drain_events())
        if ref is None:
            break
        out.append((t, ref))
        pos, vel = tuple(ref.pos_ned_m), tuple(ref.vel_ned_m_s)
        t += dt_s
    return out, events


def seqs(events, kind):
    return [e.seq for _, e in events if e.event is kind]


def test_that_names_come_from_pymavlink_and_ardupilot_commands_are_named_as_such():
    assert commands.command_name(16) == "NAV_WAYPOINT" and commands.command_name(1001) == "DO_GIMBAL_MANAGER_CONFIGURE"
    assert commands.refusal(216) == ("216 DO_SPRAYER, ArduPilot only: not flown by this vehicle (PX4 refuses it "
                                     "too); remove the item to load the rest")
    assert commands.refusal(65000) == "65000 is not a MAVLink command; remove the item to load the rest"
    assert "not a mission command this vehicle flies" in commands.refusal(mavlink.MAV_CMD_DO_MOTOR_TEST)
    assert "quadrotor" in commands.refusal(mavlink.MAV_CMD_NAV_ARC_WAYPOINT)


@pytest.mark.parametrize("command", HANDED)
def test_that_payload_do_commands_load_and_go_to_the_command_handler(command):
    spec = commands.get(command)
    assert spec.loadable and spec.support is commands.Support.HANDLER
    handed = []
    items = [local(0, 16, 5.0, 0.0), do(1, command), local(2, 16, 10.0, 0.0)]
    ex = MissionExecutor(items, HOME, command_handler=handed.append)
    _, events = follow(ex, 60.0)
    assert [it.command for it in handed] == [command]
    assert seqs(events, Event.REACHED) == [0, 1, 2] and events[-1][1].event is Event.COMPLETE


def test_that_the_docs_table_lists_every_command_of_the_table():
    """The mission-command reference of the docs is generated from the table (docs/gen/reference.py)."""
    spec_ = importlib.util.spec_from_file_location("mavreact_docs_reference", REPO / "docs" / "gen" / "reference.py")
    reference = importlib.util.module_from_spec(spec_)
    spec_.loader.exec_module(reference)
    text = reference.mission_commands_markdown()
    for command, spec in commands.TABLE.items():
        assert re.search(rf"\| {command} `{spec.name}` \| {spec.kind.value} \| {spec.support.value} \|", text), (
            command, spec.name)


def test_that_a_spline_flies_through_its_points_smoothly_not_along_straight_legs():
    pts = [(20.0, 0.0), (20.0, 20.0), (40.0, 20.0)]
    items = [local(k, mavlink.MAV_CMD_NAV_SPLINE_WAYPOINT, n, e) for k, (n, e) in enumerate(pts)]
    out, events = follow(MissionExecutor(items, HOME), 120.0)
    assert seqs(events, Event.REACHED) == [0, 1, 2]
    t_first = next(t for t, e in events if e.event is Event.REACHED and e.seq == 0)
    t_mid = next(t for t, e in events if e.event is Event.REACHED and e.seq == 1)
    between = [r for t, r in out if t_first < t < t_mid + 2.0]
    speeds = [math.hypot(*r.vel_ned_m_s[:2]) for r in between]
    assert min(speeds) > 1.0  # flown through the middle point, never stopped at it
    assert min(math.dist(r.pos_ned_m[:2], pts[1]) for r in between) < 0.05
    # curved: between the first and second points the path leaves the straight leg (north = 20)
    assert max(abs(r.pos_ned_m[0] - 20.0) for t, r in out if t_first < t < t_mid) > 1.0
    vels = [r.vel_ned_m_s for _, r in out]
    assert max(math.dist(a, b) for a, b in zip(vels, vels[1:])) < 0.2  # continuous velocity (0.02 s steps)


def test_that_loiter_unlimited_holds_until_the_mission_is_moved_on():
    items = [local(0, mavlink.MAV_CMD_NAV_LOITER_UNLIM, 10.0, 0.0), local(1, 16, 20.0, 0.0)]
    ex = MissionExecutor(items, HOME)
    out, events = follow(ex, 300.0)
    assert len(out) > 300.0 / 0.02 - 2 and 0 not in seqs(events, Event.REACHED)
    assert math.dist(out[-1][1].pos_ned_m, (10.0, 0.0, -10.0)) < 1e-6
    ex.set_current(1)
    out, events = follow(ex, 60.0, start=out[-1][1].pos_ned_m)
    assert seqs(events, Event.REACHED) == [1]


def test_that_nav_delay_holds_where_the_vehicle_is_for_its_time():
    items = [do(0, mavlink.MAV_CMD_NAV_DELAY, param1=7.0), local(1, 16, 10.0, 0.0)]
    out, events = follow(MissionExecutor(items, HOME), 60.0)
    t_done = next(t for t, e in events if e.event is Event.REACHED and e.seq == 0)
    assert t_done == pytest.approx(7.0, abs=0.05)
    assert all(r.pos_ned_m == (0.0, 0.0, -10.0) for t, r in out if t < 7.0)


def gated(condition, **kw):
    """Waypoint 20 m north, the condition, two DO items, a waypoint 60 m north, a DO item."""
    handed = []
    items = [local(0, 16, 20.0, 0.0), do(1, condition, **kw), do(2, mavlink.MAV_CMD_DO_SET_SERVO, param1=5.0),
             do(3, mavlink.MAV_CMD_IMAGE_START_CAPTURE), local(4, 16, 60.0, 0.0),
             do(5, mavlink.MAV_CMD_DO_SET_RELAY)]
    out, events = follow(MissionExecutor(items, HOME, command_handler=handed.append), 200.0)
    when = {}
    for t, e in events:
        if e.event is Event.REACHED:
            when.setdefault(e.seq, t)
    where = {seq: next(r.pos_ned_m for tt, r in out if tt >= t) for seq, t in when.items() if t <= out[-1][0]}
    return [it.command for it in handed], when, where


def test_that_condition_distance_holds_the_do_items_until_near_the_next_waypoint():
    order, when, where = gated(mavlink.MAV_CMD_CONDITION_DISTANCE, param1=15.0)
    assert order == [mavlink.MAV_CMD_DO_SET_SERVO, mavlink.MAV_CMD_IMAGE_START_CAPTURE, mavlink.MAV_CMD_DO_SET_RELAY]
    assert when[0] == when[1] < when[2] == when[3] < when[4] == when[5]  # the condition passes at once, flies on
    assert 60.0 - where[2][0] == pytest.approx(15.0, abs=0.2)  # run 15 m before the next waypoint, not at item 0
    # beyond the leg: a gate distance larger than the leg opens at once; one of 0 m when the waypoint is reached
    _, when, _ = gated(mavlink.MAV_CMD_CONDITION_DISTANCE, param1=100.0)
    assert when[2] <= when[1] + 0.03
    _, when, _ = gated(mavlink.MAV_CMD_CONDITION_DISTANCE, param1=0.0)
    assert when[2] == when[4]


def test_that_condition_delay_holds_the_do_items_for_its_time_while_the_vehicle_flies_on():
    order, when, where = gated(mavlink.MAV_CMD_CONDITION_DELAY, param1=4.0)
    assert when[2] - when[1] == pytest.approx(4.0, abs=0.05) and when[3] == when[2]
    assert 20.0 + 1.0 < where[2][0] < 60.0  # on the way to the next waypoint, not held at item 0
    order, when, where = gated(mavlink.MAV_CMD_CONDITION_DELAY, param1=500.0)  # longer than the mission
    assert order[:2] == [mavlink.MAV_CMD_DO_SET_RELAY, mavlink.MAV_CMD_DO_SET_SERVO]  # held to the end, then run
    assert when[2] >= when[5]


def test_that_moving_the_mission_on_drops_the_held_items():
    handed = []
    items = [local(0, 16, 0.0, 0.0), do(1, mavlink.MAV_CMD_CONDITION_DELAY, param1=30.0),
             do(2, mavlink.MAV_CMD_DO_SET_SERVO), local(3, 16, 50.0, 0.0), local(4, 16, 0.0, 0.0)]
    ex = MissionExecutor(items, HOME, command_handler=handed.append)
    out, _ = follow(ex, 5.0)
    ex.set_current(4)
    follow(ex, 60.0, start=out[-1][1].pos_ned_m)
    assert handed == []


def test_that_condition_yaw_turns_absolute_and_relative():
    items = [do(0, mavlink.MAV_CMD_CONDITION_YAW, param1=90.0, param2=45.0),
             do(1, mavlink.MAV_CMD_CONDITION_YAW, param1=30.0, param3=-1.0, param4=1.0)]
    out, events = follow(MissionExecutor(items, HOME), 30.0)
    east = next(r for t, r in out if 1.0 < t < 2.0).heading_ned
    assert east == pytest.approx((0.0, 1.0), abs=1e-9)
    t_turned = next(t for t, e in events if e.event is Event.REACHED and e.seq == 0)
    assert t_turned == pytest.approx(2.0, abs=0.05)  # 90 deg at 45 deg/s
    final = out[-1][1].heading_ned
    assert math.degrees(math.atan2(final[1], final[0])) == pytest.approx(60.0)  # 90 - 30 counter-clockwise


def test_that_jump_tags_repeat_and_set_mission_current_moves_on():
    items = [do(0, mavlink.MAV_CMD_JUMP_TAG, param1=7.0), local(1, 16, 5.0, 0.0), local(2, 16, 0.0, 0.0),
             do(3, mavlink.MAV_CMD_DO_JUMP_TAG, param1=7.0, param2=2.0),
             do(4, mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, param1=6.0), local(5, 16, 50.0, 0.0),
             do(6, mavlink.MAV_CMD_DO_LAND_START), local(7, 16, 0.0, 5.0)]
    _, events = follow(MissionExecutor(items, HOME), 200.0)
    reached = seqs(events, Event.REACHED)
    assert reached.count(1) == 3 and 5 not in reached and reached[-2:] == [6, 7]


def test_that_terrain_frame_altitudes_stand_on_the_terrain_model():
    class Slope:
        def height_amsl_m(self, lat, lon):
            return HOME.alt_m + 100.0 * (lat - HOME.lat_deg)  # ground rises 100 m per degree north
    item = MissionItem(0, FRAME_GLOBAL_TERRAIN_ALT, 16, x=int((HOME.lat_deg + 0.001) * 1e7), y=int(HOME.lon_deg * 1e7),
                       z=20.0)
    flat = MissionExecutor([item], HOME).target(item, (0.0, 0.0, 0.0))
    sloped = MissionExecutor([item], HOME, terrain=Slope()).target(item, (0.0, 0.0, 0.0))
    assert flat[2] == pytest.approx(-20.0) and sloped[2] == pytest.approx(-20.0 - 0.1, abs=1e-6)


def test_that_mission_show_flies_lat_lon_zero_as_here():
    rel = 3
    north = int(round((HOME.lat_deg + 0.0009) * 1e7))  # about 100 m north
    items = [MissionItem(0, rel, 22, x=0, y=0, z=10.0), MissionItem(1, rel, 16, x=north, y=int(HOME.lon_deg * 1e7), z=10.0),
             MissionItem(2, rel, 18, param1=1.0, param3=10.0, x=0, y=0, z=10.0),
             MissionItem(3, rel, 19, param1=5.0, x=0, y=0, z=10.0), MissionItem(4, rel, 16, x=0, y=0, z=10.0)]
    s = summarize(items, HOME)
    assert s.total_distance_m < 10.0 + 100.5 + 2 * math.pi * 10.0 + 25.0  # never to 0 N 0 E (thousands of km)
