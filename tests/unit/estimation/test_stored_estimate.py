"""The EKF started from a stored estimate (``estimation.stored``, issue 24 item 4): the freshness
rule, the record's checks, the carrying over the gap, and a filter seeded mid-flight that goes on
as the one it was taken from (no reset onto GPS), while a stale estimate starts the filter afresh.
The restart of a real controller in a landing is tests/integration/test_restart_estimate.py."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from mavreact.analysis.estimation_flight import PROGRAMME, cycled_programme, programme_motors
from mavreact.estimation.ekf import IP, IV
from mavreact.estimation.estimator import EkfEstimator
from mavreact.estimation.stored import (
    FRESH_S,
    GAP_ACCEL_SIGMA_M_S2,
    StoredEstimate,
    carried,
    fresh_gap_s,
)
from mavreact.vehicle.services.params import ParamTable
from mavreact.vehicle.simlink.sensors import gps_from_hil, imu_from_hil
from sitl.exchange import Exchange, SitlConfig
from sitl.geodesy import Home
from sitl.wire import Controls, HilGps, HilSensor, HilStateQuaternion, StateReader

ORIGIN = Home(47.397742, 8.545594, 488.0)


def _stored(t_us=10_000_000, vel=(1.0, -2.0, 0.5)) -> StoredEstimate:
    P = np.diag(np.arange(1.0, 17.0) * 0.01)
    P[0, 3] = P[3, 0] = 0.002
    return StoredEstimate(t_us, 1.7e9, (ORIGIN.lat_deg, ORIGIN.lon_deg, ORIGIN.alt_m), (1.0, 2.0, -10.0), vel,
                          (1.0, 0.0, 0.0, 0.0), (0.001, 0.0, 0.0), (0.0, 0.02, 0.0), 0.3, (0.21, 0.018, 0.43),
                          tuple(P[np.triu_indices(16)].tolist()))


def test_a_stored_estimate_is_fresh_for_one_second_of_sim_time_in_the_same_frame():
    s = _stored()
    assert fresh_gap_s(s, s.t_us, ORIGIN) == 0.0
    assert fresh_gap_s(s, s.t_us + 400_000, ORIGIN) == pytest.approx(0.4)
    assert fresh_gap_s(s, s.t_us + int(FRESH_S * 1e6), ORIGIN) == pytest.approx(FRESH_S)
    assert fresh_gap_s(s, s.t_us + int(FRESH_S * 1e6) + 1000, ORIGIN) is None  # stale
    assert fresh_gap_s(s, s.t_us - 1000, ORIGIN) is None  # sim time went back: another simulation
    assert fresh_gap_s(s, s.t_us, Home(ORIGIN.lat_deg + 1e-5, ORIGIN.lon_deg, ORIGIN.alt_m)) is None  # another frame
    assert fresh_gap_s(s, s.t_us, Home(ORIGIN.lat_deg, ORIGIN.lon_deg, ORIGIN.alt_m + 1.0)) is None


def test_the_record_round_trips_and_refuses_what_is_not_a_whole_estimate():
    s = _stored()
    assert StoredEstimate.from_json(s.to_json()) == s
    np.testing.assert_array_equal(s.covariance(), s.covariance().T)
    for bad in ({"version": 2}, {"pos_ned_m": [1.0, 2.0]}, {"vel_ned_m_s": [float("nan"), 0.0, 0.0]},
                {"q": [0.5, 0.0, 0.0, 0.0]}, {"cov_upper": list(s.cov_upper[:-1])}, {"baro_bias_m": float("inf")}):
        with pytest.raises((ValueError, KeyError, TypeError)):
            StoredEstimate.from_json({**s.to_json(), **bad})


def test_carrying_over_the_gap_moves_the_position_and_inflates_the_covariance():
    s = _stored()
    P0 = s.covariance()
    dt = 0.5
    pos, P = carried(s, dt)
    assert pos == pytest.approx((1.0 + 0.5, 2.0 - 1.0, -10.0 + 0.25))
    a = GAP_ACCEL_SIGMA_M_S2
    assert P[0, 0] == pytest.approx(P0[0, 0] + 2 * dt * P0[0, 3] + dt * dt * P0[3, 3] + (0.5 * a * dt * dt) ** 2)
    assert P[IV, IV] == pytest.approx(P0[IV, IV] + (a * dt) ** 2)
    assert np.all(np.diag(P) >= np.diag(P0))
    np.testing.assert_allclose(P, P.T)
    assert carried(s, 0.0)[0] == s.pos_ned_m


def _fly(seconds: float, seed: int = 5):
    """Estimator A flying the estimation programme on the simulator; yields (exchange, messages)."""
    ex = Exchange(SitlConfig(sensors="realistic", seed=seed, speed=None))
    params = ParamTable()
    a = EkfEstimator(ex.config.home, params)
    reader = StateReader()
    legs = cycled_programme(seconds + 60.0)
    assert PROGRAMME[1].t_s >= 12.0
    return ex, params, a, reader, legs


def _step(ex, params, est_list, reader, legs):
    state = None
    for m in reader.feed(ex.frames):
        kind = m.__class__
        for i, est in enumerate(est_list):
            if kind is HilSensor:
                est.on_imu(imu_from_hil(m))
            elif kind is HilGps:
                est.on_gps(gps_from_hil(m))
            elif kind is HilStateQuaternion:
                s = est.update(m)
                if i == 0:
                    state = s
    motors = programme_motors(legs, ex.time_usec * 1e-6, state, params.gains, params.mixer_geometry, params.mass_kg)
    ex.answer(Controls(ex.time_usec, motors, 0, 1))


def test_a_filter_seeded_from_a_fresh_estimate_goes_on_as_the_one_it_was_taken_from():
    ex, params, a, reader, legs = _fly(60.0)
    while ex.time_usec < 40_000_000:  # in the programme's flight, GPS fused for a while
        _step(ex, params, [a], reader, legs)
    assert a.health.gps_fusing and -a.ekf.p[2] > 1.0
    stored = StoredEstimate.from_json(a.stored_estimate(0.0).to_json())  # through the file's form
    b = EkfEstimator(ex.config.home, params)
    b.start_in_air(stored.t_us * 1e-6, 60.0)  # as Persistence.restore: the in-air hint, then the estimate
    b.start_from_stored(stored)
    c = EkfEstimator(ex.config.home, params)  # the start without it: reset onto the first fix
    c.start_in_air(stored.t_us * 1e-6, 60.0)
    worst = jump = 0.0
    fused_before = None
    while ex.time_usec < 50_000_000:
        _step(ex, params, [a, b, c], reader, legs)
        if b.ekf is not None:
            fused_before = fused_before or b._last_gps_fused_us
            worst = max(worst, math.dist(a.ekf.p, b.ekf.p))
        if c.ekf is not None:
            jump = max(jump, math.dist(a.ekf.p[:2], c.ekf.p[:2]))
    assert b.started_from_store and b.started_in_air and not c.started_from_store
    assert b.resets == 0 and b.height_resets == 0  # never reset onto a measurement
    assert b.health.gps_fusing and b._last_gps_fused_us > fused_before + 9_000_000  # GPS fused through the gates
    assert worst < 0.01, f"the seeded filter went {worst:.3f} m from the one it was taken from"
    assert jump > 0.5  # seed 5: 1.0 m sideways, the GPS wander the flying filter had smoothed
    sa, sb = a.sigmas(), b.sigmas()
    assert sb["pos"] == pytest.approx(sa["pos"], rel=0.2)  # its covariance converged back to the same


def test_a_stale_estimate_starts_the_filter_afresh():
    ex, params, a, reader, legs = _fly(40.0)
    while ex.time_usec < 30_000_000:
        _step(ex, params, [a], reader, legs)
    stored = a.stored_estimate(0.0)
    while ex.time_usec < stored.t_us + int((FRESH_S + 0.5) * 1e6):  # the restart came too late
        _step(ex, params, [a], reader, legs)
    b = EkfEstimator(ex.config.home, params)
    b.start_in_air(stored.t_us * 1e-6, 60.0)
    b.start_from_stored(dataclasses.replace(stored))
    while b.ekf is None:
        _step(ex, params, [a, b], reader, legs)
    assert b.started_in_air and not b.started_from_store  # the in-air start from the first samples and fix
    assert b.ekf.P[IP, IP] != pytest.approx(stored.covariance()[IP, IP])
