"""Motor failures and crashes in the simulator (sitl/motor_faults.py, Exchange.command), and the
sim link's COMMAND_LONG / COMMAND_ACK / STATUSTEXT frames against pymavlink."""
from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink

from sitl.exchange import Exchange, SitlConfig
from sitl.motor_faults import (
    FAILURE_TYPE_OFF,
    FAILURE_TYPE_OK,
    FAILURE_TYPE_STUCK,
    FAILURE_TYPE_WRONG,
    FAILURE_UNIT_SYSTEM_MOTOR,
    MAV_CMD_INJECT_FAILURE,
    MAV_RESULT_ACCEPTED,
    MAV_RESULT_DENIED,
    MAV_RESULT_UNSUPPORTED,
    MotorFaults,
)
from sitl.wire import (
    CommandLong,
    Controls,
    ControlsReader,
    Encoder,
    StateReader,
    encode_command_ack,
    encode_command_long,
    encode_statustext,
)


def _parse(frames: bytes) -> list:
    m = mavlink.MAVLink(None)
    m.robust_parsing = True
    return m.parse_buffer(frames) or []


def test_that_the_sim_link_command_frames_are_pymavlinks():
    enc = Encoder(1, 1)
    [cmd] = _parse(encode_command_long(enc, MAV_CMD_INJECT_FAILURE, (101, 4, 2, 70)))
    assert cmd.get_type() == "COMMAND_LONG" and cmd.command == 420
    assert (cmd.param1, cmd.param2, cmd.param3, cmd.param4) == (101, 4, 2, 70)
    [ack] = _parse(encode_command_ack(enc, 420, MAV_RESULT_DENIED))
    assert (ack.command, ack.result) == (420, MAV_RESULT_DENIED)
    [txt] = _parse(encode_statustext(enc, 2, "crash: hit ground 9.1 m/s, tilt 80 deg"))
    assert (txt.severity, txt.text) == (2, "crash: hit ground 9.1 m/s, tilt 80 deg")
    # and the readers of each end decode them
    [c] = ControlsReader().feed(encode_command_long(enc, 420, (101, 1, 3)))
    assert isinstance(c, CommandLong) and c.params[:3] == (101.0, 1.0, 3.0)
    out = StateReader().feed(encode_command_ack(enc, 420, 0) + encode_statustext(enc, 4, "failure: motor 3 off"))
    assert [m.get_type() for m in out] == ["COMMAND_ACK", "STATUSTEXT"] and out[1].text == "failure: motor 3 off"


def test_that_each_failure_type_changes_only_its_motor():
    f = MotorFaults()
    speeds = (400.0, 500.0, 600.0, 700.0)
    u = (0.5, 0.5, 0.5, 0.5)
    assert f.inject((FAILURE_UNIT_SYSTEM_MOTOR, FAILURE_TYPE_OFF, 1, 0), speeds, 800.0)[0] == MAV_RESULT_ACCEPTED
    assert f.apply(u) == (0.0, 0.5, 0.5, 0.5)
    f.inject((FAILURE_UNIT_SYSTEM_MOTOR, FAILURE_TYPE_STUCK, 3, 0), speeds, 800.0)
    assert f.apply((0.9,) * 4) == (0.0, 0.9, 0.75, 0.9)  # motor 3 held at 600 / 800
    f.inject((FAILURE_UNIT_SYSTEM_MOTOR, FAILURE_TYPE_WRONG, 4, 49), speeds, 800.0)
    assert f.apply(u)[3] == pytest.approx(0.5 * 0.7)  # 49 % of the thrust: 70 % of the speed
    f.inject((FAILURE_UNIT_SYSTEM_MOTOR, FAILURE_TYPE_OK, 0, 0), speeds, 800.0)
    assert not f.any and f.apply(u) == u


@pytest.mark.parametrize("params, result", [
    ((FAILURE_UNIT_SYSTEM_MOTOR, FAILURE_TYPE_OFF, 5, 0), MAV_RESULT_DENIED),  # no motor 5
    ((FAILURE_UNIT_SYSTEM_MOTOR, FAILURE_TYPE_WRONG, 1, 0), MAV_RESULT_DENIED),  # no percentage
    ((FAILURE_UNIT_SYSTEM_MOTOR, FAILURE_TYPE_WRONG, 1, 100), MAV_RESULT_DENIED),
    ((FAILURE_UNIT_SYSTEM_MOTOR, 7, 1, 0), MAV_RESULT_UNSUPPORTED),  # intermittent
    ((0, FAILURE_TYPE_OFF, 0, 0), MAV_RESULT_UNSUPPORTED),  # a gyro: the controller's, not the plant's
    ((FAILURE_UNIT_SYSTEM_MOTOR, math.nan, 1, 0), MAV_RESULT_DENIED),
])
def test_that_a_bad_failure_is_refused_and_changes_nothing(params, result):
    f = MotorFaults()
    assert f.inject(params, (0.0,) * 4, 800.0)[0] == result
    assert not f.any


def _hover_command(ex: Exchange) -> float:
    a = ex.config.airframe
    return a.hover_rotor_speed_rad_s / a.rotor_speed_max_rad_s


def _step(ex: Exchange, u) -> list:
    ex.answer(Controls(ex.time_usec, tuple(u) + (0.0,) * 12, 129, 1))
    return _parse(ex.frames)


def test_that_a_motor_off_in_flight_ends_in_a_crash_that_the_simulator_reports():
    ex = Exchange(SitlConfig(initial_pos_ned_m=(0.0, 0.0, -10.0), speed=None))
    s = _hover_command(ex)
    for _ in range(50):  # spin the rotors up to hover
        _step(ex, (s,) * 4)
    ex.command(CommandLong((FAILURE_UNIT_SYSTEM_MOTOR, FAILURE_TYPE_OFF, 2, 0, 0, 0, 0), 420, 1, 51, 0))
    msgs = _step(ex, (s,) * 4)
    types = [m.get_type() for m in msgs]
    assert types[:2] == ["COMMAND_ACK", "STATUSTEXT"] and msgs[0].result == MAV_RESULT_ACCEPTED
    assert msgs[1].text == "failure: motor 2 off"
    assert types[-1] == "HIL_STATE_QUATERNION"  # the state's frames still end the exchange
    texts = []
    for _ in range(250 * 10):
        texts += [m.text for m in _step(ex, (s,) * 4) if m.get_type() == "STATUSTEXT"]
        if ex.crash is not None:
            break
    assert ex.crash is not None, ex.x
    assert texts and texts[0].startswith("crash: hit ground") and texts[0] == texts[-1]
    t, vz, vh, tilt, n, e = ex.crash
    assert vz > 4.0 or tilt > 60.0 or vh > 4.0
    assert ex.notices and "crash" in ex.notices[-1]
    before = ex.x
    for _ in range(50):  # the wreck stays, its motors dead
        _step(ex, (1.0,) * 4)
    assert ex.x[2] == 0.0 and ex.last_controls == (0.0,) * 4
    assert max(abs(a - b) for a, b in zip(before[0:2], ex.x[0:2])) < 1e-3


def test_that_a_motor_at_reduced_thrust_lowers_the_thrust_it_gives():
    ex = Exchange(SitlConfig(initial_pos_ned_m=(0.0, 0.0, -10.0), speed=None))
    ex.command(CommandLong((FAILURE_UNIT_SYSTEM_MOTOR, FAILURE_TYPE_WRONG, 1, 70, 0, 0, 0), 420, 1, 51, 0))
    for _ in range(250):
        _step(ex, (0.7,) * 4)
    s1, s2 = ex.x[13], ex.x[14]
    assert (s1 / s2) ** 2 == pytest.approx(0.7, rel=1e-6)


def test_that_a_gentle_touchdown_is_no_crash():
    ex = Exchange(SitlConfig(initial_pos_ned_m=(0.0, 0.0, -0.2), speed=None))
    for _ in range(500):  # motors off from 0.2 m: lands at 2 m/s
        _step(ex, (0.0,) * 4)
    assert ex.x[2] == 0.0 and ex.crash is None


def test_that_a_landing_under_the_parachute_is_a_recovery_not_a_crash():
    from sitl.wire import CANOPY_CONTROL_INDEX
    ex = Exchange(SitlConfig(initial_pos_ned_m=(0.0, 0.0, -15.0), speed=None))
    controls = [0.0] * 16
    controls[CANOPY_CONTROL_INDEX] = 1.0  # the canopy opens: down at its terminal speed, 4.5 m/s
    for _ in range(250 * 10):
        ex.answer(Controls(ex.time_usec, tuple(controls), 0, 1))
        if ex.x[2] == 0.0:
            break
    assert ex.x[2] == 0.0 and ex.canopy_open and ex.crash is None
