"""The dashboard's EKF line: from ESTIMATOR_STATUS and SYS_STATUS, through the tracker, to the screen."""
from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

from mavreact.dashboard import TelemetryTracker
from mavreact.dashboard.snapshot import VehicleSnapshot
from mavreact.dashboard.views import render_vehicle

GOOD = mavlink.ESTIMATOR_ATTITUDE | mavlink.ESTIMATOR_POS_HORIZ_ABS | mavlink.ESTIMATOR_VELOCITY_HORIZ


def _msg(m, sysid=1):
    m.pack(mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1))  # sets the header's source
    return m


def test_that_no_estimator_status_means_no_ekf_line():
    assert "ekf " not in render_vehicle(VehicleSnapshot(1), width=80).plain


def test_that_a_healthy_ekf_shows_gps_ok_its_accuracy_and_ratios():
    text = render_vehicle(VehicleSnapshot(1, estimator=(GOOD, 0.12, 0.05, 0.3, 0.01, 0.8), gps_ok=True), width=80).plain
    assert "GPS ok" in text and "±0.8 m" in text and "vel 0.12" in text and "hgt 0.30" in text


def test_that_gps_loss_reads_coasting_then_no_position_from_the_vehicles_messages():
    t = TelemetryTracker()
    present = mavlink.MAV_SYS_STATUS_SENSOR_GPS | mavlink.MAV_SYS_STATUS_AHRS
    t.feed(_msg(mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3)), 0.0)
    t.feed(_msg(mavlink.MAVLink_sys_status_message(present, present, present & ~mavlink.MAV_SYS_STATUS_SENSOR_GPS,
                                                   0, 0, -1, -1, 0, 0, 0, 0, 0, 0, 0, 0, 0)), 0.1)
    t.feed(_msg(mavlink.MAVLink_estimator_status_message(1, GOOD, 0, 0, 0, 0, 0, 0, 1.2, 0.3)), 0.2)
    v = t.snapshot(0.3).vehicles[0]
    assert v.gps_ok is False
    assert "GPS LOST, coasting" in render_vehicle(v, width=80).plain
    t.feed(_msg(mavlink.MAVLink_estimator_status_message(2, mavlink.ESTIMATOR_ATTITUDE, 0, 0, 0, 0, 0, 0, 6.0, 0.3)),
           0.4)
    assert "NO POSITION: GPS lost" in render_vehicle(t.snapshot(0.5).vehicles[0], width=80).plain


def test_that_an_ekf_without_attitude_says_the_imu_stopped():
    """In flight with the gyro or accelerometer off the filter keeps its vertical flags but loses
    its attitude (``EstimatorHealth.flags``): the line says so in red, whatever GPS says."""
    running = GOOD & ~mavlink.ESTIMATOR_ATTITUDE | mavlink.ESTIMATOR_VELOCITY_VERT
    text = render_vehicle(VehicleSnapshot(1, estimator=(running, 0.1, 0.1, 0.1, 0.0, 0.8), gps_ok=True), width=80).plain
    assert "NO ATTITUDE: IMU data stopped" in text and "GPS ok" not in text
