"""Sample mission files round-trip through the real controller; a mission file uploaded over the GCS link
to the real controller + sitl (at --speed max), downloaded back unchanged, then flown: every item reached in order (MISSION_ITEM_REACHED),
waypoints within their acceptance radius by position telemetry, MISSION_CURRENT complete."""
from __future__ import annotations

import math
import time

import pytest
from conftest import REPO, free_udp_port
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from mavreact.mission import geo
from mavreact.mission.files import load_mission
from mavreact.mission.items import NAV_WAYPOINT
from mavreact.mission.wire import item_to_message
from sitl.geodesy import Home

HOME = Home(47.397742, 8.545594, 488.0)
pytestmark = [pytest.mark.integration, pytest.mark.slow]


def start_vehicle(processes, instance):
    processes.mavreact("sitl", "--instance", str(instance), "--speed", "max")
    processes.mavreact("controller", "--instance", str(instance), "--api", "none",
                       "--gcs", f"127.0.0.1:{18570 + instance},127.0.0.1:{free_udp_port()}")
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{18570 + instance}", source_system=255,
                                      source_component=190, dialect="common")
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
        if hb is not None and hb.get_srcComponent() == 1 and hb.type == mavlink.MAV_TYPE_QUADROTOR:
            return conn, hb.get_srcSystem()
    raise AssertionError("no heartbeat from the vehicle")


def upload(conn, sysid, items):
    conn.mav.mission_count_send(sysid, 1, len(items), 0)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        m = conn.recv_match(type=["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], blocking=True, timeout=2)
        if m is None:
            continue
        if m.get_type() == "MISSION_ACK":
            return m.type
        conn.mav.send(item_to_message(items[m.seq], sysid, 1))
    raise AssertionError("upload did not finish")


def download(conn, sysid):
    conn.mav.mission_request_list_send(sysid, 1, 0)
    count = conn.recv_match(type="MISSION_COUNT", blocking=True, timeout=5).count
    got = []
    for seq in range(count):
        conn.mav.mission_request_int_send(sysid, 1, seq, 0)
        got.append(conn.recv_match(type="MISSION_ITEM_INT", blocking=True, timeout=5))
    conn.mav.mission_ack_send(sysid, 1, 0, 0)
    return got


def set_param(conn, sysid, name, value):
    conn.mav.param_set_send(sysid, 1, name.encode(), value, mavlink.MAV_PARAM_TYPE_REAL32)
    echo = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=5, condition=f"PARAM_VALUE.param_id=='{name}'")
    assert echo is not None and echo.param_value == pytest.approx(value)


def command(conn, sysid, cmd, *params):
    p = list(params) + [0.0] * (7 - len(params))
    conn.mav.command_long_send(sysid, 1, cmd, 0, *p)
    ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=5, condition=f"COMMAND_ACK.command=={cmd}")
    assert ack is not None and ack.result == 0, f"command {cmd}: {ack}"


def segment_distance(p, a, b) -> float:
    """Distance from point ``p`` to the segment from ``a`` to ``b`` (3-D)."""
    ab = [y - x for x, y in zip(a, b)]
    n2 = sum(c * c for c in ab)
    u = 0.0 if n2 == 0 else max(0.0, min(1.0, sum((q - x) * c for q, x, c in zip(p, a, ab)) / n2))
    return math.dist(p, [x + u * c for x, c in zip(a, ab)])


def same_items(back, items):
    assert [(m.seq, m.frame, m.command, m.current, m.autocontinue, m.x, m.y) for m in back] == [
        (it.seq, it.frame, it.command, it.current, it.autocontinue, *it.to_wire()) for it in items]
    for m, it in zip(back, items):
        for a, b in zip((m.param1, m.param2, m.param3, m.param4, m.z), (it.param1, it.param2, it.param3, it.param4, it.z)):
            assert (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, rel=1e-6, abs=1e-6)


def test_that_every_sample_file_comes_back_as_uploaded(processes, instance):
    conn, sysid = start_vehicle(processes, instance)
    for path in sorted(p for p in (REPO / "mission_files").iterdir() if p.is_file()):  # campaigns/ holds specs
        items = load_mission(path)
        assert upload(conn, sysid, items) == mavlink.MAV_MISSION_ACCEPTED, path.name
        same_items(download(conn, sysid), items)


@pytest.mark.parametrize("name", ["square"])
def test_that_a_mission_file_flies_every_waypoint_in_order(processes, instance, name):
    conn, sysid = start_vehicle(processes, instance)
    items = load_mission(REPO / "mission_files" / f"{name}.waypoints")
    assert upload(conn, sysid, items) == mavlink.MAV_MISSION_ACCEPTED

    # quicker climbs and descents than PX4's defaults keep the test short (the mission reads them)
    for name, value in (("MPC_TKO_SPEED", 3.0), ("MPC_LAND_SPEED", 1.5), ("RTL_RETURN_ALT", 12.0)):
        set_param(conn, sysid, name, value)
    command(conn, sysid, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    command(conn, sysid, mavlink.MAV_CMD_DO_SET_MODE, 1, 4, 4)  # PX4 AUTO.MISSION
    reached, positions, current, armed, modes = [], [], None, True, []
    # a last NAV_RETURN_TO_LAUNCH hands over to Return mode and, as on PX4, is never reported reached
    returns = items[-1].command == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH
    final = len(items) - 2 if returns else len(items) - 1  # the last item reported reached
    deadline, next_hb = time.monotonic() + 180, 0.0
    while time.monotonic() < deadline:
        if time.monotonic() >= next_hb:  # a GCS heartbeat each second keeps us among the vehicle's peers
            next_hb = time.monotonic() + 1.0
            conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        m = conn.recv_match(type=["MISSION_ITEM_REACHED", "LOCAL_POSITION_NED", "MISSION_CURRENT", "HEARTBEAT"],
                            blocking=True, timeout=1)
        if m is None:
            continue
        kind = m.get_type()
        if kind == "HEARTBEAT":
            if m.get_srcSystem() == sysid and m.get_srcComponent() == 1:
                modes.append(((m.custom_mode >> 16) & 0xFF, (m.custom_mode >> 24) & 0xFF))
            if m.get_srcSystem() == sysid and reached and reached[-1][0] == final:
                armed = bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
                if current is not None and not armed:
                    break
        elif kind == "LOCAL_POSITION_NED":
            positions.append((m.x, m.y, m.z))
        elif kind == "MISSION_ITEM_REACHED":
            if not reached or reached[-1][0] != m.seq:
                reached.append((m.seq, len(positions)))  # between samples len - 1 and len
        elif ((m.seq == len(items) - 1 if returns else m.mission_state == mavlink.MISSION_STATE_COMPLETE)
              and reached and reached[-1][0] == final):
            current = m
    assert current is not None, f"mission did not complete; reached {reached}"
    assert [seq for seq, _ in reached] == list(range(final + 1))
    for seq, k in reached:
        it = items[seq]
        if it.command == NAV_WAYPOINT:
            radius = it.param2 if it.param2 > 0 else 2.0
            target = geo.item_ned(it, HOME)
            # telemetry comes at 30 Hz of wall time, a sample every second or two of flight at
            # --speed max: the item was reached somewhere on the path between the samples
            # around the event, so that path must come within the acceptance radius
            a, b = positions[max(0, k - 1)], positions[min(k, len(positions) - 1)]
            gap = segment_distance(target, a, b)
            assert gap <= radius + 0.05, f"item {seq} reached between {a} and {b}, target {target}"
    assert current.total == len(items)
    assert not armed, "the mission ended with a landing (RTL): the vehicle disarms"
    # the return item hands over to Return mode (PX4's AUTO.RTL: main 4, sub 5), as PX4's navigator does
    assert (4, 4) in modes and (4, 5) in modes[modes.index((4, 4)):], modes
