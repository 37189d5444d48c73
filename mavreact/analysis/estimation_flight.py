"""A seeded flight in one process on the EKF, for the estimator's consistency checks and figures.

The simulator's lockstep exchange (``sitl.exchange.Exchange``, realistic sensors) and the
controller's codec and estimator (``sitl.wire.StateReader``, ``EkfEstimator``) meet without
sockets: the same frames, the same decoding, the same filter as the two processes, one step at a
time. The reactive law flies a fixed programme of set-points and headings on the estimate; the
errors of the estimate are taken against the simulator's exact (float) state, and the normalised
estimation error squared (NEES) over position, velocity and attitude uses the filter's own
covariance.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from mavreact.control.law import Reference, reactive_control
from mavreact.control.mixer import mix
from mavreact.estimation.estimator import EkfEstimator
from mavreact.vehicle.services.params import ParamTable
from mavreact.vehicle.simlink.sensors import gps_from_hil, imu_from_hil
from sitl.exchange import Exchange, SitlConfig
from sitl.wire import Controls, HilGps, HilSensor, HilStateQuaternion, StateReader

NEES_DOF = 9  # position, velocity, attitude error


class Leg(NamedTuple):
    t_s: float  # from this sim time on
    pos_ned_m: tuple
    yaw_deg: float | None


# on the ground until the GPS has been healthy 10 s, then a climb, legs and turns, and a descent
PROGRAMME = (
    Leg(0.0, None, None),
    Leg(12.0, (0.0, 0.0, -5.0), 0.0),
    Leg(20.0, (8.0, 0.0, -6.0), 90.0),
    Leg(30.0, (8.0, 8.0, -8.0), 180.0),
    Leg(40.0, (0.0, 8.0, -6.0), -90.0),
    Leg(50.0, (0.0, 0.0, -4.0), 0.0),
)


class FlightErrors(NamedTuple):
    t_s: np.ndarray
    att_err_deg: np.ndarray
    vel_err_m_s: np.ndarray
    pos_err_m: np.ndarray  # horizontal
    nees: np.ndarray

    @property
    def att_rms_deg(self) -> float:
        return float(np.sqrt(np.mean(self.att_err_deg ** 2)))

    @property
    def vel_rms_m_s(self) -> float:
        return float(np.sqrt(np.mean(self.vel_err_m_s ** 2)))

    @property
    def pos_rms_m(self) -> float:
        return float(np.sqrt(np.mean(self.pos_err_m ** 2)))


def attitude_error_rad(q_est, q_true) -> tuple:
    """``Log(q_est* ⊗ q_true)``: the body-frame rotation vector taking the estimate to the truth."""
    w1, x1, y1, z1 = q_est
    w2, x2, y2, z2 = q_true
    w = w1 * w2 + x1 * x2 + y1 * y2 + z1 * z2
    x = w1 * x2 - x1 * w2 - y1 * z2 + z1 * y2
    y = w1 * y2 + x1 * z2 - y1 * w2 - z1 * x2
    z = w1 * z2 - x1 * y2 + y1 * x2 - z1 * w2
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    n = math.sqrt(x * x + y * y + z * z)
    if n < 1e-12:
        return (2.0 * x, 2.0 * y, 2.0 * z)
    a = 2.0 * math.atan2(n, w) / n
    return (x * a, y * a, z * a)


def _reference(leg: Leg) -> Reference | None:
    if leg.pos_ned_m is None:
        return None
    h = None if leg.yaw_deg is None else (math.cos(math.radians(leg.yaw_deg)), math.sin(math.radians(leg.yaw_deg)))
    return Reference(leg.pos_ned_m, heading_ned=h)


def feed_estimator(est: EkfEstimator, reader: StateReader, frames: bytes, swap_gyro_xy: bool = False):
    """One exchange's frames into the estimator, as the controller feeds it; the state it gives
    (None when the frames hold no HIL_STATE_QUATERNION). ``swap_gyro_xy`` exchanges the gyro's x
    and y axes (a mounting error the consistency check must catch)."""
    state = None
    for m in reader.feed(frames):
        kind = m.__class__
        if kind is HilSensor:
            if swap_gyro_xy:
                m = m._replace(xgyro=m.ygyro, ygyro=m.xgyro)
            est.on_imu(imu_from_hil(m))
        elif kind is HilGps:
            est.on_gps(gps_from_hil(m))
        elif kind is HilStateQuaternion:
            state = est.update(m)
    return state


def programme_motors(legs: list, t_s: float, state, gains, geo, mass: float) -> tuple:
    """The rotor commands of the reactive law flying ``legs`` (consumed as sim time ``t_s``
    passes) from the estimated ``state``; zero before there is a state or a target."""
    while len(legs) > 1 and t_s >= legs[1].t_s:
        legs.pop(0)
    ref = _reference(legs[0])
    motors = (0.0, 0.0, 0.0, 0.0)
    if state is not None and ref is not None:
        out = reactive_control(state.pos_ned_m, state.vel_ned_m_s, state.q, state.omega_b_rad_s, ref, gains, mass)
        motors = mix(out[0], out[1], out[2], out[3], geo)
        if not math.isfinite(sum(motors)):
            motors = (0.0, 0.0, 0.0, 0.0)
    return motors


def fly(duration_s: float = 60.0, seed: int = 0, params: ParamTable | None = None, use_bias_states: bool = True,
        swap_gyro_xy: bool = False, airframe=None, record_every: int = 25) -> FlightErrors:
    """Fly ``PROGRAMME`` for ``duration_s`` of sim time on the EKF; the estimate's errors every
    ``record_every`` exchanges once the filter runs. ``swap_gyro_xy`` feeds the filter the gyro's
    x and y axes exchanged (a mounting error the consistency check must catch)."""
    kw = {"airframe": airframe} if airframe is not None else {}
    ex = Exchange(SitlConfig(sensors="realistic", seed=seed, speed=None, **kw))
    params = params if params is not None else ParamTable()
    est = EkfEstimator(ex.config.home, params, use_bias_states=use_bias_states)
    reader = StateReader()
    gains, geo, mass = params.gains, params.mixer_geometry, params.mass_kg
    legs = list(PROGRAMME)
    rows = []
    n_steps = int(round(duration_s * 1e6 / ex.period_us))
    for k in range(n_steps):
        state = feed_estimator(est, reader, ex.frames, swap_gyro_xy)
        t_s = ex.time_usec * 1e-6
        motors = programme_motors(legs, t_s, state, gains, geo, mass)
        if state is not None and k % record_every == 0:
            rows.append(_errors(t_s, ex.x, est))
        ex.answer(Controls(ex.time_usec, motors, 0, 1))
    a = np.array(rows) if rows else np.zeros((0, 5))
    return FlightErrors(a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4])


def _errors(t_s: float, x, est: EkfEstimator) -> tuple:
    ekf = est.ekf
    dp = [x[i] - ekf.p[i] for i in range(3)]
    dv = [x[7 + i] - ekf.v[i] for i in range(3)]
    dth = attitude_error_rad(ekf.q, (x[3], x[4], x[5], x[6]))
    e = np.array(dp + dv + list(dth))
    P = ekf.P[:NEES_DOF, :NEES_DOF]
    nees = float(e @ np.linalg.solve(P, e))
    return (t_s, math.degrees(math.sqrt(sum(v * v for v in dth))), math.sqrt(sum(v * v for v in dv)),
            math.hypot(dp[0], dp[1]), nees)


def cycled_programme(duration_s: float, period_s: float = 60.0) -> list:
    """``PROGRAMME`` flown again and again: the ground wait once, then its legs every ``period_s``."""
    legs = [PROGRAMME[0]]
    k = 0
    while k * period_s < duration_s:
        legs.extend(Leg(leg.t_s + k * period_s, leg.pos_ned_m, leg.yaw_deg) for leg in PROGRAMME[1:])
        k += 1
    return legs


def bad_vertical_accel_alarms(duration_s: float, seed: int = 0, flying: bool = True) -> list:
    """Sim times (s) at which the EKF raises its bad vertical accelerometer flag in a seeded run
    with no fault: ``flying``, the programme cycled (``cycled_programme``); else on the ground,
    motors off. Every one is a false alarm."""
    ex = Exchange(SitlConfig(sensors="realistic", seed=seed, speed=None))
    params = ParamTable()
    est = EkfEstimator(ex.config.home, params)
    reader = StateReader()
    gains, geo, mass = params.gains, params.mixer_geometry, params.mass_kg
    legs = cycled_programme(duration_s) if flying else [PROGRAMME[0]]
    alarms, was = [], False
    for _ in range(int(round(duration_s * 1e6 / ex.period_us))):
        state = feed_estimator(est, reader, ex.frames)
        t_s = ex.time_usec * 1e-6
        ex.answer(Controls(ex.time_usec, programme_motors(legs, t_s, state, gains, geo, mass), 0, 1))
        bad = est.health.bad_acc_vertical
        if bad and not was:
            alarms.append(t_s)
        was = bad
    return alarms
