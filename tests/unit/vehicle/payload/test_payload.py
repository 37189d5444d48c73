"""The payload's pure parts: the camera's trigger rules (PX4's camera_trigger), the gimbal's
rate limit and aiming, the outputs' repeat cycles, and the camera component's frames."""
from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink

from mavreact.vehicle.link.transport import Link
from mavreact.vehicle.payload.actuators import PARACHUTE_OUTPUT, Actuators
from mavreact.vehicle.payload.camera import Camera
from mavreact.vehicle.payload.gimbal import Gimbal, look_at, wrap_deg
from mavreact.vehicle.payload.messages import camera_heartbeat, camera_information
from sitl.wire import CANOPY_CONTROL_INDEX

DT = 0.004  # 250 Hz control steps


def fly_line(cam: Camera, speed_m_s: float, t_end_s: float, t0_s: float = 0.0):
    """(t, north) of every picture along a straight northward line."""
    shots = []
    t = t0_s
    while t <= t_end_s + 1e-9:
        n = speed_m_s * (t - t0_s)
        for _ in range(cam.step(t, (n, 0.0, -10.0))):
            shots.append((round(t, 6), n))
        t += DT
    return shots


def test_that_distance_triggering_shoots_at_the_start_then_every_trigger_distance():
    cam = Camera()
    cam.set_trigger_distance(10.0)
    shots = fly_line(cam, 5.0, 21.0)  # 105 m
    norths = [n for _, n in shots]
    assert len(shots) == 11 and norths[0] == 0.0
    gaps = [b - a for a, b in zip(norths, norths[1:])]
    assert all(10.0 <= g < 10.0 + 5.0 * DT + 1e-9 for g in gaps)  # the first step at or past 10 m
    assert cam.image_count == 11


def test_that_a_paused_distance_trigger_restarts_its_counter_and_minus_one_stops_it():
    cam = Camera()
    cam.set_trigger_distance(10.0)
    fly_line(cam, 5.0, 1.0)
    cam.set_trigger_distance(0)  # pause
    assert not cam.active and fly_line(cam, 5.0, 5.0, 1.0) == []
    cam.set_trigger_distance(10.0)  # unpause: a picture at once, as PX4's counter re-initialises
    assert len(fly_line(cam, 5.0, 7.0, 6.0)) == 1
    cam.set_trigger_distance(-1)
    assert not cam.active


def test_that_interval_capture_takes_count_pictures_one_interval_apart_then_stops():
    cam = Camera()
    cam.start_interval(1.0, 3, 0.0)
    shots = fly_line(cam, 0.0, 10.0)
    assert [t for t, _ in shots] == pytest.approx([0.0, 1.0, 2.0], abs=DT)
    assert not cam.active


def test_that_triggers_on_one_step_make_one_picture_and_any_picture_restarts_the_distance_count():
    cam = Camera()
    cam.shoot_once()
    cam.shoot_once()
    assert cam.step(0.0, (0, 0, 0)) == 1 and cam.step(DT, (0, 0, 0)) == 0 and cam.image_count == 1
    cam.set_trigger_distance(10.0)
    cam.shoot_once()  # DO_SET_CAM_TRIGG_DIST 10 m with "trigger once now": one picture
    assert len(fly_line(cam, 5.0, 1.0)) == 1
    cam.shoot_once()  # a picture 5 m on (a survey's next transect starts) ...
    shots = fly_line(cam, 5.0, 5.0, 1.0)
    norths = [n for _, n in shots]
    assert norths[0] == pytest.approx(0.0) and norths[1] == pytest.approx(10.0, abs=0.05)  # ... counts from there


def test_that_the_gimbal_turns_at_its_rate_limit_and_settles_on_its_target():
    g = Gimbal(rate_max_deg_s=60.0)
    g.set_angles(-45.0, 90.0)
    g.step(0.0, (0, 0, 0), 0.0)
    g.step(0.5, (0, 0, 0), 0.0)
    assert g.pitch_deg == pytest.approx(-30.0) and g.yaw_deg == pytest.approx(30.0)
    g.step(2.0, (0, 0, 0), 0.0)
    assert (g.pitch_deg, g.yaw_deg) == pytest.approx((-45.0, 90.0))
    g.set_angles(-200.0, None)
    assert g.target_pitch_deg == -90.0  # the mount's range


def test_that_the_gimbal_aims_at_a_region_of_interest_relative_to_the_vehicle_heading():
    bearing, pitch, dist = look_at((0.0, 0.0, -10.0), (0.0, 30.0, 0.0))
    assert math.degrees(bearing) == pytest.approx(90.0)
    assert pitch == pytest.approx(-math.degrees(math.atan2(10.0, 30.0)))
    assert dist == pytest.approx(30.0)
    g = Gimbal()
    g.set_roi((0.0, 30.0, 0.0))
    for k in range(200):
        g.step(k * 0.02, (0.0, 0.0, -10.0), math.radians(60.0))  # the vehicle faces 60 deg
    assert g.pitch_deg == pytest.approx(pitch, abs=1e-6)
    assert g.yaw_deg == pytest.approx(30.0, abs=1e-6)  # 90 - 60, relative to the vehicle
    assert wrap_deg(190.0) == pytest.approx(-170.0)


def test_that_a_repeat_servo_cycles_count_times_and_rests_where_it_was():
    act = Actuators()
    act.set_servo(6, 1200)
    act.repeat_servo(6, 1800, 3, 1.0, 0.0)
    seen = []
    t = 0.0
    while t < 4.0:
        act.step(t)
        seen.append(act.pwm[6])
        t += 0.25
    assert seen[:12] == [1800, 1800, 1200, 1200] * 3
    assert set(seen[12:]) == {1200} and not act.busy


def test_that_the_parachute_reaches_the_simulators_canopy_channel():
    act = Actuators()
    assert act.aux_controls() is None  # at rest: the simulator's four-motor frame
    act.release_parachute()
    aux = act.aux_controls()
    assert PARACHUTE_OUTPUT == CANOPY_CONTROL_INDEX + 1
    assert aux[CANOPY_CONTROL_INDEX - 4] == 1.0  # aux holds controls[4..15]


class Frames(Link):
    def __init__(self):
        super().__init__("frames", 7)
        self.frames = []

    def send(self, frame, msg_name):
        self.frames.append(frame)


def test_that_the_camera_speaks_from_its_own_component_and_the_link_keeps_its_own_otherwise():
    link = Frames()
    link.send_message(camera_heartbeat(), 100)
    link.send_message(camera_information(1.0))
    link.send_message(camera_heartbeat(), 100)
    parser = mavlink.MAVLink(None)
    first, second, third = (parser.parse_char(f) for f in link.frames)
    assert first.get_srcComponent() == 100 and first.type == mavlink.MAV_TYPE_CAMERA
    assert second.get_srcComponent() == 1  # the autopilot's, as before
    assert bytes(second.model_name).rstrip(b"\0") == b"sim-camera-20mp"
    # each component numbers its own frames (receivers count loss per system and component)
    assert (first.get_seq(), second.get_seq(), third.get_seq()) == (0, 0, 1)
