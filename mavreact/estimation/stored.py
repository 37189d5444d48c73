"""The EKF's estimate as the vehicle's storage keeps it (``estimate.json``), and the filter started
from it after a restart in the air.

A controller killed in flight and restarted (``mavreact up`` restarts it) starts its filter in the
air (``in_air``): from its first samples and the first GPS fix, its horizontal position *reset*
onto that fix. The fix wanders (a correlated error, ``EKF2_GPS_P_TAU``) and the filter that was
flying had smoothed it, so the reset jumps the estimate by their difference: 1.76 m sideways in
the fault campaign of issue 24, in a landing. So the vehicle stores its estimate as it flies
(``Persistence``, every ``SAVE_SIM_S`` of sim time at most every ``SAVE_MIN_WALL_S`` of wall
time): the nominal state (position, velocity, attitude quaternion, gyro and accelerometer biases,
baro offset), the full 16x16 covariance (its upper triangle), the magnetic field the heading
fusion uses, the local frame's origin, and the sim time and wall time it was taken at. A
restarted filter whose first IMU sample is at most ``FRESH_S`` of sim time after the stored one
(``fresh_gap_s``) starts from it, carried over the gap (``carried``: the position moved on at the
stored velocity, the covariance propagated and inflated by an unknown acceleration and rate over
the gap), so the first fixes are fused through the innovation gates rather than reset onto.
Stale, of another simulation or frame, or absent: the filter starts afresh as before.

This is ours, not PX4's: EKF2 keeps no estimate across a restart (every start of the filter
initialises it from the sensors, ``Ekf::initialiseFilter``; what an autopilot keeps across a
reboot is parameters and calibration), and a PX4 autopilot is not restarted in the air the way a
supervised controller process is here.

**The freshness bound, ``FRESH_S`` = 1 s of sim time.** In lockstep the simulator waits while the
controller is down, so the gap is the flight between the last save and the kill (0.2 s of sim
time at most at speeds up to 4, ``SAVE_SIM_S``/``SAVE_MIN_WALL_S``). Over a gap ``dt`` the
unknown acceleration ``GAP_ACCEL_SIGMA_M_S2`` (2 m/s², a manoeuvring multicopter's) moves the
vehicle by ``a dt² / 2`` about the stored velocity's prediction: 4 cm at 0.2 s, 1 m at 1 s, which
is already the size of the jump avoided (the GPS position noise floor ``EKF2_GPS_P_NOISE`` is
0.5 m and the fix's wander is of the order of a metre). Older than that, the stored estimate is
no better than the fix, and the usual start (reset onto it) is as good.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from sitl.units import DEG_E7_PER_DEG

from .ekf import IP, ITH, IV, N_STATES

VERSION = 1
FRESH_S = 1.0  # sim s: a stored estimate at most this much older than the first sample seeds the filter
SAVE_SIM_S = 0.2  # the estimate is stored every this much sim time while armed,
SAVE_MIN_WALL_S = 0.05  # but not more often than this in wall time (at --speed max)
GAP_ACCEL_SIGMA_M_S2 = 2.0  # the unknown acceleration over the gap (the vehicle flew on between save and kill)
GAP_RATE_SIGMA_RAD_S = 0.3  # the unknown rotation rate over the gap
ORIGIN_TOL_DEG = 1.0 / DEG_E7_PER_DEG  # the stored local frame's origin must be this one (one degE7, about 1 cm)
ORIGIN_TOL_M = 0.01
_TRIU = np.triu_indices(N_STATES)


@dataclasses.dataclass(frozen=True)
class StoredEstimate:
    """What ``estimate.json`` holds (see the module doc); tuples of floats, SI, NED/FRD."""

    t_us: int  # sim time of the nominal state (the last IMU sample integrated)
    wall_s: float  # time.time() when taken
    origin: tuple  # (lat_deg, lon_deg, alt_m) of the local frame
    pos_ned_m: tuple
    vel_ned_m_s: tuple
    q: tuple  # body->NED, scalar first
    gyro_bias: tuple
    accel_bias: tuple
    baro_bias_m: float
    mag_ned: tuple  # the field the heading fusion's Jacobian uses (as aligned)
    cov_upper: tuple  # the covariance's upper triangle, row by row (136 floats)

    def covariance(self) -> np.ndarray:
        P = np.zeros((N_STATES, N_STATES))
        P[_TRIU] = self.cov_upper
        return P + np.triu(P, 1).T

    def to_json(self) -> dict:
        """The fields as they are (tuples of floats already: no ``dataclasses.asdict`` deep copy of
        the 170 floats, 3 µs where that took 370; stored five times a second of sim time for every
        armed vehicle of a fleet, in its control loop) and the version."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["version"] = VERSION
        return d

    @classmethod
    def from_json(cls, d: dict) -> StoredEstimate:
        """Raises ``ValueError`` / ``KeyError`` / ``TypeError`` on anything but a whole, finite estimate."""
        if d.get("version") != VERSION:
            raise ValueError(f"version {d.get('version')!r}, expected {VERSION}")

        def vec(name, n):
            v = tuple(float(x) for x in d[name])
            if len(v) != n or not all(math.isfinite(x) for x in v):
                raise ValueError(f"{name}: {n} finite numbers expected")
            return v
        s = cls(int(d["t_us"]), float(d["wall_s"]), vec("origin", 3), vec("pos_ned_m", 3), vec("vel_ned_m_s", 3),
                vec("q", 4), vec("gyro_bias", 3), vec("accel_bias", 3), float(d["baro_bias_m"]), vec("mag_ned", 3),
                vec("cov_upper", len(_TRIU[0])))
        if not math.isfinite(s.baro_bias_m) or abs(math.sqrt(sum(x * x for x in s.q)) - 1.0) > 1e-3:
            raise ValueError("not a unit quaternion or a finite baro offset")
        if min(np.diag(s.covariance())) < 0.0:
            raise ValueError("a negative variance")
        return s


def of_filter(est, wall_s: float) -> StoredEstimate | None:
    """The running ``EkfEstimator``'s estimate (None while it is not running or not finite)."""
    ekf = est.ekf
    if ekf is None or est._last_imu_us is None or est._mag_ned is None:
        return None
    P = ekf.P
    o = est.origin
    s = StoredEstimate(int(est._last_imu_us), float(wall_s), (o.lat_deg, o.lon_deg, o.alt_m), tuple(ekf.p),
                       tuple(ekf.v), tuple(ekf.q), tuple(ekf.bg), tuple(ekf.ba), float(ekf.bb), tuple(est._mag_ned),
                       tuple(float(f"{x:.9g}") for x in P[_TRIU].tolist()))
    flat = s.pos_ned_m + s.vel_ned_m_s + s.q + s.gyro_bias + s.accel_bias + (s.baro_bias_m,) + s.cov_upper
    return s if all(math.isfinite(x) for x in flat) else None


def fresh_gap_s(stored: StoredEstimate, t_us: int, origin) -> float | None:
    """The sim time (s) from the stored estimate to ``t_us`` if the estimate may seed a filter
    starting then (``0 <= gap <= FRESH_S`` and the same local frame), else None."""
    gap = (t_us - stored.t_us) * 1e-6
    if not 0.0 <= gap <= FRESH_S:
        return None
    lat, lon, alt = stored.origin
    if abs(lat - origin.lat_deg) > ORIGIN_TOL_DEG or abs(lon - origin.lon_deg) > ORIGIN_TOL_DEG \
            or abs(alt - origin.alt_m) > ORIGIN_TOL_M:
        return None
    return gap


def carried(stored: StoredEstimate, gap_s: float) -> tuple:
    """(pos_ned_m, P) of the stored estimate carried over ``gap_s``: the position moved at the
    stored velocity, ``P <- F P F^T`` with the position rows ``[I, I dt]``, plus the unknown
    acceleration's ``(a dt²/2)²`` on the position, ``(a dt)²`` on the velocity and the unknown
    rate's ``(w dt)²`` on the attitude (``GAP_*``)."""
    dt = gap_s
    p, v = stored.pos_ned_m, stored.vel_ned_m_s
    pos = (p[0] + v[0] * dt, p[1] + v[1] * dt, p[2] + v[2] * dt)
    P = stored.covariance()
    F = np.eye(N_STATES)
    F[IP:IP + 3, IV:IV + 3] = np.eye(3) * dt
    P = F @ P @ F.T
    a, w = GAP_ACCEL_SIGMA_M_S2, GAP_RATE_SIGMA_RAD_S
    for i in range(3):
        P[IP + i, IP + i] += (0.5 * a * dt * dt) ** 2
        P[IV + i, IV + i] += (a * dt) ** 2
        P[ITH + i, ITH + i] += (w * dt) ** 2
    return pos, 0.5 * (P + P.T)
