"""No false bad-vertical-accelerometer alarm: a long seeded run on the ground (motors off) and
one in flight (the consistency programme cycled), sensors realistic, no fault, the EKF fed the
simulator's frames in one process. The measured rate over hours is in docs/faults.md; the stuck
accelerometer it must still catch is test_bad_vertical_accel.py."""
from __future__ import annotations

from mavreact.analysis.estimation_flight import bad_vertical_accel_alarms


def test_no_bad_vertical_accel_alarm_on_the_ground():
    assert bad_vertical_accel_alarms(400.0, seed=11, flying=False) == []


def test_no_bad_vertical_accel_alarm_in_flight():
    assert bad_vertical_accel_alarms(400.0, seed=2, flying=True) == []
