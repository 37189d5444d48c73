"""mavreact.estimation: the error-state EKF is consistent over a seeded flight, and the checks
that say so fail when the filter is wrong (swapped gyro axes, no bias states)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chi2

from mavreact.analysis.estimation_flight import NEES_DOF, attitude_error_rad, fly
from mavreact.estimation.ekf import mag_heading, quat_from_euler, quat_to_dcm, tilt_from_accel
from mavreact.estimation.estimator import EkfEstimator
from mavreact.vehicle.services.params import ParamTable
from mavreact.vehicle.simlink.sensors import gps_from_hil, imu_from_hil
from sitl.exchange import Exchange, SitlConfig
from sitl.wire import Controls, HilGps, HilSensor, HilStateQuaternion, StateReader

GPS_USED_S = 14.0  # the programme takes off at 12 s, once GPS has passed its 10 s of checks
SAMPLE_EVERY = 250  # one NEES sample per second of sim time: samples far less correlated


def _consistency(r):
    """(mean NEES after GPS is used, its two-sided 99 % chi-square bounds, share inside the 95 % band)."""
    n = r.nees[r.t_s >= GPS_USED_S]
    lo, hi = chi2.ppf([0.005, 0.995], NEES_DOF * len(n)) / len(n)
    band = chi2.ppf([0.025, 0.975], NEES_DOF)
    return float(n.mean()), (lo, hi), float(np.mean((n > band[0]) & (n < band[1])))


@pytest.fixture(scope="module")
def good_flight():
    return fly(60.0, seed=0, record_every=SAMPLE_EVERY)


def test_that_the_nees_of_a_seeded_flight_sits_within_its_chi_square_bounds(good_flight):
    mean, (lo, hi), inside = _consistency(good_flight)
    assert lo < mean < hi, (mean, lo, hi)
    assert inside >= 0.9


def test_that_the_estimate_meets_the_figures_in_flight(good_flight):
    r = good_flight
    air = r.t_s >= GPS_USED_S
    assert np.sqrt(np.mean(r.att_err_deg[air] ** 2)) < 1.0
    assert np.sqrt(np.mean(r.vel_err_m_s[air] ** 2)) < 0.1
    # horizontal position within the GPS wander (1 m per axis stationary sigma: 1.41 m horizontal)
    assert np.sqrt(np.mean(r.pos_err_m[air] ** 2)) < 2.0 * math.sqrt(2.0)


def test_that_swapped_gyro_axes_break_the_consistency():
    mean, (lo, hi), _ = _consistency(fly(30.0, seed=0, record_every=SAMPLE_EVERY, swap_gyro_xy=True))
    assert mean > hi


def test_that_a_filter_without_bias_states_fails_the_consistency_check():
    mean, (lo, hi), _ = _consistency(fly(30.0, seed=0, record_every=SAMPLE_EVERY, use_bias_states=False))
    assert mean > hi


@pytest.mark.parametrize("roll_deg, pitch_deg, yaw_deg", [(0, 0, 0), (10, -5, 30), (-20, 15, -120), (3, 3, 179)])
def test_that_the_alignment_inverts_the_sensor_models(roll_deg, pitch_deg, yaw_deg):
    """Tilt from the specific force at rest and heading from the field, against the rotation
    that made the readings (sitl's field at Zurich, declination atan2(0.018, 0.21))."""
    q = quat_from_euler(*map(math.radians, (roll_deg, pitch_deg, yaw_deg)))
    r = np.array(quat_to_dcm(q)).reshape(3, 3)
    acc = r.T @ np.array([0.0, 0.0, -9.81])
    mag = r.T @ np.array([0.21, 0.018, 0.43])
    roll, pitch = tilt_from_accel(acc)
    assert (math.degrees(roll), math.degrees(pitch)) == pytest.approx((roll_deg, pitch_deg), abs=1e-9)
    yaw = mag_heading(mag, roll, pitch, math.atan2(0.018, 0.21))
    assert math.degrees(yaw) == pytest.approx(yaw_deg, abs=1e-9)


def test_that_the_attitude_error_is_the_rotation_between_estimate_and_truth():
    q = quat_from_euler(0.1, -0.2, 0.3)
    small = quat_from_euler(0.0, 0.0, 0.01)
    w1, x1, y1, z1 = q
    w2, x2, y2, z2 = small
    q_true = (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
              w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2)
    assert attitude_error_rad(q, q_true) == pytest.approx((0.0, 0.0, 0.01), abs=1e-12)


def test_that_arming_waits_for_alignment_and_ten_seconds_of_healthy_gps():
    ex = Exchange(SitlConfig(sensors="realistic", seed=3, speed=None))
    params = ParamTable()
    est = EkfEstimator(ex.config.home, params)
    reader = StateReader()
    reasons = {}
    for k in range(int(12.0 * 250)):
        for m in reader.feed(ex.frames):
            kind = m.__class__
            if kind is HilSensor:
                est.on_imu(imu_from_hil(m))
            elif kind is HilGps:
                est.on_gps(gps_from_hil(m))
            elif kind is HilStateQuaternion:
                est.update(m)
        if k % 250 == 0:
            reasons[k // 250] = est.health.prearm_failure(params)
        ex.answer(Controls(ex.time_usec, (0.0, 0.0, 0.0, 0.0), 0, 1))
    assert "not aligned" in reasons[0]
    assert "GPS checks" in reasons[5]
    assert est.health.prearm_failure(params) is None
    assert est.health.position_valid and est.health.gps_fusing


def test_that_the_filter_integrates_the_calibrated_sample_it_is_given_once():
    """The vehicle calibrates HIL_SENSOR (sensor_cal.HilCorrector) before the EKF sees it; the
    EKF must not correct it a second time: at rest its gyro bias starts at the mean rate it got."""
    from mavreact.vehicle.simlink.correction import HilCorrector
    params = ParamTable()
    params.set("CAL_GYRO0_XOFF", 0.01)
    params.set("CAL_ACC0_XOFF", 0.3)
    fix = HilCorrector(params)
    est = EkfEstimator(SitlConfig().home, params)
    for k in range(300):  # 1.2 s at rest: the 1 s alignment window
        raw = HilSensor(4000 * (k + 1), 0.3, 0.0, -9.80665, 0.013, 0.0, 0.0, 0.2, 0.0, 0.4, 955.0, 0.0, 488.0, 15.0,
                        0x1BFF, 0)
        est.on_imu(imu_from_hil(fix(raw)))
    assert est.ekf is not None
    assert est.ekf.bg[0] == pytest.approx(0.003, abs=1e-9)  # 0.013 rad/s less CAL_GYRO0_XOFF, once
    roll, pitch = tilt_from_accel((0.0, 0.0, -9.80665))
    assert quat_to_dcm(est.ekf.q)[6] == pytest.approx(quat_to_dcm(quat_from_euler(roll, pitch, 0.0))[6], abs=1e-9)


def test_that_the_gps_health_bit_goes_with_the_fixes_not_with_the_imu():
    from mavreact.estimation.health import EstimatorHealth
    h = EstimatorHealth()
    h.gps_time_us, h.gps_fix_ok, h.all_time_us, h.now_us = 1_000_000, True, 1_000_000, 1_000_000
    assert not h.sensor_health_bits() & 32  # a fix, but PX4's GPS checks have not passed yet
    h.gps_checks_passed = True
    assert h.sensor_health_bits() & 32  # MAV_SYS_STATUS_SENSOR_GPS
    h.all_time_us = h.now_us = 3_000_000  # the IMU goes on, no fix for 2 s
    bits = h.sensor_health_bits()
    assert not bits & 32 and bits & 1 and bits & 2  # GPS unhealthy; gyro and accelerometer healthy


def test_that_the_attitude_is_valid_only_while_gyro_and_accelerometer_both_report():
    """The filter integrates a sample only when it has both (``EkfEstimator.on_imu``):
    without either its attitude stands still, so ESTIMATOR_STATUS and the AHRS bit say invalid."""
    from pymavlink.dialects.v20 import common as mavlink

    from mavreact.estimation.health import SENSOR_TIMEOUT_US, EstimatorHealth
    h = EstimatorHealth()
    h.tilt_aligned = h.yaw_aligned = True
    h.gyro_time_us = h.accel_time_us = h.now_us = 1_000_000
    assert h.flags() & mavlink.ESTIMATOR_ATTITUDE and h.sensor_health_bits() & mavlink.MAV_SYS_STATUS_AHRS
    for stopped in ("gyro_time_us", "accel_time_us"):
        h.gyro_time_us = h.accel_time_us = h.now_us = 2_000_000 + SENSOR_TIMEOUT_US
        setattr(h, stopped, 2_000_000 - 1)  # this unit's last sample is older than the timeout
        assert not h.flags() & mavlink.ESTIMATOR_ATTITUDE, stopped
        assert not h.sensor_health_bits() & mavlink.MAV_SYS_STATUS_AHRS, stopped


def test_that_deferred_covariance_work_equals_the_prediction_and_update_done_at_once():
    """predict_covariance and the scalar updates leave their arithmetic for settle(); P read
    later (after the nominal state has moved on) must be F P F^T + Q at the attitude of the
    prediction, then the Kalman update, as written out densely here (Sola eq. 269-275)."""
    from mavreact.estimation.ekf import IBA, IBG, IP, ITH, IV, N_STATES, ErrorStateEkf, NoiseModel
    rng = np.random.default_rng(4)
    noise = NoiseModel()
    ekf = ErrorStateEkf([0.0, 0.0, -1.0], [0.5, -0.2, 0.1], quat_from_euler(0.1, -0.05, 0.7), noise, [1.0] * 16)
    a = rng.normal(size=(N_STATES, N_STATES))
    ekf.P = a @ a.T * 0.01 + np.eye(N_STATES) * 1e-3
    ekf.bg, ekf.ba = [0.001, -0.002, 0.0005], [0.02, -0.01, 0.03]
    p0, q0 = ekf.P.copy(), ekf.q
    acc, gyro, dt = (0.3, -0.2, -9.6), (0.05, -0.1, 0.2), 0.012
    ekf.predict_covariance(acc, gyro, dt)
    ekf.predict_nominal(*acc, *gyro, 0.004)  # the next sample moves the attitude before P is read
    r = np.array(quat_to_dcm(q0)).reshape(3, 3)
    f_acc = np.array(acc) - ekf.ba
    w = np.array(gyro) - ekf.bg

    def skew(v):
        return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    f = np.eye(N_STATES)
    f[IP:IP + 3, IV:IV + 3] = np.eye(3) * dt
    f[IV:IV + 3, ITH:ITH + 3] = -r @ skew(f_acc) * dt
    f[IV:IV + 3, IBA:IBA + 3] = -r * dt
    f[ITH:ITH + 3, ITH:ITH + 3] = np.eye(3) - skew(w) * dt
    f[ITH:ITH + 3, IBG:IBG + 3] = -np.eye(3) * dt
    qd = np.zeros(N_STATES)
    qd[IV:IV + 3], qd[ITH:ITH + 3] = (noise.accel * dt) ** 2, (noise.gyro * dt) ** 2
    qd[IBG:IBG + 3], qd[IBA:IBA + 3], qd[15] = (noise.gyro_bias * dt) ** 2, (noise.accel_bias * dt) ** 2, \
        (noise.baro_bias * dt) ** 2
    expected = f @ p0 @ f.T + np.diag(qd)
    ekf.fuse_scalar_unit(IV, 0.7, ekf.v[0], 0.01, 1e6)  # reads the predicted P, leaves its own update pending
    ph = expected[:, IV]
    expected -= np.outer(ph, ph) / (ph[IV] + 0.01)
    assert ekf.P == pytest.approx(expected, rel=1e-9, abs=1e-12)


def test_that_the_position_variances_read_without_settling_match_the_settled_covariance():
    """The health's 25 Hz accuracy check reads the position variances on the critical path: with a
    prediction pending they come from F's position rows, with a scalar update pending exactly as
    settle() computes them."""
    import copy

    from mavreact.estimation.ekf import IV, N_STATES, ErrorStateEkf, NoiseModel
    rng = np.random.default_rng(5)
    ekf = ErrorStateEkf([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], quat_from_euler(0.0, 0.1, 0.3), NoiseModel(), [1.0] * 16)
    a = rng.normal(size=(N_STATES, N_STATES))
    ekf.P = a @ a.T * 0.01 + np.eye(N_STATES) * 1e-3
    ekf.predict_covariance((0.1, 0.2, -9.7), (0.01, 0.0, 0.02), 0.012)
    pending = ekf.position_variances()
    assert ekf._pending_prediction is not None  # read without settling
    assert pending == pytest.approx(tuple(np.diag(copy.deepcopy(ekf).P)[:3]), rel=1e-12)
    ekf.fuse_scalar_unit(IV, 1.3, ekf.v[0], 0.02, 1e6)
    ekf.fuse_scalar_unit(0, 0.4, ekf.p[0], 0.5, 1e6)
    pending = ekf.position_variances()
    assert ekf._pending_update is not None
    assert pending == tuple(np.diag(ekf.P)[:3])  # bit for bit
