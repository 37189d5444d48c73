"""The mode state machine flown in closed loop on the in-process plant (sitl's motors model,
250 Hz control, 1 kHz physics), the way the controller process flies it through MAVLink."""
from __future__ import annotations

import math

import pytest
from _autopilot_rig import Rig

from mavreact.protocol.modes import FlightMode
from mavreact.vehicle.commander.state_machine import LandedState, MavResult


def test_that_arming_needs_a_fresh_state_unless_forced():
    rig = Rig()
    assert rig.ap.arm(False, sim_alive=False)[0] is MavResult.DENIED
    rig.run(0.1)
    assert rig.ap.arm(False, sim_alive=False)[0] is MavResult.DENIED
    assert rig.ap.arm(True, sim_alive=False)[0] is MavResult.ACCEPTED and rig.ap.armed


def test_that_motors_stay_at_zero_until_armed_and_in_hold_on_the_ground():
    rig = Rig()
    rig.run(1.0)
    assert rig.pos[2] == 0.0 and max(rig.x[13:17]) == 0.0
    rig.ap.arm(False, sim_alive=True)
    rig.run(1.0)
    assert max(rig.x[13:17]) == 0.0  # armed, hold, on the ground: idle


def test_that_an_armed_vehicle_that_never_takes_off_disarms_itself():
    rig = Rig()
    rig.run(0.1)
    rig.ap.arm(False, sim_alive=True)
    assert rig.run(rig.params["COM_DISARM_PRFLT"] + 0.5, until=lambda r: not r.ap.armed)
    assert rig.k * 4e-3 == pytest.approx(rig.params["COM_DISARM_PRFLT"] + 0.1, abs=0.05)


def test_that_takeoff_climbs_to_the_altitude_then_holds_and_land_touches_down_and_disarms():
    rig = Rig()
    rig.run(0.1)
    assert rig.ap.takeoff(10.0)[0] is MavResult.ACCEPTED and rig.ap.mode is FlightMode.TAKEOFF
    assert rig.ap.arm(False, sim_alive=True)[0] is MavResult.ACCEPTED
    assert rig.ap.landed is LandedState.TAKEOFF
    assert rig.run(30, until=lambda r: r.ap.mode is FlightMode.HOLD)
    # MinJerk at MPC_TKO_SPEED: peak speed 1.875 D / T
    assert rig.k * 4e-3 > 10.0 * 1.875 / rig.params["MPC_TKO_SPEED"]
    assert rig.ap.landed is LandedState.IN_AIR and abs(rig.pos[2] + 10.0) < 0.3
    rig.run(5)
    assert abs(rig.pos[2] + 10.0) < 0.02 and math.hypot(rig.pos[0], rig.pos[1]) < 0.02
    assert rig.ap.disarm(False)[0] is MavResult.DENIED  # not in the air
    rig.ap.land()
    assert rig.run(40, until=lambda r: r.ap.landed is LandedState.ON_GROUND)
    t_touch = rig.k
    assert rig.pos[2] > -0.01 and "landed" in rig.texts
    assert rig.run(5, until=lambda r: not r.ap.armed)
    assert (rig.k - t_touch) * 4e-3 == pytest.approx(rig.params["COM_DISARM_LAND"], abs=0.05)


def test_that_return_climbs_to_the_return_altitude_flies_home_and_lands():
    rig = Rig()
    rig.params.set("RTL_RETURN_ALT", 15.0)
    rig.run(0.1)
    rig.ap.arm(False, True)
    rig.ap.takeoff(5.0)
    rig.run(20, until=lambda r: r.ap.mode is FlightMode.HOLD)
    assert rig.ap.reposition((8.0, 0.0, -5.0), None, None)[0] is MavResult.ACCEPTED
    rig.run(15)
    assert abs(rig.pos[0] - 8.0) < 0.05
    rig.ap.return_to_launch()
    top = [0.0]

    def done(r):
        top[0] = min(top[0], r.pos[2])
        return not r.ap.armed
    assert rig.run(80, until=done)
    assert top[0] == pytest.approx(-15.0, abs=0.3)
    assert math.hypot(rig.pos[0], rig.pos[1]) < 0.1 and rig.pos[2] > -0.01


def test_that_offboard_needs_a_recent_set_point_and_falls_back_to_hold_when_it_stops():
    rig = Rig()
    rig.run(0.1)
    assert rig.ap.set_mode(FlightMode.OFFBOARD, wall_s=100.0)[0] is MavResult.DENIED
    rig.ap.offboard_setpoint((0.0, 0.0, -3.0), None, None, None, 100.0)
    # PX4's rule: one set-point younger than COM_OF_LOSS_T is enough (MAVSDK sends one, then switches)
    assert rig.ap.set_mode(FlightMode.OFFBOARD, wall_s=100.0 + rig.params["COM_OF_LOSS_T"] + 0.01)[0] \
        is MavResult.DENIED
    rig.ap.offboard_setpoint((0.0, 0.0, -3.0), None, None, None, 100.2)
    assert rig.ap.set_mode(FlightMode.OFFBOARD, wall_s=100.2)[0] is MavResult.ACCEPTED
    rig.ap.arm(False, True)
    rig.run(12)  # the 3 m climb within MPC_Z_VEL_MAX_UP, then the P law's tail
    assert abs(rig.pos[2] + 3.0) < 0.05
    rig.ap.tick_wall(100.2 + rig.params["COM_OF_LOSS_T"] - 0.01)
    assert rig.ap.mode is FlightMode.OFFBOARD
    rig.ap.tick_wall(100.2 + rig.params["COM_OF_LOSS_T"] + 0.01)
    assert rig.ap.mode is FlightMode.HOLD and rig.ap.armed


def test_that_offboard_velocity_set_points_are_tracked():
    rig = Rig()
    rig.run(0.1)
    for w in (0.0, 0.1, 0.2):
        rig.ap.offboard_setpoint(None, (0.0, 0.0, -1.0), None, None, w)
    rig.ap.set_mode(FlightMode.OFFBOARD, 0.3)
    rig.ap.arm(False, True)
    rig.run(6)
    assert rig.x[9] == pytest.approx(-1.0, abs=0.05)


def test_that_a_controller_started_under_a_flying_vehicle_takes_it_over_and_holds():
    x0 = (1.0, 2.0, -6.0, 1.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0) + (math.sqrt(4.34 * 9.81 / (4 * 3.3e-5)),) * 4
    rig = Rig(x0)
    rig.run(6)
    assert rig.ap.armed and rig.ap.mode is FlightMode.HOLD
    assert rig.pos[2] == pytest.approx(-6.0, abs=0.1)
    assert any("took over" in t for t in rig.texts)


def test_that_reposition_is_refused_on_the_ground():
    rig = Rig()
    rig.run(0.1)
    assert rig.ap.reposition((1.0, 0.0, -2.0), None, None)[0] is MavResult.DENIED


def test_that_a_landing_commanded_during_the_takeoff_still_touches_down_and_disarms():
    rig = Rig()
    rig.run(0.1)
    rig.ap.arm(False, True)
    rig.ap.takeoff(10.0)
    rig.run(4)
    assert rig.ap.mode is FlightMode.TAKEOFF and rig.pos[2] < -1.0
    rig.ap.land()
    assert rig.ap.landed is not LandedState.TAKEOFF
    assert rig.run(40, until=lambda r: not r.ap.armed)
    assert rig.pos[2] > -0.01
