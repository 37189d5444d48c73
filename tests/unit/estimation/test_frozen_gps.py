"""A GPS whose fixes froze (``estimation.frozen_gps``): refused once they repeat while the baro
moves, so the vehicle lands under PX4's no-position failsafe instead of flying on a fix that
pins its estimate (before: in one process the vehicle fell from 7 m while its estimate said 6 m;
with real processes one flight climbed to 96 m)."""
from __future__ import annotations

from types import SimpleNamespace

from _ekf_vehicle import flying_ekf_vehicle

from mavreact.estimation.frozen_gps import FROZEN_BARO_M, FROZEN_BARO_WINDOW_US, FROZEN_MIN_FIXES, FrozenFixWatch
from mavreact.vehicle.simlink.faults import SensorFaults
from mavreact.vehicle.simlink.sensors import gps_from_hil


def fix(lat=473977420, lon=85455940, alt=498000, vn=0, ve=0, vd=0):
    """A HIL_GPS fix (degE7, mm, cm/s) as the estimator gets it: decoded to a GpsSample."""
    return gps_from_hil(SimpleNamespace(time_usec=0, lat=lat, lon=lon, alt=alt, vn=vn, ve=ve, vd=vd, eph=100, epv=100,
                                        fix_type=3, satellites_visible=10))


def test_repeated_fixes_are_frozen_only_when_the_baro_moves():
    watch = FrozenFixWatch()
    t = 0
    for _ in range(50):  # the same fix on a still vehicle (a receiver's static hold): not frozen
        t += 100_000
        assert not watch.update(fix(), t, 498.0 + 0.2 * FROZEN_BARO_M)
    for _ in range(FROZEN_MIN_FIXES + 2):  # the baro now moves beyond the limit
        t += 100_000
        frozen = watch.update(fix(), t, 498.0 + 3 * FROZEN_BARO_M)
    assert frozen
    t += 100_000
    assert not watch.update(fix(vd=1), t, 499.0)  # a fix that differs: live again


def test_in_the_air_repeated_fixes_are_frozen_without_waiting_for_the_baro():
    watch = FrozenFixWatch()
    frozen = [watch.update(fix(), k * 100_000, 508.0, flying=True) for k in range(FROZEN_MIN_FIXES)]
    assert frozen == [False] * (FROZEN_MIN_FIXES - 1) + [True]  # half a second at 10 Hz
    assert not watch.update(fix(vn=1), FROZEN_MIN_FIXES * 100_000, 508.0, flying=True)  # live again


def test_a_slow_baro_drift_never_adds_up_to_frozen():
    watch = FrozenFixWatch()
    rate_m_per_us = 0.9 * FROZEN_BARO_M / FROZEN_BARO_WINDOW_US  # under the limit per window
    for k in range(1, 20 * 60 * 10):  # 20 min of the same fix at 10 Hz
        t = k * 100_000
        assert not watch.update(fix(), t, 498.0 + rate_m_per_us * t)


def test_a_fix_that_changes_every_time_is_never_frozen():
    watch = FrozenFixWatch()
    for k in range(100):
        assert not watch.update(fix(alt=498000 + k), k * 100_000, 498.0 + k)


def test_a_stuck_gps_in_a_hover_ends_in_a_controlled_landing():
    v, ex, run, texts = flying_ekf_vehicle()  # 5 m up on the EKF
    start_m = -ex.x[2]
    v.sensors.faults = SensorFaults()
    v.sensors.faults.set("gps", "stuck")
    n0 = len(texts)
    highest, fastest_m_s, prev = start_m, 0.0, start_m
    for _ in range(int(40.0 * 10)):  # 40 s in 0.1 s steps
        run(0.1)
        h = -ex.x[2]
        highest, fastest_m_s, prev = max(highest, h), max(fastest_m_s, (prev - h) / 0.1), h
        if not v.autopilot.armed:
            break
    said = texts[n0:]
    assert any(t.startswith("EKF: GPS data frozen") for t in said), said
    assert "Failsafe: no global position: landing" in said
    assert not v.autopilot.armed and "disarmed: landed" in said
    assert highest < start_m + 1.0, f"climbed to {highest:.2f} m from {start_m:.2f} m"
    assert fastest_m_s < 1.5, f"came down at {fastest_m_s:.2f} m/s"
    assert not [t for t in said if "bad vertical accel" in t]
