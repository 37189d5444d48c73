"""The error models of the realistic sensors (``--sensors realistic``): seeded, stateful, SI units.

Each figure comes from the airframe file's ``[sensors]`` table, whose comments give its source
(PX4-SITL_gazebo's ``gazebo_imu_plugin`` with the iris model's values, ``gazebo_gps_plugin``,
``gazebo_barometer_plugin``, ``gazebo_magnetometer_plugin``, and datasheets). The models:

- **Gyroscope and accelerometer** (the Kalibr / rotors_simulator IMU model that
  ``gazebo_imu_plugin`` implements): reading = truth + turn-on bias + bias + white noise. The white
  noise of density ``N`` sampled at ``dt`` has sigma ``N / sqrt(dt)``. The bias is a first-order
  Gauss-Markov process of correlation time ``tau`` driven by the random walk density ``B``:
  ``b <- exp(-dt/tau) b + sqrt(B^2 tau / 2 (1 - exp(-2 dt/tau))) w``. The turn-on bias is drawn
  once per run, per axis, from N(0, sigma).
- **Magnetometer**: a constant hard-iron offset (gauss, FRD) plus white noise.
- **Barometer**: white pressure noise plus a drift growing at a constant rate (the plugin's
  ``baroDriftPaPerSec``); the pressure altitude is that of the noisy pressure.
- **GPS**: the position error is a first-order Gauss-Markov process per NED axis (correlation
  time ``tau``, stationary sigma ``sigma_h`` / ``sigma_v``: the metre-level wander of a real
  receiver) plus white noise; the velocity gets white noise. ``eph``/``epv`` report the
  stationary sigmas, with the fix type and satellite count of the table.

The same seed gives the same readings; nothing here touches the ground truth.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .sensors import GpsSample, ImuSample, isa_altitude_m

PA_PER_HPA = 100.0
NORMALS_BATCH = 16384  # standard normal draws made at once (numpy), consumed one exchange at a time


@dataclass(frozen=True)
class SensorSpec:
    """Error-model figures (SI; densities per sqrt(Hz)). Defaults: the airframe file's values."""

    gyro_noise_density_rad_s_rt_hz: float = 1.8665e-4
    gyro_bias_random_walk_rad_s2_rt_hz: float = 3.8785e-5
    gyro_bias_correlation_time_s: float = 1000.0
    gyro_turn_on_bias_sigma_rad_s: float = 0.0087
    accel_noise_density_m_s2_rt_hz: float = 1.86e-3
    accel_bias_random_walk_m_s3_rt_hz: float = 6.0e-3
    accel_bias_correlation_time_s: float = 300.0
    accel_turn_on_bias_sigma_m_s2: float = 0.196
    mag_noise_gauss: float = 0.003
    mag_hard_iron_x_gauss: float = 0.0015
    mag_hard_iron_y_gauss: float = -0.001
    mag_hard_iron_z_gauss: float = 0.002
    baro_noise_pa: float = 1.2
    baro_drift_pa_per_s: float = 0.02
    gps_rate_hz: float = 10.0
    gps_position_sigma_h_m: float = 1.0
    gps_position_sigma_v_m: float = 1.5
    gps_correlation_time_s: float = 60.0
    gps_position_white_m: float = 0.02
    gps_velocity_noise_h_m_s: float = 0.05
    gps_velocity_noise_v_m_s: float = 0.08
    gps_satellites: int = 10
    gps_fix_type: int = 3

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"sensors.{f.name} must be a finite number, got {value!r}")
            if f.name.startswith("mag_hard_iron"):
                continue
            if value < 0 or (value == 0 and f.name.endswith(("time_s", "rate_hz"))):
                raise ValueError(f"sensors.{f.name} must be {'> 0' if f.name.endswith(('time_s', 'rate_hz')) else '>= 0'}, "
                                 f"got {value!r}")
        if not 1.0 <= self.gps_rate_hz <= 50.0:
            raise ValueError(f"sensors.gps_rate_hz must be in [1, 50] Hz, got {self.gps_rate_hz!r}")
        if int(self.gps_fix_type) != self.gps_fix_type or not 0 <= self.gps_fix_type <= 8:
            raise ValueError(f"sensors.gps_fix_type must be a GPS_FIX_TYPE (0..8), got {self.gps_fix_type!r}")
        if int(self.gps_satellites) != self.gps_satellites or not 0 <= self.gps_satellites <= 255:
            raise ValueError(f"sensors.gps_satellites must be an integer in 0..255, got {self.gps_satellites!r}")

    @property
    def mag_hard_iron_gauss(self) -> tuple:
        return (self.mag_hard_iron_x_gauss, self.mag_hard_iron_y_gauss, self.mag_hard_iron_z_gauss)


SPEC_KEYS = tuple(f.name for f in dataclasses.fields(SensorSpec))


def sensor_spec_from_dict(data, source: str) -> SensorSpec:
    """A ``[sensors]`` table -> SensorSpec; unknown keys are named (missing ones take the defaults)."""
    if not isinstance(data, dict):
        raise ValueError(f"{source}: [sensors] must be a table")
    unknown = sorted(set(data) - set(SPEC_KEYS))
    if unknown:
        raise ValueError(f"{source}: unknown key(s) sensors." + ", sensors.".join(unknown))
    try:
        return SensorSpec(**data)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{source}: {exc}") from None


class _GaussMarkov:
    """First-order Gauss-Markov coefficients for one step ``dt``: x <- phi x + q w."""

    __slots__ = ("phi", "q")

    def __init__(self, dt_s: float, tau_s: float, drive_sigma: float | None = None,
                 stationary_sigma: float | None = None) -> None:
        self.phi = math.exp(-dt_s / tau_s)
        if stationary_sigma is None:  # driven by a random walk density (per sqrt(Hz))
            if drive_sigma is None:
                raise TypeError("give drive_sigma or stationary_sigma")
            stationary_sigma = drive_sigma * math.sqrt(tau_s / 2.0)
        self.q = stationary_sigma * math.sqrt(1.0 - self.phi * self.phi)


class RealisticSensors:
    """Seeded realistic readings of one vehicle: ``imu(sample)`` every exchange of ``dt_s``,
    ``gps(sample, m_per_deg_lat, m_per_deg_lon)`` at the GPS rate (state kept between calls)."""

    def __init__(self, spec: SensorSpec, dt_s: float, seed: int = 0) -> None:
        self.spec = spec
        self.dt_s = dt_s
        self.rng = np.random.default_rng(seed)
        self._buf: list = []
        self._next = 0
        s = spec
        g = self._gauss
        self.gyro_turn_on = tuple(g(0.0, s.gyro_turn_on_bias_sigma_rad_s) for _ in range(3))
        self.accel_turn_on = tuple(g(0.0, s.accel_turn_on_bias_sigma_m_s2) for _ in range(3))
        self.gyro_bias = [0.0, 0.0, 0.0]
        self.accel_bias = [0.0, 0.0, 0.0]
        self._gyro_gm = _GaussMarkov(dt_s, s.gyro_bias_correlation_time_s, s.gyro_bias_random_walk_rad_s2_rt_hz)
        self._accel_gm = _GaussMarkov(dt_s, s.accel_bias_correlation_time_s, s.accel_bias_random_walk_m_s3_rt_hz)
        self._gyro_white = s.gyro_noise_density_rad_s_rt_hz / math.sqrt(dt_s)
        self._accel_white = s.accel_noise_density_m_s2_rt_hz / math.sqrt(dt_s)
        self.baro_drift_pa = 0.0
        self._hard_iron = s.mag_hard_iron_gauss
        self._drawn: tuple | None = None  # the next IMU sample's noise terms (``prepare``)
        # what prepare() and readings() take every exchange, looked up once
        self._mag_white = s.mag_noise_gauss
        self._baro_noise_pa = s.baro_noise_pa
        self._baro_drift_step_pa = s.baro_drift_pa_per_s * dt_s
        self._constant_terms = self.accel_turn_on + self.gyro_turn_on + self._hard_iron
        gps_dt = 1.0 / s.gps_rate_hz
        self._gps_h = _GaussMarkov(gps_dt, s.gps_correlation_time_s, stationary_sigma=s.gps_position_sigma_h_m)
        self._gps_v = _GaussMarkov(gps_dt, s.gps_correlation_time_s, stationary_sigma=s.gps_position_sigma_v_m)
        # the receiver has been on for a while: the wander starts in its stationary distribution
        self.gps_error_ned_m = [g(0.0, s.gps_position_sigma_h_m), g(0.0, s.gps_position_sigma_h_m),
                                g(0.0, s.gps_position_sigma_v_m)]

    def _normals(self, n: int) -> list:
        """The next ``n`` standard normal draws of this vehicle's seeded stream."""
        i = self._next
        j = i + n
        if j > len(self._buf):
            self._buf = self._buf[i:] + self.rng.standard_normal(NORMALS_BATCH).tolist()
            i, j = 0, n
        self._next = j
        return self._buf[i:j]

    def _gauss(self, mu: float, sigma: float) -> float:
        return mu + sigma * self._normals(1)[0]

    def true_gyro_bias(self) -> tuple:
        """Total gyro bias now (turn-on + drift), rad/s FRD: what an estimator should find."""
        return tuple(a + b for a, b in zip(self.gyro_turn_on, self.gyro_bias))

    def true_accel_bias(self) -> tuple:
        """Total accelerometer bias now, m/s² FRD."""
        return tuple(a + b for a, b in zip(self.accel_turn_on, self.accel_bias))

    def prepare(self) -> None:
        """Draw the next IMU sample's noise now: everything ``imu`` adds that does not depend on
        the state (bias walks, white noise, baro drift). The simulator calls it while it waits for
        the controller's answer, which takes it off the lockstep's critical path; ``imu`` draws it
        itself when nobody did. The draws are the same, in the same order, either way."""
        if self._drawn is not None:
            return  # drawn already, not yet read
        i = self._next
        j = i + 16
        if j > len(self._buf):  # as _normals(16)
            z = self._normals(16)
        else:
            self._next = j
            z = self._buf[i:j]
        z0, z1, z2, z3, z4, z5, z6, z7, z8, z9, z10, z11, z12, z13, z14, z15 = z
        gb, ab = self.gyro_bias, self.accel_bias
        ggm, agm = self._gyro_gm, self._accel_gm
        gphi, gq, aphi, aq = ggm.phi, ggm.q, agm.phi, agm.q
        gb0 = gb[0] = gphi * gb[0] + gq * z0
        gb1 = gb[1] = gphi * gb[1] + gq * z1
        gb2 = gb[2] = gphi * gb[2] + gq * z2
        ab0 = ab[0] = aphi * ab[0] + aq * z3
        ab1 = ab[1] = aphi * ab[1] + aq * z4
        ab2 = ab[2] = aphi * ab[2] + aq * z5
        gw, aw, mw = self._gyro_white, self._accel_white, self._mag_white
        self.baro_drift_pa += self._baro_drift_step_pa
        # the terms of each reading, kept apart so that the sums are formed in imu()'s order
        self._drawn = (ab0, ab1, ab2, aw * z6, aw * z7, aw * z8,
                       gb0, gb1, gb2, gw * z9, gw * z10, gw * z11,
                       mw * z12, mw * z13, mw * z14,
                       (self._baro_noise_pa * z15 + self.baro_drift_pa) / PA_PER_HPA)

    def imu(self, s: ImuSample) -> ImuSample:
        return ImuSample(*self.readings(s.acc_frd_m_s2, s.gyro_frd_rad_s, s.mag_frd_gauss, s.abs_pressure_hpa),
                         s.temperature_c)

    def readings(self, a, w, m, abs_pressure_hpa: float) -> tuple[tuple, tuple, tuple, float, float]:
        """(acc, gyro, mag, pressure hPa, pressure altitude m) read of the exact values: the
        turn-on biases, hard iron and the noise ``prepare`` drew (drawn here if it was not)."""
        r = self.readings_values(a[0], a[1], a[2], w[0], w[1], w[2], m[0], m[1], m[2], abs_pressure_hpa)
        return (r[0:3], r[3:6], r[6:9], r[9], r[10])

    def readings_values(self, ax: float, ay: float, az: float, wx: float, wy: float, wz: float,
                        mx: float, my: float, mz: float, abs_pressure_hpa: float) -> tuple:
        """``readings`` flat, every value a number of its own (the hot loop's): (ax, ay, az, gx,
        gy, gz, mx, my, mz, pressure hPa, pressure altitude m)."""
        d = self._drawn
        if d is None:
            self.prepare()
            d = self._drawn
        assert d is not None  # prepare() drew it
        self._drawn = None
        ab0, ab1, ab2, an0, an1, an2, gb0, gb1, gb2, gn0, gn1, gn2, mn0, mn1, mn2, dp = d
        at0, at1, at2, gt0, gt1, gt2, hi0, hi1, hi2 = self._constant_terms
        pressure = abs_pressure_hpa + dp
        return (ax + at0 + ab0 + an0, ay + at1 + ab1 + an1, az + at2 + ab2 + an2,
                wx + gt0 + gb0 + gn0, wy + gt1 + gb1 + gn1, wz + gt2 + gb2 + gn2,
                mx + hi0 + mn0, my + hi1 + mn1, mz + hi2 + mn2,
                pressure, isa_altitude_m(pressure))

    def gps(self, s: GpsSample, metres_per_deg_lat: float, metres_per_deg_lon: float) -> GpsSample:
        z = self._normals(9)
        spec = self.spec
        e = self.gps_error_ned_m
        h, v = self._gps_h, self._gps_v
        e[0] = h.phi * e[0] + h.q * z[0]
        e[1] = h.phi * e[1] + h.q * z[1]
        e[2] = v.phi * e[2] + v.q * z[2]
        wp = spec.gps_position_white_m
        dn, de, dd = e[0] + wp * z[3], e[1] + wp * z[4], e[2] + wp * z[5]
        vh, vv = spec.gps_velocity_noise_h_m_s, spec.gps_velocity_noise_v_m_s
        vel = s.vel_ned_m_s
        return GpsSample(s.lat_deg + dn / metres_per_deg_lat, s.lon_deg + de / metres_per_deg_lon, s.alt_m - dd,
                         (vel[0] + vh * z[6], vel[1] + vh * z[7], vel[2] + vv * z[8]))

    @property
    def eph_cm(self) -> int:
        return int(round(self.spec.gps_position_sigma_h_m * 100.0))

    @property
    def epv_cm(self) -> int:
        return int(round(self.spec.gps_position_sigma_v_m * 100.0))
