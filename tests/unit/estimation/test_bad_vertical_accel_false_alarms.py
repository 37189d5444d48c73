"""No false bad-vertical-accelerometer alarm: a long seeded run on the ground (motors off) and
one in flight (the consistency programme cycled), sensors realistic, no fault, the EKF fed the
simulator's frames in one process. The measured rate over hours is in docs/faults.md; the stuck
accelerometer it must still catch is test_bad_vertical_accel.py; the last test pins the
innovation test itself (EKF2's signs and thresholds)."""
from __future__ import annotations

from mavreact.analysis.estimation_flight import bad_vertical_accel_alarms


def test_no_bad_vertical_accel_alarm_on_the_ground():
    assert bad_vertical_accel_alarms(400.0, seed=11, flying=False) == []


def test_no_bad_vertical_accel_alarm_in_flight():
    assert bad_vertical_accel_alarms(400.0, seed=2, flying=True) == []


def _running_estimator():
    """An EKF on the ground past its GPS health wait, fed by the simulator in one process."""
    from mavreact.analysis.estimation_flight import PROGRAMME, feed_estimator
    from mavreact.estimation.estimator import EkfEstimator
    from mavreact.vehicle.services.params import ParamTable
    from sitl.exchange import Exchange, SitlConfig
    from sitl.wire import Controls, StateReader

    ex = Exchange(SitlConfig(sensors="realistic", seed=3, speed=None))
    est, reader = EkfEstimator(ex.config.home, ParamTable()), StateReader()
    assert PROGRAMME[1].t_s >= 12.0
    while ex.time_usec < 12_000_000:
        feed_estimator(est, reader, ex.frames)
        ex.answer(Controls(ex.time_usec, (0.0,) * 4, 0, 1))
    assert est.health.gps_fusing
    return est, ex.time_usec


def test_the_innovation_check_is_ekf2s_falling_test():
    """One reference past 3 sigma and the other past 1, both saying the filter is below the truth
    (EKF2's positive innovations, its noise defaults: baro 3.5 m, GPS down velocity 0.45 m/s):
    flagged; the same climbing, or only one reference: not."""
    est, t = _running_estimator()
    for baro_m, vd_m_s, flagged in ((4.0, 0.1, False), (0.5, 1.5, False), (-11.0, -1.5, False),
                                    (11.0, 0.1, False), (11.0, 0.6, True), (4.0, 1.5, True)):
        est._bad_acc_until_us = 0  # no earlier detection in probation
        est._gps_vd_test = (t, vd_m_s, 0.0)
        est._gps_hgt_test = None  # the GPS height alone is pinned below
        est._check_vertical_accel(t, baro_m, 0.0)
        assert est.health.bad_acc_vertical == flagged, (baro_m, vd_m_s)


def test_the_gps_height_is_ekf2s_third_reference_of_the_gnss_kind():
    """EKF2's GPS height check (innovation variance max(epv, 1.5 EKF2_GPS_P_NOISE)^2, here 0.75 m
    with the filter's variance zeroed) pairs with the baro, never with the GPS velocity (both are
    GNSS references)."""
    est, t = _running_estimator()
    for baro_m, hgt_m, vd_m_s, flagged in ((4.0, 2.5, 0.0, True), (11.0, 0.9, 0.0, True), (4.0, 2.0, 0.0, False),
                                           (0.0, 2.5, 1.5, False), (11.0, 0.5, 0.0, False), (-4.0, 2.5, 0.0, False)):
        est._bad_acc_until_us = 0
        est._gps_vd_test = (t, vd_m_s, 0.0)
        est._gps_hgt_test = (t, hgt_m, 0.0, 0.75)
        est._check_vertical_accel(t, baro_m, 0.0)
        assert est.health.bad_acc_vertical == flagged, (baro_m, hgt_m, vd_m_s)
