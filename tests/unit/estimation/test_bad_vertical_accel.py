"""EKF2's bad vertical accelerometer check: with the accelerometer stuck (``fault inject accel
stuck``) in a 5 m hover, the baro and GPS velocity disagree with the inertial solution in the
same direction, the filter stops trusting the accelerometer and flies on them: the vehicle holds
its height, and says why. The real controller on the EKF and the real simulator, in one process."""
from __future__ import annotations

from _ekf_vehicle import flying_ekf_vehicle

from mavreact.estimation.estimator import BADACC_ACCEL_NOISE
from mavreact.vehicle.simlink.faults import SensorFaults


def test_a_stuck_accelerometer_is_flown_through_on_baro_and_gps():
    v, ex, run, texts = flying_ekf_vehicle()
    faults = v.sensors.faults = SensorFaults()
    faults.set("accel", "stuck")
    lowest = highest = -ex.x[2]
    for _ in range(40):
        run(1.0)
        lowest, highest = min(lowest, -ex.x[2]), max(highest, -ex.x[2])
    assert 4.0 < lowest and highest < 6.0, f"the hover went from {lowest:.2f} m to {highest:.2f} m"
    assert v.autopilot.armed
    assert "EKF: bad vertical accel: height from baro and GPS" in texts


def test_a_good_accelerometer_is_not_flagged():
    v, ex, run, texts = flying_ekf_vehicle()
    run(30.0)
    assert not v.estimator.health.bad_acc_vertical
    assert v.estimator.ekf.noise.accel < BADACC_ACCEL_NOISE
    assert not [t for t in texts if "accel" in t]
