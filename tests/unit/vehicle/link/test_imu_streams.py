"""IMU streams: calibrated HIGHRES_IMU / SCALED_IMU, uncalibrated RAW_IMU, each sample sent once."""
from __future__ import annotations

import math

import pytest

from mavreact.vehicle.link.imu_streams import highres_imu, raw_imu, scaled_imu
from mavreact.vehicle.services.params import ParamTable
from mavreact.vehicle.simlink.correction import Calibration, correct
from mavreact.vehicle.simlink.sensors import SensorReadings
from sitl.wire import HilSensor


class _Src:
    def __init__(self):
        self.params = ParamTable()
        self.sensors = SensorReadings()


def _sample(t_us, acc=(0.1, -0.2, -9.6), gyro=(0.01, 0.02, -0.03), mag=(0.2, 0.02, 0.45)):
    return HilSensor(t_us, *acc, *gyro, *mag, 955.0, 0.0, 488.0, 20.0, 0x1FFF, 0)


def test_that_each_sample_goes_once_per_stream_and_none_before_the_first():
    src = _Src()
    assert highres_imu(src) is None
    src.sensors.on_hil_sensor(_sample(4000))
    assert highres_imu(src).time_usec == 4000 and highres_imu(src) is None
    assert raw_imu(src) is not None and scaled_imu(src) is not None  # each stream keeps its own count
    src.sensors.on_hil_sensor(_sample(8000))
    assert highres_imu(src).time_usec == 8000


def test_that_the_cal_offsets_are_applied_to_highres_and_scaled_but_not_raw():
    src = _Src()
    for name, value in (("CAL_ACC0_XOFF", 0.1), ("CAL_ACC0_ZOFF", 0.21), ("CAL_GYRO0_YOFF", 0.02)):
        src.params.set(name, value)
    src.sensors.on_hil_sensor(_sample(4000))
    h = highres_imu(src)
    assert abs(h.xacc) < 1e-6 and abs(h.zacc + 9.81) < 1e-6 and abs(h.ygyro) < 1e-6
    s, r = scaled_imu(src), raw_imu(src)
    assert s.zacc == round(-9.81 * 1000 / 9.80665) and r.zacc == round(-9.6 * 1000 / 9.80665)


def test_that_the_board_level_offset_rotates_the_readings():
    cal = Calibration((0, 0, 0), (1, 1, 1), (0, 0, 0), (0, 0, 0), (1, 1, 1), (math.radians(5), 0.0, 0.0))
    acc, _, _ = correct(cal, (0.0, 0.0, -9.81), (0, 0, 0), (0, 0, 0))
    # a board rolled by the level offset: gravity seen rotated by 5 degrees about x
    assert math.isclose(acc[1], 9.81 * math.sin(math.radians(5)), abs_tol=1e-9)
    assert math.isclose(acc[2], -9.81 * math.cos(math.radians(5)), abs_tol=1e-9)


def test_that_the_estimator_gets_the_raw_message_until_a_calibration_exists_then_the_corrected_one():
    from mavreact.vehicle.simlink.correction import HilCorrector
    p = ParamTable()
    fix = HilCorrector(p)
    raw = _sample(4000)
    assert fix(raw) is raw  # identity calibration: untouched, no copy
    p.set("CAL_GYRO0_XOFF", 0.01)
    p.set("CAL_ACC0_ZOFF", 0.21)
    out = fix(raw)
    assert out.xgyro == pytest.approx(0.0) and out.zacc == pytest.approx(-9.81) and out.time_usec == 4000
