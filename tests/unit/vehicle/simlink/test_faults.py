"""mavreact.vehicle.simlink.faults: MAV_CMD_INJECT_FAILURE as PX4 SITL answers and applies it."""
from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import common as mavlink

from mavreact.vehicle.build import build
from mavreact.vehicle.commander.state_machine import MavResult
from mavreact.vehicle.config import VehicleConfig
from mavreact.vehicle.link.commands import Command, dispatch
from mavreact.vehicle.simlink.faults import SensorFaults
from sitl.wire import Encoder, HilGps, HilSensor, StateReader

GPS, GYRO, BARO = mavlink.FAILURE_UNIT_SENSOR_GPS, mavlink.FAILURE_UNIT_SENSOR_GYRO, mavlink.FAILURE_UNIT_SENSOR_BARO
OK, OFF, STUCK = mavlink.FAILURE_TYPE_OK, mavlink.FAILURE_TYPE_OFF, mavlink.FAILURE_TYPE_STUCK


def _frames(t_us: int, gyro_z: float = 0.0):
    enc = Encoder(1, 51)
    msgs = StateReader().feed(enc.hil_sensor(t_us, (0, 0, -9.8), (0.0, 0.0, gyro_z), (0.2, 0, 0.4), 955.0, 488.0, 15.0)
                              + enc.hil_gps(t_us, 47.3, 8.5, 488.0 + t_us * 1e-6, (1.0, 0.0, 0.0)))
    return next(m for m in msgs if type(m) is HilSensor), next(m for m in msgs if type(m) is HilGps)


def _inject(v, unit, kind, instance=0):
    return dispatch(v.ctx, Command(mavlink.MAV_CMD_INJECT_FAILURE, (unit, kind, instance, 0, 0, 0, 0), 0, False), None)


@pytest.fixture
def vehicle():
    v = build(VehicleConfig(sim=("127.0.0.1", 9)))  # no links, the sim link never connected: only the command path
    yield v
    v.close()


def test_that_injection_is_denied_unless_sys_failure_en_is_set(vehicle):
    result, reason = _inject(vehicle, GPS, OFF)
    assert result is MavResult.DENIED and "SYS_FAILURE_EN" in reason
    assert vehicle.sensors.faults is None
    vehicle.params.set("SYS_FAILURE_EN", 1)
    assert _inject(vehicle, GPS, OFF) == (MavResult.ACCEPTED, "")
    assert vehicle.sensors.faults.state == {"gps": "off"}
    assert _inject(vehicle, GPS, OK) == (MavResult.ACCEPTED, "")
    assert vehicle.sensors.faults is None  # nothing injected any more


def test_that_unsupported_units_types_and_instances_are_answered_unsupported(vehicle):
    vehicle.params.set("SYS_FAILURE_EN", 1)
    assert _inject(vehicle, mavlink.FAILURE_UNIT_SYSTEM_MOTOR, mavlink.FAILURE_TYPE_GARBAGE)[0] is MavResult.UNSUPPORTED
    assert _inject(vehicle, GPS, mavlink.FAILURE_TYPE_GARBAGE)[0] is MavResult.UNSUPPORTED
    assert _inject(vehicle, GPS, OFF, instance=3)[0] is MavResult.UNSUPPORTED


def test_that_gps_off_drops_the_fixes_and_stuck_freezes_them():
    f = SensorFaults()
    _, gps = _frames(100_000)
    f.set("gps", "off")
    assert f.filter_hil_gps(gps) is None
    f.set("gps", "stuck")
    first = f.filter_hil_gps(gps)
    _, later = _frames(900_000)
    frozen = f.filter_hil_gps(later)
    assert frozen.time_usec == 900_000 and frozen.alt == first.alt != later.alt
    f.set("gps", "ok")
    assert f.filter_hil_gps(later) is later


def test_that_an_imu_unit_off_clears_its_fields_and_stuck_repeats_its_reading():
    f = SensorFaults()
    imu, _ = _frames(4000, gyro_z=0.5)
    f.set("gyro", "off")
    off = f.filter_hil_sensor(imu)
    assert off.fields_updated & 0x038 == 0 and off.fields_updated & 0x007 == 0x007  # accel still there
    assert (off.xgyro, off.ygyro, off.zgyro) == (0.0, 0.0, 0.0) and off.zacc == imu.zacc
    f.set("gyro", "stuck")
    f.filter_hil_sensor(imu)
    moved, _ = _frames(8000, gyro_z=-1.0)
    assert f.filter_hil_sensor(moved).zgyro == pytest.approx(0.5)
    f.set("baro", "off")
    both = f.filter_hil_sensor(moved)
    assert both.fields_updated & (0x200 | 0x800 | 0x1000) == 0 and both.zgyro == pytest.approx(0.5)


def test_that_a_motor_failure_is_checked_then_forwarded_to_the_simulator(vehicle):
    """The plant's failure: bad motors and percentages refused here as the simulator would; a good
    one goes over the sim link (none here: refused for now). tests/integration/test_motor_failure_flight.py
    flies it through the real processes."""
    motor, wrong = mavlink.FAILURE_UNIT_SYSTEM_MOTOR, mavlink.FAILURE_TYPE_WRONG
    assert _inject(vehicle, motor, OFF)[0] is MavResult.DENIED  # SYS_FAILURE_EN 0, as PX4
    vehicle.params.set("SYS_FAILURE_EN", 1)
    assert _inject(vehicle, motor, OFF, instance=5)[0] is MavResult.DENIED
    r = dispatch(vehicle, Command(mavlink.MAV_CMD_INJECT_FAILURE, (motor, wrong, 1, 0, 0, 0, 0), 0, False), None)
    assert r[0] is MavResult.DENIED and "param4" in r[1]
    assert _inject(vehicle, motor, OFF, instance=2) == (MavResult.TEMPORARILY_REJECTED,
                                                         "inject failure: no sim link to the motors")
    assert vehicle.sensors.faults is None  # the controller's sensors are untouched
