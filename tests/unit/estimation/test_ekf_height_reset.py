"""The EKF's height comes back to the baro when the baro has been rejected for
``BARO_REJECT_RESET_US`` (PX4's EKF2 resets its height to the reference sensor, the baro, after
EKF2's height fusion timeout): a height estimate knocked 20 m off is not flown on for ever. The
simulator's realistic sensors of a vehicle at rest on the ground, fed as the controller feeds them."""
from __future__ import annotations

from mavreact.analysis.estimation_flight import feed_estimator
from mavreact.estimation.estimator import BARO_REJECT_RESET_US, EkfEstimator
from mavreact.vehicle.services.params import ParamTable
from sitl.exchange import Exchange, SitlConfig
from sitl.wire import Controls, StateReader

RATE_HZ = 250


def _on_the_ground(seconds: float, est, ex, reader, each=None):
    for _ in range(int(seconds * RATE_HZ)):
        feed_estimator(est, reader, ex.frames)
        if each is not None:
            each(ex.time_usec)
        assert ex.answer(Controls(ex.time_usec, (0.0,) * 4, 0, 1))


def test_a_height_knocked_off_returns_to_the_baro():
    ex = Exchange(SitlConfig(sensors="realistic", seed=4, speed=None))
    est, reader = EkfEstimator(ex.config.home, ParamTable()), StateReader()
    _on_the_ground(20.0, est, ex, reader)
    ekf = est.ekf
    assert ekf is not None and abs(ekf.p[2] - ex.x[2]) < 1.0, "the EKF did not settle on the ground"
    ekf.p[2] -= 20.0  # 20 m too high: far outside every height measurement's gate
    knocked_us = ex.time_usec
    back = []
    _on_the_ground(BARO_REJECT_RESET_US * 1e-6 + 2.0, est, ex, reader,
                   lambda t: back.append(t) if not back and abs(ekf.p[2] - ex.x[2]) < 1.0 else None)
    assert back, f"the height stayed {ex.x[2] - ekf.p[2]:.1f} m off"
    assert back[0] - knocked_us <= BARO_REJECT_RESET_US + 500_000
    _on_the_ground(5.0, est, ex, reader)
    assert abs(ekf.p[2] - ex.x[2]) < 1.0
