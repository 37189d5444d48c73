"""mavreact.vehicle.simlink.sensors: HIL_SENSOR / HIL_GPS from the sim link become SI samples."""
from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import common as mavlink

from mavreact.vehicle.simlink.sensors import SensorReadings, gps_from_hil, imu_from_hil
from sitl.wire import Encoder, HilGps, HilSensor, StateReader


def _decoded(frames: bytes) -> list:
    return StateReader().feed(frames)


def test_that_a_hil_sensor_becomes_an_si_imu_sample():
    enc = Encoder(1, 51)
    (msg,) = _decoded(enc.hil_sensor(123456, (0.5, -0.25, -9.75), (0.01, -0.02, 0.03), (0.21, 0.018, 0.43),
                                     955.5, 488.25, 11.75))
    assert type(msg) is HilSensor
    s = imu_from_hil(msg)
    assert s.time_usec == 123456 and s.t_s == pytest.approx(0.123456)
    assert s.acc_frd_m_s2 == pytest.approx((0.5, -0.25, -9.75), abs=1e-6)
    assert s.gyro_frd_rad_s == pytest.approx((0.01, -0.02, 0.03), abs=1e-7)
    assert s.mag_frd_gauss == pytest.approx((0.21, 0.018, 0.43), abs=1e-7)
    assert (s.abs_pressure_hpa, s.pressure_alt_m, s.temperature_c) == pytest.approx((955.5, 488.25, 11.75))
    assert s.fields_updated & 0x1FF == 0x1FF


def test_that_a_hil_gps_becomes_an_si_gps_sample_with_its_accuracies():
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=51)
    frame = mav.hil_gps_encode(4000, 3, 473977420, 85455940, 498123, 120, 180, 224, 100, -200, -50,
                               6343, 12, 0, 0).pack(mav)
    (msg,) = _decoded(frame)
    assert type(msg) is HilGps
    g = gps_from_hil(msg)
    assert (g.lat_deg, g.lon_deg, g.alt_m) == pytest.approx((47.397742, 8.545594, 498.123), abs=1e-9)
    assert g.vel_ned_m_s == pytest.approx((1.0, -2.0, -0.5))
    assert (g.eph_m, g.epv_m, g.fix_type, g.satellites) == (pytest.approx(1.2), pytest.approx(1.8), 3, 12)
    unknown = gps_from_hil(msg._replace(eph=65535, epv=65535))
    assert unknown.eph_m is None and unknown.epv_m is None


def test_that_the_readings_keep_the_latest_of_each_and_count_them():
    enc = Encoder(1, 51)
    r = SensorReadings()
    assert r.imu is None and r.gps is None
    for t in (4000, 8000):
        for m in _decoded(enc.hil_sensor(t, (0, 0, -9.8), (0, 0, t * 1e-6), (0.2, 0, 0.4), 955.0, 488.0, 15.0)
                          + enc.hil_gps(t, 47.3, 8.5, 488.0, (1.0, 0.0, 0.0))):
            (r.on_hil_sensor if type(m) is HilSensor else r.on_hil_gps)(m)
    assert (r.imu_count, r.gps_count) == (2, 2)
    assert r.imu.time_usec == 8000 and r.imu.gyro_frd_rad_s[2] == pytest.approx(0.008)
    assert r.gps.time_usec == 8000 and r.gps.vel_ned_m_s == pytest.approx((1.0, 0.0, 0.0))
