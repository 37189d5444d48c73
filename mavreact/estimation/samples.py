"""The sensor samples the estimator consumes, in SI units and body FRD / NED frames: what the
vehicle's sim link decodes from HIL_SENSOR and HIL_GPS (``mavreact.vehicle.simlink.sensors``), so
that the filter never reads a wire field or its integer scaling.
"""
from __future__ import annotations

from typing import NamedTuple


class ImuSample(NamedTuple):
    """One HIL_SENSOR, SI, FRD body frame; ``time_usec`` is sim time."""

    time_usec: int
    acc_frd_m_s2: tuple
    gyro_frd_rad_s: tuple
    mag_frd_gauss: tuple
    abs_pressure_hpa: float
    pressure_alt_m: float
    temperature_c: float
    fields_updated: int

    @property
    def t_s(self) -> float:
        return self.time_usec * 1e-6


class GpsSample(NamedTuple):
    """One HIL_GPS, SI: degrees, metres AMSL, NED m/s; accuracies None when unknown."""

    time_usec: int
    lat_deg: float
    lon_deg: float
    alt_m: float
    vel_ned_m_s: tuple
    eph_m: float | None
    epv_m: float | None
    fix_type: int
    satellites: int

    @property
    def t_s(self) -> float:
        return self.time_usec * 1e-6
