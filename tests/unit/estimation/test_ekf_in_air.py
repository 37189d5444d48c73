"""The EKF started in the air (a controller restarted under a flying vehicle): it starts from its
first samples, as PX4's EKF2 does, within one GPS period, on the simulator's own sensor models."""
from __future__ import annotations

import math

from mavreact.estimation.ekf import quat_from_euler, yaw_of
from mavreact.estimation.estimator import EkfEstimator
from mavreact.estimation.in_air import hover_motors, tilt_usable
from mavreact.vehicle.services.params import ParamTable
from mavreact.vehicle.simlink.sensors import gps_from_hil, imu_from_hil
from sitl.exchange import Exchange, SitlConfig
from sitl.wire import Controls, HilGps, HilSensor, HilStateQuaternion, StateReader

YAW = math.radians(60.0)


def _fly(est, params, seconds, spin_up_s=1.0):
    """Feed ``est`` the realistic sensors of a vehicle hovering at 10 m with a 60 deg heading (level:
    in flight the accelerometer reads the thrust, so a steady hover is where the tilt is true),
    held at hover thrust; the filter sees the samples after ``spin_up_s`` (the rotors spinning, as
    under a restarted controller); returns [(t_s, estimate or None, truth state)]."""
    cfg = SitlConfig(sensors="realistic", seed=5, speed=None, initial_pos_ned_m=(0.0, 0.0, -10.0),
                     initial_q_nb=quat_from_euler(0.0, 0.0, YAW))
    ex = Exchange(cfg)
    reader = StateReader()
    out = []
    motors = hover_motors(params)
    for _ in range(int((spin_up_s + seconds) * 250)):
        frames = reader.feed(ex.frames)
        for m in frames if ex.time_usec >= spin_up_s * 1e6 else ():
            kind = m.__class__
            if kind is HilSensor:
                est.on_imu(imu_from_hil(m))
            elif kind is HilGps:
                est.on_gps(gps_from_hil(m))
            elif kind is HilStateQuaternion:
                out.append((m.time_usec * 1e-6, est.update(m), est.truth()))
        ex.answer(Controls(ex.time_usec, tuple(motors) + (0.0,) * 12, 129, 1))
    return out


def test_that_a_filter_told_the_vehicle_flies_starts_within_one_gps_period_near_the_truth():
    params = ParamTable()
    est = EkfEstimator(SitlConfig().home, params)
    est.start_in_air(1.0, 60.0)
    assert est.in_air_pending
    out = _fly(est, params, 1.0)
    first = next(k for k, (_, e, _) in enumerate(out) if e is not None)
    t0, e0, truth0 = out[first]
    assert t0 - out[0][0] <= 0.11  # one GPS period (10 Hz), not the 1 s alignment at rest
    assert not est.in_air_pending and est.started_in_air
    assert abs(e0.pos_ned_m[2] - truth0.pos_ned_m[2]) < 0.5  # baro height
    assert math.dist(e0.pos_ned_m[:2], truth0.pos_ned_m[:2]) < 4.0  # a GPS fix (1 m wander sigma)
    assert abs(yaw_of(e0.q) - YAW) < math.radians(3.0)
    _w, x, y, _z = e0.q
    # level from the specific force, within the accelerometer's turn-on bias (1-3 deg, as on the ground)
    assert 2 * math.hypot(x, y) < math.radians(3.0)
    assert est.health.position_valid and est.health.gps_fusing and est.health.gps_checks_passed
    _t, e_end, truth_end = out[-1]  # it runs on: still with the truth one second later
    assert math.dist(e_end.vel_ned_m_s, truth_end.vel_ned_m_s) < 0.5
    assert abs(e_end.pos_ned_m[2] - truth_end.pos_ned_m[2]) < 0.5


def test_that_without_the_hint_the_baro_puts_the_vehicle_in_the_air():
    """No storage, but the first baro reading is 10 m above the origin (in_air.flying_by_baro):
    the filter starts in the air all the same, not after 1 s at rest."""
    params = ParamTable()
    est = EkfEstimator(SitlConfig().home, params)
    out = _fly(est, params, 0.5)
    assert est.started_in_air
    _t, e_end, truth_end = out[-1]
    assert abs(e_end.pos_ned_m[2] - truth_end.pos_ned_m[2]) < 0.5


def test_that_a_hint_of_another_simulation_is_dropped_and_the_sensors_decide():
    params = ParamTable()
    est = EkfEstimator(SitlConfig().home, params)
    est.start_in_air(100.0, 60.0)  # the stored flight was at sim time 100 s: this one is at 1 s
    _fly(est, params, 0.5)
    assert est.in_air is None and est.started_in_air  # started in the air on the baro's word, not the hint's


def test_that_the_tilt_is_taken_only_from_a_sample_near_one_g_and_slow_rates():
    assert tilt_usable((0.0, 0.0, -9.8), (0.0, 0.0, 0.1))
    assert not tilt_usable((0.0, 0.0, -1.0), (0.0, 0.0, 0.0))  # falling: no gravity in the specific force
    assert not tilt_usable((0.0, 0.0, -9.8), (0.0, 0.0, math.radians(20.0)))  # spinning
