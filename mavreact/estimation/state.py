"""The vehicle state the controller flies on, from the sim link's ``HIL_STATE_QUATERNION``.

The controller sees the vehicle only through MAVLink: ground truth arrives as degE7 / mm /
cm/s integers and is converted here (through ``codec``) to SI NED around the local origin.
Optional seeded band-limited white noise (paper case 2, ``mavreact.control.noise``) is added
to the 13 states the law uses.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from mavreact.protocol import codec
from sitl.geodesy import Home, geodetic_to_ecef, ned_to_geodetic


class VehicleState(NamedTuple):
    """One state sample, SI, NED/FRD, scalar-first body->NED quaternion."""

    time_usec: int
    pos_ned_m: tuple
    vel_ned_m_s: tuple
    q: tuple
    omega_b_rad_s: tuple
    lat_deg: float
    lon_deg: float
    alt_m: float

    @property
    def t_s(self) -> float:
        return self.time_usec * 1e-6


class LocalFrame:
    """Geodetic -> NED around ``origin``, with the origin's ECEF point and basis cached
    (the same maths as ``sitl.geodesy.geodetic_to_ned``, a few times faster)."""

    def __init__(self, origin: Home) -> None:
        self.origin = origin
        self._o = geodetic_to_ecef(origin.lat_deg, origin.lon_deg, origin.alt_m)
        lat, lon = math.radians(origin.lat_deg), math.radians(origin.lon_deg)
        sl, cl, so, co = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
        self._north = (-sl * co, -sl * so, cl)
        self._east = (-so, co, 0.0)

    def to_ned(self, lat_deg: float, lon_deg: float, alt_m: float) -> tuple:
        px, py, pz = geodetic_to_ecef(lat_deg, lon_deg, self.origin.alt_m)
        ox, oy, oz = self._o
        dx, dy, dz = px - ox, py - oy, pz - oz
        n, e = self._north, self._east
        return (n[0] * dx + n[1] * dy + n[2] * dz, e[0] * dx + e[1] * dy + e[2] * dz, self.origin.alt_m - alt_m)

    def to_geodetic(self, pos_ned_m) -> tuple:
        return ned_to_geodetic(pos_ned_m[0], pos_ned_m[1], pos_ned_m[2], self.origin)


def state_from_hil(msg, frame: LocalFrame) -> VehicleState:
    """``HIL_STATE_QUATERNION`` -> VehicleState (quaternion renormalised)."""
    qw, qx, qy, qz = msg.attitude_quaternion
    n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    if not (n > 0.0 and math.isfinite(n)):
        raise ValueError("HIL_STATE_QUATERNION has a degenerate quaternion")
    inv = 1.0 / n
    lat, lon, alt = codec.e7_to_deg(msg.lat), codec.e7_to_deg(msg.lon), codec.mm_to_m(msg.alt)
    return VehicleState(
        int(msg.time_usec),
        frame.to_ned(lat, lon, alt),
        (codec.cm_s_to_m_s(msg.vx), codec.cm_s_to_m_s(msg.vy), codec.cm_s_to_m_s(msg.vz)),
        (qw * inv, qx * inv, qy * inv, qz * inv),
        (float(msg.rollspeed), float(msg.pitchspeed), float(msg.yawspeed)),
        lat, lon, alt,
    )


MAV_FRAME_LOCAL_NED = 1
ODOMETRY_AGREEMENT_M = 0.05  # an ODOMETRY this far from the geodetic fix is in another frame: ignored


def refine_with_odometry(state: VehicleState, odom) -> VehicleState | None:
    """The state with ODOMETRY's float32 local NED position and velocity (the simulator's
    ``--odometry``), which HIL_STATE_QUATERNION's integers quantise to ~1 cm and 1 cm/s. None
    when the ODOMETRY is of another time, frame or origin (it must agree with the fix)."""
    if (odom.time_usec != state.time_usec or odom.frame_id != MAV_FRAME_LOCAL_NED
            or odom.child_frame_id != MAV_FRAME_LOCAL_NED):
        return None
    pos = (float(odom.x), float(odom.y), float(odom.z))
    vel = (float(odom.vx), float(odom.vy), float(odom.vz))
    if not all(math.isfinite(v) for v in pos + vel):
        return None
    if max(abs(a - b) for a, b in zip(pos, state.pos_ned_m)) > ODOMETRY_AGREEMENT_M:
        return None
    return state._replace(pos_ned_m=pos, vel_ned_m_s=vel)


class Estimator:
    """Truth (+ optional noise) -> the state the law sees.

    ``noise`` is an object with ``at(t_s) -> 13 floats`` (``BandLimitedWhiteNoise``) or None.
    ``last`` is the latest noise-free state, ``estimate`` the one the law used.
    """

    kind = "truth"
    reads_sensors = False  # on_imu / on_gps do nothing: the vehicle need not decode samples for it
    health = None  # the EKF's health (mavreact.estimation.health); the truth has none to report

    def __init__(self, origin: Home, noise=None) -> None:
        self.frame = LocalFrame(origin)
        self.noise = noise
        self.last: VehicleState | None = None
        self.estimate: VehicleState | None = None

    def on_imu(self, sample) -> None:
        """The truth estimator reads no sensor (the EKF's ``EkfEstimator`` does)."""

    def on_gps(self, sample) -> None:
        """The truth estimator reads no sensor."""

    def truth(self) -> VehicleState | None:
        return self.last

    def catch_up(self) -> None:
        """Work left for after the controls are out (the EKF's covariance); the truth has none."""

    def update(self, msg, odometry=None) -> VehicleState:
        """The state of one HIL_STATE_QUATERNION (refined by the ODOMETRY of the same exchange)."""
        truth = state_from_hil(msg, self.frame)
        if odometry is not None:
            truth = refine_with_odometry(truth, odometry) or truth
        self.last = truth
        est = truth
        if self.noise is not None:
            from mavreact.control.noise import add_state_noise
            x = (*truth.pos_ned_m, *truth.q, *truth.vel_ned_m_s, *truth.omega_b_rad_s)
            y = add_state_noise(x, self.noise.at(truth.t_s))
            est = truth._replace(pos_ned_m=y[0:3], q=y[3:7], vel_ned_m_s=y[7:10], omega_b_rad_s=y[10:13])
        self.estimate = est
        return est


def make_noise(psd: float, seed: int, sample_time_s: float):
    """A seeded case 2 noise source (None when ``psd`` is 0)."""
    if psd <= 0.0:
        return None
    from mavreact.control.noise import BandLimitedWhiteNoise
    return BandLimitedWhiteNoise(psd, sample_time_s=sample_time_s, seed=seed)
