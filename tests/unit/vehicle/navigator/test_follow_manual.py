"""Follow-me (PX4's follow-target geometry and FLW_TGT_* parameters) and the stick modes
(PX4's MANUAL_CONTROL mapping, deadzone and expo, position/altitude/stabilized behaviour, the
manual-control loss failsafe), flown in closed loop on the in-process plant."""
from __future__ import annotations

import itertools
import math
from types import SimpleNamespace

import pytest
from _autopilot_rig import Rig

from mavreact.protocol.modes import FlightMode
from mavreact.vehicle.commander.state_machine import MavResult
from mavreact.vehicle.navigator.follow import TargetTrack, follow_point
from mavreact.vehicle.navigator.manual import (
    Sticks,
    expo_deadzone,
    sticks_from_manual_control,
    thrust_fraction,
)
from mavreact.vehicle.services.params import ParamTable
from sitl.quaternion import to_euler


def _flying_rig(alt_m: float = 5.0) -> Rig:
    rig = Rig()
    rig.run(0.05)
    rig.ap.arm(False, True)
    rig.ap.takeoff(alt_m)
    assert rig.run(20, until=lambda r: r.ap.mode is FlightMode.HOLD)
    return rig


# ------------------------------------------------------------------ follow-me
@pytest.mark.parametrize("angle_deg, want", [(180.0, (-8.0, 0.0)), (0.0, (8.0, 0.0)), (90.0, (0.0, 8.0)),
                                             (-90.0, (0.0, -8.0))])
def test_that_the_follow_point_is_at_the_angle_from_the_targets_course(angle_deg, want):
    params = ParamTable()
    params.set("FLW_TGT_FA", angle_deg)
    n, e, z = follow_point((0.0, 0.0, 0.0), 0.0, params, home_z_m=0.0)  # target heading north
    assert (n, e) == pytest.approx(want, abs=1e-9) and z == -params["FLW_TGT_HT"]


def test_that_the_target_filter_follows_flw_tgt_rs_and_the_course_comes_from_its_moves():
    track = TargetTrack()
    track.update((0.0, 0.0, 0.0), None, 0.25)
    track.update((4.0, 0.0, 0.0), None, 0.25)
    assert track.pos_ned_m[0] == pytest.approx(3.0)  # 0.25 old + 0.75 new
    assert track.course_rad == pytest.approx(0.0)
    track.update((3.0, 4.0, 0.0), (0.0, -2.0, 0.0), 0.0)  # a reported velocity gives the course
    assert track.course_rad == pytest.approx(-math.pi / 2)


def test_that_follow_me_flies_behind_a_target_that_walks_north_and_faces_it():
    rig = _flying_rig()
    rig.params.set("FLW_TGT_DST", 5.0)
    assert rig.ap.set_mode(FlightMode.FOLLOW, 0.0)[0] is MavResult.ACCEPTED
    rig.run(2)
    rig.ap.follow_target = TargetTrack()
    for k in range(8):  # the target walks north at 1 m/s
        rig.ap.follow_target.update((10.0 + k, 4.0, 0.0), None, rig.params["FLW_TGT_RS"])
        rig.run(1)
    rig.run(12)
    target = rig.ap.follow_target.pos_ned_m
    assert rig.pos[0] == pytest.approx(target[0] - 5.0, abs=0.3) and rig.pos[1] == pytest.approx(4.0, abs=0.3)
    assert rig.pos[2] == pytest.approx(-8.0, abs=0.2)  # FLW_TGT_HT above home
    assert abs(to_euler(rig.x[3:7])[2]) < math.radians(5)  # facing the target, north


def test_that_follow_me_is_refused_on_the_ground():
    rig = Rig()
    rig.run(0.05)
    assert rig.ap.set_mode(FlightMode.FOLLOW, 0.0)[0] is MavResult.DENIED


# ------------------------------------------------------------------ sticks
def test_that_manual_control_maps_as_px4_reads_it():
    s = sticks_from_manual_control(SimpleNamespace(x=500, y=-1000, z=500, r=250), 1.0)
    assert (s.pitch, s.roll, s.throttle, s.yaw) == (0.5, -1.0, 0.0, 0.25)
    assert sticks_from_manual_control(SimpleNamespace(x=0, y=0, z=1000, r=0), 1.0).throttle == 1.0
    assert sticks_from_manual_control(SimpleNamespace(x=0, y=0, z=0, r=0), 1.0).throttle == -1.0


def test_that_expo_and_deadzone_are_px4s():
    assert expo_deadzone(0.05, 0.6, 0.1) == 0.0
    assert expo_deadzone(1.0, 0.6, 0.1) == pytest.approx(1.0)
    x = (0.5 - 0.1) / 0.9
    assert expo_deadzone(0.5, 0.6, 0.1) == pytest.approx(0.4 * x + 0.6 * x ** 3)
    assert expo_deadzone(-0.5, 0.6, 0.1) == pytest.approx(-(0.4 * x + 0.6 * x ** 3))


def test_that_the_stabilized_throttle_curve_is_min_hover_full():
    p = ParamTable()
    assert thrust_fraction(Sticks(throttle=-1.0), p) == pytest.approx(p["MPC_MANTHR_MIN"])
    assert thrust_fraction(Sticks(throttle=0.0), p) == pytest.approx(p["MPC_THR_HOVER"])
    assert thrust_fraction(Sticks(throttle=1.0), p) == pytest.approx(1.0)


def test_that_a_stick_mode_needs_fresh_sticks():
    rig = _flying_rig()
    assert rig.ap.set_mode(FlightMode.POSITION, 10.0)[0] is MavResult.DENIED
    rig.ap.sticks = Sticks(wall_s=10.0)
    assert rig.ap.set_mode(FlightMode.POSITION, 10.0 + rig.params["COM_RC_LOSS_T"] + 0.01)[0] is MavResult.DENIED
    assert rig.ap.set_mode(FlightMode.POSITION, 10.2)[0] is MavResult.ACCEPTED


def test_that_position_mode_flies_the_stick_velocity_along_the_nose_and_holds_when_centred():
    rig = _flying_rig()
    rig.ap.sticks = Sticks(wall_s=0.0)
    rig.ap.set_mode(FlightMode.POSITION, 0.0)
    rig.ap.sticks = Sticks(pitch=0.5, roll=0.0, wall_s=0.0)
    rig.run(6)
    x = (0.5 - 0.1) / 0.9
    want = rig.params["MPC_VEL_MANUAL"] * (0.4 * x + 0.6 * x ** 3)
    assert rig.x[7] == pytest.approx(want, abs=0.05) and abs(rig.x[8]) < 0.05  # nose north: north
    rig.ap.sticks = Sticks(wall_s=0.0)
    rig.run(8)
    p1 = rig.pos
    rig.run(3)
    assert math.dist(p1, rig.pos) < 0.05 and math.hypot(rig.x[7], rig.x[8]) < 0.03
    rig.ap.sticks = Sticks(throttle=1.0, wall_s=0.0)
    rig.run(4)
    assert rig.x[9] == pytest.approx(-rig.params["MPC_Z_VEL_MAX_UP"], abs=0.05)


def test_that_the_yaw_stick_turns_at_mpc_man_y_max():
    rig = _flying_rig()
    rig.ap.sticks = Sticks(yaw=1.0, wall_s=0.0)
    rig.ap.set_mode(FlightMode.POSITION, 0.0)
    rig.run(5)  # the yaw law catches up with the turning heading
    yaws = []
    rig.run(1, until=lambda r: yaws.append(to_euler(r.x[3:7])[2]) and False)
    turned = sum((b - a + math.pi) % (2 * math.pi) - math.pi for a, b in itertools.pairwise(yaws))
    assert turned == pytest.approx(math.radians(rig.params["MPC_MAN_Y_MAX"]), rel=0.05)  # over 1 s


def test_that_altitude_mode_tilts_on_the_stick_and_holds_the_altitude():
    rig = _flying_rig()
    rig.ap.sticks = Sticks(roll=0.5, wall_s=0.0)
    rig.ap.set_mode(FlightMode.ALTITUDE, 0.0)
    z0 = rig.pos[2]
    rig.run(3)
    roll = to_euler(rig.x[3:7])[0]
    assert roll == pytest.approx(0.5 * math.radians(rig.params["MPC_MAN_TILT_MAX"]), abs=math.radians(2))
    assert rig.x[8] > 1.0 and abs(rig.pos[2] - z0) < 0.3  # accelerating east, same altitude


def test_that_stabilized_mode_flies_the_stick_attitude_and_throttle():
    rig = _flying_rig()
    rig.ap.sticks = Sticks(pitch=0.4, throttle=0.5, wall_s=0.0)
    rig.ap.set_mode(FlightMode.STABILIZED, 0.0)
    rig.run(2)
    _, pitch, _ = to_euler(rig.x[3:7])
    assert pitch == pytest.approx(-0.4 * math.radians(rig.params["MPC_MAN_TILT_MAX"]), abs=math.radians(2))
    assert rig.x[9] < -0.1  # 3/4 throttle: more than hover thrust, climbing


@pytest.mark.parametrize("action, mode", [(1, FlightMode.HOLD), (2, FlightMode.RETURN), (3, FlightMode.LAND)])
def test_that_losing_the_sticks_in_flight_triggers_nav_rcl_act(action, mode):
    rig = _flying_rig()
    rig.params.set("NAV_RCL_ACT", action)
    rig.ap.sticks = Sticks(wall_s=0.0)
    rig.ap.set_mode(FlightMode.POSITION, 0.0)
    rig.ap.tick_wall(rig.params["COM_RC_LOSS_T"] - 0.01)
    assert rig.ap.mode is FlightMode.POSITION
    rig.ap.tick_wall(rig.params["COM_RC_LOSS_T"] + 0.01)
    assert rig.ap.mode is mode


def test_that_follow_me_keeps_up_with_a_target_faster_than_flw_tgt_max_vel():
    """FLW_TGT_MAX_VEL caps the speed relative to the target, not the speed itself."""
    rig = _flying_rig()
    rig.ap.set_mode(FlightMode.FOLLOW, 0.0)
    track = rig.ap.follow_target = TargetTrack()
    speed = rig.params["FLW_TGT_MAX_VEL"] + 3.0
    for k in range(200):  # 20 s of a target running north, reported at 10 Hz with its velocity
        track.update((-10.0 + 0.1 * k * speed, 0.0, 0.0), (speed, 0.0, 0.0), rig.params["FLW_TGT_RS"])
        rig.run(0.1)
    assert rig.x[7] == pytest.approx(speed, abs=0.2)
    assert rig.pos[0] == pytest.approx(track.pos_ned_m[0] - rig.params["FLW_TGT_DST"], abs=1.5)
