"""What the simulated sensors read, as pure functions of the state (SI units, FRD body, NED).

- Accelerometer: the specific force ``f_b = R(q)^T (a_ned - g e3)`` (what an IMU measures:
  ``[0, 0, -g]`` level at rest, ``0`` in free fall), with ``a_ned`` the kinematic
  acceleration of the state under the rotor thrust and the ground's reaction.
- Gyroscope: the body rates.
- Magnetometer: a constant NED field (Zurich, approximately the WMM values) rotated into
  the body frame.
- Barometer: the International Standard Atmosphere (troposphere) at the vehicle's altitude
  above mean sea level, taken as geopotential altitude (0.3 hPa off the geometric tables at
  5 km, nothing at a quadrotor's heights).
- Optional seeded white noise (``SensorNoise``): same seed, same readings.

MAVLink's integer scalings are not applied here (``sitl.wire`` does that).
"""
from __future__ import annotations

import random
from typing import NamedTuple

from .geodesy import metres_per_degree  # noqa: F401  (re-exported: the simulator's GPS noise uses it)

# Earth's field at PX4's Zurich home, gauss, NED (declination ~5 deg east, inclination ~64 deg).
MAG_FIELD_NED_GAUSS = (0.21, 0.018, 0.43)

# ISA troposphere.
ISA_P0_PA = 101325.0
ISA_T0_K = 288.15
ISA_LAPSE_K_M = 0.0065
ISA_G0_M_S2 = 9.80665
ISA_R_J_KG_K = 287.05287
ISA_EXPONENT = ISA_G0_M_S2 / (ISA_R_J_KG_K * ISA_LAPSE_K_M)  # 5.2559
KELVIN_0C = 273.15


class ImuSample(NamedTuple):
    """One ``HIL_SENSOR`` worth of readings."""

    acc_frd_m_s2: tuple
    gyro_frd_rad_s: tuple
    mag_frd_gauss: tuple
    abs_pressure_hpa: float
    pressure_alt_m: float
    temperature_c: float


class GpsSample(NamedTuple):
    """One ``HIL_GPS`` worth of readings (before the codec's integer scaling)."""

    lat_deg: float
    lon_deg: float
    alt_m: float
    vel_ned_m_s: tuple


def ned_to_frd(q, v) -> tuple:
    """``q* ⊗ v ⊗ q``: a NED vector expressed in the body frame (``q`` unit, body->NED)."""
    w, x, y, z = q[0], -q[1], -q[2], -q[3]  # the conjugate
    vx, vy, vz = v
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (vx + w * tx + (y * tz - z * ty),
            vy + w * ty + (z * tx - x * tz),
            vz + w * tz + (x * ty - y * tx))


def acceleration_ned(x, thrust_n: float, mass_kg: float, g_m_s2: float) -> tuple:
    """Kinematic acceleration (m/s², NED) of state ``x`` under collective thrust ``thrust_n``.

    In the air: eq. (7), ``g e3 - R e3 T / m``. On the ground (``pz >= 0``) while the net
    force presses the vehicle into it, the ground's reaction holds it: zero acceleration
    (``sitl.integrator.ground_contact`` keeps it at rest there).
    """
    qw, qx, qy, qz = x[3], x[4], x[5], x[6]
    a = thrust_n / mass_kg
    an = -a * (2.0 * (qx * qz + qw * qy))
    ae = -a * (2.0 * (qy * qz - qw * qx))
    ad = g_m_s2 - a * (1.0 - 2.0 * (qx * qx + qy * qy))
    if x[2] >= 0.0 and ad >= 0.0:
        return (0.0, 0.0, 0.0)
    return (an, ae, ad)


def specific_force_frd(q, acc_ned_m_s2, g_m_s2: float) -> tuple:
    """Accelerometer reading (m/s², FRD): ``R^T (a - g e3)``."""
    return ned_to_frd(q, (acc_ned_m_s2[0], acc_ned_m_s2[1], acc_ned_m_s2[2] - g_m_s2))


def magnetic_field_frd(q, field_ned_gauss=MAG_FIELD_NED_GAUSS) -> tuple:
    """Magnetometer reading (gauss, FRD) of a constant NED field."""
    return ned_to_frd(q, field_ned_gauss)


def isa_pressure_hpa(alt_amsl_m: float) -> float:
    """ISA static pressure (hPa) at an altitude above mean sea level (m), troposphere."""
    return ISA_P0_PA * (1.0 - ISA_LAPSE_K_M * alt_amsl_m / ISA_T0_K) ** ISA_EXPONENT / 100.0


def isa_altitude_m(pressure_hpa: float) -> float:
    """The inverse of ``isa_pressure_hpa``: pressure altitude (m AMSL) of a pressure (hPa)."""
    return ISA_T0_K / ISA_LAPSE_K_M * (1.0 - (pressure_hpa * 100.0 / ISA_P0_PA) ** (1.0 / ISA_EXPONENT))


def isa_temperature_c(alt_amsl_m: float) -> float:
    """ISA temperature (°C) at an altitude above mean sea level (m)."""
    return ISA_T0_K - ISA_LAPSE_K_M * alt_amsl_m - KELVIN_0C


def imu_sample(x, thrust_n: float, mass_kg: float, g_m_s2: float, home_alt_m: float,
               field_ned_gauss=MAG_FIELD_NED_GAUSS) -> ImuSample:
    """Noise-free ``HIL_SENSOR`` readings of state ``x`` (layout of ``sitl.model``)."""
    q = (x[3], x[4], x[5], x[6])
    alt = home_alt_m - x[2]
    return ImuSample(
        specific_force_frd(q, acceleration_ned(x, thrust_n, mass_kg, g_m_s2), g_m_s2),
        (x[10], x[11], x[12]),
        magnetic_field_frd(q, field_ned_gauss),
        isa_pressure_hpa(alt),
        alt,
        isa_temperature_c(alt),
    )


class NoiseSigmas(NamedTuple):
    """Standard deviations of the white noise added per sample (SI units)."""

    acc_m_s2: float = 0.05
    gyro_rad_s: float = 0.003
    mag_gauss: float = 0.002
    baro_hpa: float = 0.012  # ~10 cm of altitude
    temperature_c: float = 0.05
    gps_horizontal_m: float = 0.3
    gps_vertical_m: float = 0.5
    gps_velocity_m_s: float = 0.05


class SensorNoise:
    """Seeded Gaussian white noise on the sensor readings (never on the ground truth)."""

    def __init__(self, seed: int = 0, sigmas: NoiseSigmas = NoiseSigmas()) -> None:
        self.rng = random.Random(seed)
        self.sigmas = sigmas

    def _vec(self, v, sigma: float) -> tuple:
        gauss = self.rng.gauss
        return (v[0] + gauss(0.0, sigma), v[1] + gauss(0.0, sigma), v[2] + gauss(0.0, sigma))

    def imu(self, s: ImuSample) -> ImuSample:
        sg = self.sigmas
        pressure = s.abs_pressure_hpa + self.rng.gauss(0.0, sg.baro_hpa)
        return ImuSample(
            self._vec(s.acc_frd_m_s2, sg.acc_m_s2),
            self._vec(s.gyro_frd_rad_s, sg.gyro_rad_s),
            self._vec(s.mag_frd_gauss, sg.mag_gauss),
            pressure,
            isa_altitude_m(pressure),
            s.temperature_c + self.rng.gauss(0.0, sg.temperature_c),
        )

    def gps(self, s: GpsSample, metres_per_deg_lat: float, metres_per_deg_lon: float) -> GpsSample:
        sg = self.sigmas
        gauss = self.rng.gauss
        return GpsSample(
            s.lat_deg + gauss(0.0, sg.gps_horizontal_m) / metres_per_deg_lat,
            s.lon_deg + gauss(0.0, sg.gps_horizontal_m) / metres_per_deg_lon,
            s.alt_m + gauss(0.0, sg.gps_vertical_m),
            self._vec(s.vel_ned_m_s, sg.gps_velocity_m_s),
        )
