"""PX4's no-position failsafe on sim time (``position_failsafe``): hold for COM_FAIL_ACT_T, then
land; a position that comes and goes during the hold does not put the landing off. A real
Autopilot in the air; the estimator's health as the two flags the failsafe reads."""
from __future__ import annotations

from types import SimpleNamespace

from mavreact.protocol.modes import FlightMode
from mavreact.vehicle.commander.failsafe.position import PositionFailsafe
from mavreact.vehicle.commander.state_machine import Autopilot
from mavreact.vehicle.services.params import ParamTable


def _airborne():
    params, texts = ParamTable(), []
    say = lambda text, severity=6: texts.append(text)  # noqa: E731
    ap = Autopilot(params, statustext=say)
    ap.state = SimpleNamespace(t_s=0.0, pos_ned_m=(0.0, 0.0, -10.0), vel_ned_m_s=(0.0, 0.0, 0.0),
                               q=(1.0, 0.0, 0.0, 0.0), omega_b_rad_s=(0.0, 0.0, 0.0))
    ap.take_over_in_air()
    return ap, PositionFailsafe(ap, params, say), params["COM_FAIL_ACT_T"], texts


def _health(valid: bool, gyro: bool = True, accel: bool = True):
    return SimpleNamespace(gps_fusing=valid, gps_frozen=False, position_valid=valid, gyro_ok=lambda: gyro, accel_ok=lambda: accel,
                           bad_acc_vertical=False)


def test_the_landing_follows_the_hold():
    ap, fs, delay, texts = _airborne()
    fs.step(0.0, _health(True))
    fs.step(1.0, _health(False))
    assert ap.mode is FlightMode.HOLD
    fs.step(1.0 + delay - 0.01, _health(False))
    assert ap.mode is FlightMode.HOLD
    fs.step(1.0 + delay, _health(False))
    assert ap.mode is FlightMode.LAND


def test_a_flapping_position_does_not_put_the_landing_off():
    ap, fs, delay, texts = _airborne()
    fs.step(0.0, _health(True))
    t = 1.0
    fs.step(t, _health(False))  # lost: the countdown starts here
    valid = False
    while t < 1.0 + delay - 0.5:
        t += 0.5
        valid = not valid
        fs.step(t, _health(valid))
    assert ap.mode is FlightMode.HOLD
    fs.step(1.0 + delay, _health(False))
    assert ap.mode is FlightMode.LAND, "the flapping position put the landing off"
    assert sum(text.startswith("Failsafe: no global position (GPS lost)") for text in texts) == 1


def test_the_imu_stopping_is_said_once_each_way():
    ap, fs, delay, texts = _airborne()
    fs.step(0.0, _health(True))
    texts.clear()  # GPS fused: position aided
    fs.step(0.1, _health(True, gyro=False))
    fs.step(0.2, _health(True, gyro=False))
    assert texts == ["EKF: gyro data stopped: no attitude estimate"]
    fs.step(0.3, _health(True, gyro=False, accel=False))
    assert texts[-1] == "EKF: gyro and accelerometer data stopped: no attitude estimate"
    fs.step(0.4, _health(True))
    fs.step(0.5, _health(True))
    assert texts[-1] == "EKF: IMU data back" and len(texts) == 3
