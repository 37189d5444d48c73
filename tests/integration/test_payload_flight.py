"""The payload on real processes (sitl + controller at --speed max, pymavlink as the ground
station): the camera takes pictures by distance along a survey path (one per trigger distance,
geotags equal to the simulator's truth) and by interval; the heading turns to a region of
interest and the gimbal pitches at it; gimbal angles are streamed, rate-limited; the parachute
descends at the canopy's terminal speed; gripper, servo and relay commands show on the outputs
and in the event log."""
from __future__ import annotations

import csv
import math
import time

import pytest
from pymavlink.dialects.v20 import common as mavlink
from vehicle_helpers import Client, start_pair

from mavreact.mission.items import (
    FRAME_LOCAL_NED,
    NAV_LAND,
    NAV_TAKEOFF,
    NAV_WAYPOINT,
    MissionItem,
)
from mavreact.mission.wire import item_to_message
from sitl.geodesy import DEFAULT_HOME, Home, ned_to_geodetic

pytestmark = [pytest.mark.integration]
HOME = Home(*DEFAULT_HOME)
CAMERA = 100


def _client(processes, instance, tmp_path, extra=(), sitl_extra=()):
    start_pair(processes, instance, sitl_args=("--truth-csv", str(tmp_path / "truth.csv"), *sitl_extra),
               controller_args=("--captures-csv", str(tmp_path / "captures.csv"),
                                "--events-csv", str(tmp_path / "events.csv"), *extra))
    c = Client(instance)
    c.conn.mav = mavlink.MAVLink(c.conn, srcSystem=245, srcComponent=190)  # MAVLink 2 (camera messages)
    c.connect()
    return c


def _take_off(c, alt_m=10.0):
    assert c.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, alt_m) == 0
    assert c.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    c.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1 and c.mode() == "LOITER"
           and m.custom_mode != 0 and _landed_state(c) == 2, 240, "takeoff done (hold, in air)")


def _landed_state(c):
    m = c.last.get("EXTENDED_SYS_STATE")
    return m.landed_state if m is not None else None


def _upload(c, items):
    c.drain()
    c.mav.mission_count_send(c.sysid, 1, len(items), 0)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        m = c.pump()
        if m is None:
            continue
        if m.get_type() == "MISSION_ACK":
            assert m.type == 0, m
            return
        if m.get_type() in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            c.mav.send(item_to_message(items[m.seq], c.sysid, 1))
    raise AssertionError("mission upload did not finish")


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _truth_at(truth, t):
    """The truth row nearest ``t`` (truth is at 100 Hz; captures fall on 250 Hz steps)."""
    return min(truth, key=lambda r: abs(float(r["t"]) - t))


def _expected_by_distance(truth, t0, t1, d_m):
    """An independent reading of PX4's rule on the simulator's own path: a picture at the start,
    then one each time the vehicle is ``d_m`` from the last picture."""
    last, n = None, 0
    for r in truth:
        t = float(r["t"])
        if not t0 <= t <= t1:
            continue
        p = (float(r["px"]), float(r["py"]))
        if last is None or math.dist(p, last) >= d_m:
            last, n = p, n + 1
    return n


def test_that_the_camera_takes_one_picture_per_trigger_distance_along_a_survey(processes, instance, tmp_path):
    c = _client(processes, instance, tmp_path)
    legs = [(0, 0), (40, 0), (40, 8), (0, 8), (0, 16), (40, 16)]  # a lawnmower, north legs 8 m apart
    items = [MissionItem(0, FRAME_LOCAL_NED, NAV_TAKEOFF, z=-12.0)]
    items += [MissionItem(k + 1, FRAME_LOCAL_NED, NAV_WAYPOINT, x=float(n), y=float(e), z=-12.0)
              for k, (n, e) in enumerate(legs)]
    items.append(MissionItem(len(items), FRAME_LOCAL_NED, NAV_LAND, x=40.0, y=16.0))
    _upload(c, items)
    assert c.set_mode("MISSION") == 0
    assert c.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    c.wait_type("MISSION_ITEM_REACHED", 240, lambda m: m.seq == 1)  # over the first corner
    d_m = 5.0
    assert c.command(mavlink.MAV_CMD_DO_SET_CAM_TRIGG_DIST, d_m) == 0
    c.wait_type("MISSION_ITEM_REACHED", 300, lambda m: m.seq == len(legs))
    assert c.command(mavlink.MAV_CMD_DO_SET_CAM_TRIGG_DIST, -1) == 0
    time.sleep(0.5)
    c.drain()
    processes.stop_all()  # the logs are complete (renamed from .part) once the processes end

    rows, truth = _rows(tmp_path / "captures.csv"), _rows(tmp_path / "truth.csv")
    assert [int(r["index"]) for r in rows] == list(range(len(rows)))
    steps = [math.dist((float(a["north"]), float(a["east"])), (float(b["north"]), float(b["east"])))
             for a, b in zip(rows, rows[1:])]
    assert steps and all(d_m <= s <= d_m + 1.0 for s in steps), steps
    t0, t1 = float(rows[0]["t"]), float(rows[-1]["t"])
    assert abs(len(rows) - _expected_by_distance(truth, t0, t1 + 0.01, d_m)) <= 1
    assert len(rows) >= 2 * 40 / d_m  # the survey's legs were covered
    for r in rows:  # the geotag is where the simulator had the vehicle at that instant
        tr = _truth_at(truth, float(r["t"]))
        assert abs(float(tr["t"]) - float(r["t"])) <= 0.006
        lat, lon, alt = ned_to_geodetic(float(tr["px"]), float(tr["py"]), float(tr["pz"]), HOME)
        assert float(r["lat"]) == pytest.approx(lat, abs=2e-6)  # 0.2 m (5 ms at 5 m/s)
        assert float(r["lon"]) == pytest.approx(lon, abs=3e-6)
        assert float(r["alt"]) == pytest.approx(alt, abs=0.2)
        assert float(r["rel_alt"]) == pytest.approx(12.0, abs=0.5)
        assert math.hypot(*(float(r[k]) for k in ("qw", "qx", "qy", "qz"))) == pytest.approx(1.0, abs=1e-6)
    got = {m.image_index: m for m in c.log if m.get_type() == "CAMERA_IMAGE_CAPTURED"}
    assert got, "no CAMERA_IMAGE_CAPTURED reached the ground"
    for k, m in got.items():
        assert m.get_srcComponent() == CAMERA and m.capture_result == 1
        assert m.lat == round(float(rows[k]["lat"]) * 1e7)
    triggers = [m for m in c.log if m.get_type() == "CAMERA_TRIGGER"]
    assert triggers and all(m.get_srcComponent() == 1 for m in triggers)


def test_that_interval_capture_counts_and_spaces_its_pictures_and_outputs_show_servo_gripper_relay(
        processes, instance, tmp_path):
    c = _client(processes, instance, tmp_path)
    c.wait_type("HEARTBEAT", 10, lambda m: m.type == mavlink.MAV_TYPE_CAMERA, component=CAMERA)
    c.mav.command_long_send(c.sysid, CAMERA, mavlink.MAV_CMD_IMAGE_START_CAPTURE, 0, 0, 0.5, 6, 0, 0, 0, 0)
    ack = c.wait_type("COMMAND_ACK", 5, lambda m: m.command == mavlink.MAV_CMD_IMAGE_START_CAPTURE)
    assert ack.result == 0 and ack.get_srcComponent() == CAMERA
    c.wait_type("CAMERA_IMAGE_CAPTURED", 120, lambda m: m.image_index == 5)
    status = c.wait_type("CAMERA_CAPTURE_STATUS", 5)
    assert status.image_count == 6 and status.image_status == 0  # done: six, then it stopped
    # a camera command to the autopilot of a camera-less command is refused by the camera component
    c.mav.command_long_send(c.sysid, CAMERA, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    assert c.wait_type("COMMAND_ACK", 5, lambda m: m.command == 400 and m.get_srcComponent() == CAMERA).result == 3

    assert c.command(mavlink.MAV_CMD_DO_GRIPPER, 1, mavlink.GRIPPER_ACTION_RELEASE) == 0
    assert c.command(mavlink.MAV_CMD_DO_SET_SERVO, 6, 1700) == 0
    assert c.command(mavlink.MAV_CMD_DO_SET_RELAY, 0, 1) == 0
    assert c.command(mavlink.MAV_CMD_DO_SET_SERVO, 2, 1700) == mavlink.MAV_RESULT_DENIED  # a motor
    assert c.command(mavlink.MAV_CMD_DO_SET_SERVO, 11, 2000) == mavlink.MAV_RESULT_DENIED  # the parachute
    c.wait_type("SERVO_OUTPUT_RAW", 5, lambda m: m.servo6_raw == 1700 and m.servo9_raw == 1900
                and m.servo13_raw == 2000)
    texts = [m.text for m in c.log if m.get_type() == "STATUSTEXT"]
    assert "gripper: release" in texts and "servo 6: 1700 us" in texts
    time.sleep(0.3)
    processes.stop_all()
    rows = _rows(tmp_path / "captures.csv")
    times = [float(r["t"]) for r in rows]
    assert len(rows) == 6
    assert all(abs(b - a - 0.5) <= 0.0045 for a, b in zip(times, times[1:])), times  # sim time, 250 Hz steps
    events = _rows(tmp_path / "events.csv")
    kinds = [e["kind"] for e in events]
    assert kinds.count("gripper") == 1 and kinds.count("servo") == 1 and kinds.count("relay") == 1
    assert all(math.isfinite(float(e["lat"])) for e in events)


def _yaw_deg(c):
    return math.degrees(c.last["ATTITUDE"].yaw)


def test_that_the_heading_and_the_gimbal_turn_to_a_region_of_interest_and_the_gripper_drops_its_load(
        processes, instance, tmp_path):
    payload_kg = 1.0
    # 10x real time (not max): the gimbal's 0.75 s move must span many samples of its stream
    c = _client(processes, instance, tmp_path, sitl_extra=("--payload-kg", str(payload_kg), "--speed", "10"))
    c.set_param("RCT_MASS", 4.34 + payload_kg)  # the law is told what it lifts, as a user would
    _take_off(c, 10.0)
    # the gimbal protocol v2: the manager answers, and angles follow at a limited rate
    c.mav.command_long_send(c.sysid, 1, mavlink.MAV_CMD_REQUEST_MESSAGE, 0,
                            mavlink.MAVLINK_MSG_ID_GIMBAL_MANAGER_INFORMATION, 0, 0, 0, 0, 0, 0)
    info = c.wait_type("GIMBAL_MANAGER_INFORMATION", 5)
    assert info.gimbal_device_id == 1 and info.get_srcComponent() == 1
    assert c.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                     mavlink.MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS, 5000) == 0  # 200 Hz of wall time
    t_command = c.last["ATTITUDE"].time_boot_ms / 1000.0  # at or before the command, sim time
    assert c.command(mavlink.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, -45, 0, math.nan, math.nan, 0, 0, 1) == 0
    samples = []
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        m = c.pump()
        if m is not None and m.get_type() == "GIMBAL_DEVICE_ATTITUDE_STATUS":
            pitch = math.degrees(math.asin(max(-1.0, min(1.0, 2 * (m.q[0] * m.q[2] - m.q[3] * m.q[1])))))
            samples.append((m.time_boot_ms / 1000.0, pitch))
            if abs(pitch + 45) < 0.05:
                break
    assert samples and samples[-1][1] == pytest.approx(-45, abs=0.05)
    # the mount's rate limit, 60 deg/s: over any stretch of the move it turns no faster (the mount
    # steps at 50 Hz of sim time, a sample's angle is up to one such step old: 30 ms of slack)
    moving = [(t, p) for t, p in samples if -44.9 < p < -0.1]
    assert len(moving) >= 3
    for i, (t0, p0) in enumerate(samples):
        for t1, p1 in samples[i + 1:]:
            assert abs(p1 - p0) <= 60.0 * (t1 - t0 + 0.03) + 0.05, (t0, p0, t1, p1)
    assert samples[-1][0] - t_command >= 45.0 / 60.0 - 0.05  # the whole move took at least 0.75 s
    # a region of interest 30 m east, 10 m below: heading east, gimbal pitched at it
    roi = ned_to_geodetic(0.0, 30.0, 0.0, HOME)
    assert c.command_int(mavlink.MAV_CMD_DO_SET_ROI_LOCATION, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0, 0, 0, 0,
                         round(roi[0] * 1e7), round(roi[1] * 1e7), 0.0) == 0
    c.wait(lambda m: m.get_type() == "ATTITUDE" and abs(_yaw_deg(c) - 90) < 3, 180, "heading east at the ROI")
    pos = c.wait_type("LOCAL_POSITION_NED", 5)
    want = -math.degrees(math.atan2(-pos.z, math.hypot(30.0 - pos.y, pos.x)))
    m = c.wait_type("GIMBAL_DEVICE_ATTITUDE_STATUS", 120, lambda m: abs(
        math.degrees(math.asin(2 * (m.q[0] * m.q[2] - m.q[3] * m.q[1]))) - want) < 1.0)
    assert abs(math.degrees(m.delta_yaw)) < 3  # the vehicle faces it: the mount looks straight ahead
    assert c.command(mavlink.MAV_CMD_DO_SET_ROI_NONE) == 0
    # the gripper opens: the simulator's load falls away, and the hover thrust drops by its weight
    t_release = c.wait_type("ATTITUDE", 5).time_boot_ms / 1000.0
    assert c.command(mavlink.MAV_CMD_DO_GRIPPER, 1, mavlink.GRIPPER_ACTION_RELEASE) == 0
    c.wait(lambda m: m.get_type() == "ATTITUDE" and m.time_boot_ms / 1000.0 > t_release + 8.0, 120, "8 s after")
    processes.stop_all()
    truth = _rows(tmp_path / "truth.csv")

    def mean_thrust(t0, t1):
        vals = [float(r["thrust"]) for r in truth if t0 <= float(r["t"]) <= t1]
        return sum(vals) / len(vals)
    g, mass = 9.81, 4.34
    assert mean_thrust(t_release - 2.0, t_release - 0.5) == pytest.approx((mass + payload_kg) * g, rel=0.03)
    assert mean_thrust(t_release + 5.0, t_release + 7.5) == pytest.approx(mass * g, rel=0.03)


def test_that_the_parachute_disarms_and_descends_at_the_canopys_terminal_speed(processes, instance, tmp_path):
    c = _client(processes, instance, tmp_path)
    _take_off(c, 25.0)
    assert c.command(mavlink.MAV_CMD_DO_PARACHUTE, mavlink.PARACHUTE_RELEASE) == 0
    c.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1 and not c.armed(), 60, "disarmed")
    c.wait(lambda m: m.get_type() == "EXTENDED_SYS_STATE" and m.landed_state == 1, 240, "landed under the canopy")
    time.sleep(0.3)
    processes.stop_all()
    truth = _rows(tmp_path / "truth.csv")
    # the canopy (independently): terminal speed sqrt(2 m g / (rho Cd A)) of the 4.34 kg airframe
    v_terminal = math.sqrt(2 * 4.34 * 9.81 / (1.225 * 1.5 * 2.3))
    falling = [float(r["vz"]) for r in truth if -float(r["pz"]) > 5.0 and float(r["vz"]) > 1.0]
    assert falling and max(falling) == pytest.approx(v_terminal, rel=0.03)
    assert -float(truth[-1]["pz"]) < 0.01
    events = _rows(tmp_path / "events.csv")
    released = [e for e in events if e["detail"] == "parachute released"]
    assert len(released) == 1 and float(released[0]["down"]) < -20
