"""Starting the EKF in the air: a controller restarted under a flying vehicle.

On the ground the filter aligns on 1 s of samples at rest (``EkfEstimator._aligning``). A
controller restarted in flight cannot wait for rest: with its motors off for that second the
vehicle falls. So, when the vehicle's storage says it was armed and in the air
(``Persistence.restore``), or, with no storage, when its first baro reading is more than
``IN_AIR_BARO_HEIGHT_M`` above the origin (``flying_by_baro``: a hover is "at rest" to the
ground alignment too), the filter starts from its first samples instead, as PX4's EKF2
does (``Ekf::initialiseFilter`` / ``initialiseTilt``: the tilt from the accelerometer's
specific force, accepted while its norm is within 0.8-1.2 g and the rates below 15 deg/s,
without a stillness window; the horizontal position and velocity are reset to GNSS when its
fusion starts, and the height to the baro):

- **tilt** from the mean specific force of the first usable samples (at least ``MIN_SAMPLES``,
  as PX4 low-pass filters it; in a hover or a steady leg it is gravity's, the error being the
  vehicle's acceleration / g, hence the wide attitude variance), **heading** from the mean
  magnetometer reading levelled by that tilt;
- **position and velocity** from the first GPS fix that passes EKF2's per-fix checks (the flight
  was fusing GPS before the restart, so the 10 s GPS health wait of a ground start is not
  repeated: dead-reckoning 10 s in the air would be worse), **height** from the baro;
- the biases start at zero with their switch-on variances (the restarted process lost them).

Until both the samples and the fix are in, the vehicle holds hover thrust (``hover_motors``):
one GPS period at most (0.1 s at 10 Hz).
"""
from __future__ import annotations

import math

from mavreact.control.law import WORLD_GRAVITY_M_S2

from .ekf import mag_heading, quat_from_euler, tilt_from_accel

TILT_ACC_MIN, TILT_ACC_MAX = 0.8 * WORLD_GRAVITY_M_S2, 1.2 * WORLD_GRAVITY_M_S2  # PX4 Ekf::initialiseTilt
TILT_GYRO_MAX_RAD_S = math.radians(15.0)
MIN_SAMPLES = 10  # 40 ms of IMU at 250 Hz: a single sample's noise is a degree of tilt
TILT_SIGMA_RAD = 0.1  # EKF2_ANGERR_INIT-like: the specific force is not gravity in flight
HEADING_SIGMA_RAD = 0.1
GYRO_BIAS_SIGMA_RAD_S = 0.01
ACCEL_BIAS_SIGMA_M_S2 = 0.2
BARO_BIAS_SIGMA_M = 0.5
# A first baro reading this far above the origin (the ground the simulation starts on) is a
# vehicle in the air: ten times the baro's noise (0.1 m) and twice the autopilot's take-over
# height on the truth (TAKEOVER_HEIGHT_M). A baro reading a metre high on the ground would be
# taken over as a flight and held at that height; sitl's baro drift lowers the reading, never raises it.
IN_AIR_BARO_HEIGHT_M = 1.0
CUE_WINDOW_S = 5.0  # sim time the sensor cue's samples may take to come in


def flying_by_baro(baro_alt_amsl_m: float, origin_alt_amsl_m: float) -> bool:
    """Whether a first baro reading says the vehicle is in the air (no storage to say so)."""
    return baro_alt_amsl_m - origin_alt_amsl_m > IN_AIR_BARO_HEIGHT_M


def tilt_usable(acc_frd_m_s2, gyro_frd_rad_s) -> bool:
    """PX4's test of a sample the tilt can be taken from (no stillness window)."""
    a = math.sqrt(sum(v * v for v in acc_frd_m_s2))
    w = math.sqrt(sum(v * v for v in gyro_frd_rad_s))
    return TILT_ACC_MIN <= a <= TILT_ACC_MAX and w <= TILT_GYRO_MAX_RAD_S


class InAirStart:
    """The hint that the vehicle is flying, and the samples gathered until the filter starts.

    The hint holds for samples stamped within ``[after_us, after_us + window_us]`` (the sim time
    of the stored flight and the resume window): a later or earlier first sample is another
    simulation, which aligns on the ground as usual.
    """

    def __init__(self, after_us: int, window_us: int) -> None:
        self.after_us = after_us
        self.window_us = window_us
        self._sums = [0.0] * 7  # accelerometer, magnetometer, baro summed over the usable samples
        self._n = 0
        self._t_us = 0
        self.fix = None  # (t_us, pos_ned_m, vel_ned_m_s, eph_m, epv_m) of the latest usable fix

    def applies(self, t_us: int) -> bool:
        return self.after_us <= t_us <= self.after_us + self.window_us

    def add(self, t_us: int, acc, gyro, mag, baro_alt_m: float) -> None:
        """One HIL_SENSOR sample; an unusable one (``tilt_usable``) starts the mean again."""
        if not tilt_usable(acc, gyro):
            self._sums, self._n = [0.0] * 7, 0
            return
        s = self._sums
        for k, v in enumerate((*acc, *mag, baro_alt_m)):
            s[k] += v
        self._n += 1
        self._t_us = t_us

    @property
    def sample(self):
        """(t_us, mean acc, mean mag, mean baro_alt_m) once ``MIN_SAMPLES`` are in, else None."""
        if self._n < MIN_SAMPLES:
            return None
        m = [v / self._n for v in self._sums]
        return self._t_us, tuple(m[0:3]), tuple(m[3:6]), m[6]

    def ready(self) -> bool:
        return self.sample is not None and self.fix is not None


def initial_state(sample, fix, origin_alt_m: float, cfg):
    """(pos_ned_m, vel_ned_m_s, q, p0_diag, mag_frd) of a filter started in the air from the mean
    IMU/magnetometer/baro sample (``InAirStart.sample``) and one GPS fix (see the module doc)."""
    t_us, acc, mag, baro_alt_m = sample
    t_fix_us, pos, vel, eph, epv = fix
    dt = (t_us - t_fix_us) * 1e-6  # the fix carried to the sample's time
    pos = (pos[0] + vel[0] * dt, pos[1] + vel[1] * dt)
    roll, pitch = tilt_from_accel(acc)
    yaw = mag_heading(mag, roll, pitch, cfg.declination_rad)
    q = quat_from_euler(roll, pitch, yaw)
    pos_d = origin_alt_m - baro_alt_m  # the baro puts the vehicle in the local frame, as on the ground
    sig_h = max(cfg.gps_p_noise, eph)
    sig_v = max(cfg.baro_noise, 0.1)
    sig_vel = cfg.gps_v_noise
    p0 = ([sig_h, sig_h, sig_v] + [sig_vel] * 3 + [TILT_SIGMA_RAD, TILT_SIGMA_RAD, HEADING_SIGMA_RAD]
          + [GYRO_BIAS_SIGMA_RAD_S] * 3 + [ACCEL_BIAS_SIGMA_M_S2] * 3 + [BARO_BIAS_SIGMA_M])
    return (pos[0], pos[1], pos_d), tuple(vel), q, [s * s for s in p0], mag


def hover_motors(params) -> tuple:
    """Motor commands of the hover thrust with no torque (the wait for the first GPS fix)."""
    from mavreact.control.mixer import mix
    return mix(params.mass_kg * WORLD_GRAVITY_M_S2, 0.0, 0.0, 0.0, params.mixer_geometry)
