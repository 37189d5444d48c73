"""IMU telemetry from the simulator's HIL_SENSOR samples, as PX4 streams them:

- ``HIGHRES_IMU``: calibrated specific force (m/s²), rates (rad/s), field (gauss), baro (hPa,
  m), temperature (°C), ``fields_updated`` = HIGHRES_IMU_UPDATED flags; what MAVSDK's
  ``telemetry.imu()`` reads (``set_rate_imu``).
- ``SCALED_IMU``: the same calibrated values in mG, mrad/s, mgauss, cdegC (``scaled_imu()``).
- ``RAW_IMU``: the uncalibrated readings in the same integer units (``raw_imu()``), as a
  sensor driver delivers them before the CAL_* offsets.

Each stream sends a sample at most once: asked for more than the sensor rate
(``SET_MESSAGE_INTERVAL``), it sends every new sample and no copies. Stamped with the sample's
sim time.
"""
from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

from mavreact.protocol import codec
from mavreact.vehicle.simlink.correction import Corrector

HIGHRES_ALL_FIELDS = 0x1FFF  # xacc..temperature (HIGHRES_IMU_UPDATED_ALL)

_INT16 = (-32768, 32767)


def _i16(x: float) -> int:
    if x != x:
        return 0
    return max(_INT16[0], min(_INT16[1], int(round(x))))


def _new_sample(src, name: str):
    """The sensors' latest IMU sample if ``name`` has not sent it yet, else None."""
    sensors = src.sensors
    if sensors.imu_count == 0:
        return None
    sent = src.__dict__.setdefault("_imu_stream_sent", {})
    if sent.get(name) == sensors.imu_count:
        return None
    sent[name] = sensors.imu_count
    return sensors.imu


def _corrected(src, imu):
    corrector = src.__dict__.get("_imu_corrector")
    if corrector is None:
        corrector = src.__dict__["_imu_corrector"] = Corrector(src.params)
    return corrector(imu)


def highres_imu(src):
    imu = _new_sample(src, "HIGHRES_IMU")
    if imu is None:
        return None
    (ax, ay, az), (gx, gy, gz), (mx, my, mz) = _corrected(src, imu)
    return mavlink.MAVLink_highres_imu_message(
        imu.time_usec, ax, ay, az, gx, gy, gz, mx, my, mz, imu.abs_pressure_hpa, 0.0, imu.pressure_alt_m,
        imu.temperature_c, HIGHRES_ALL_FIELDS, 0)


def _scaled(time_usec: int, acc, gyro, mag, temperature_c: float):
    t_ms = codec.usec_to_ms_u32(time_usec)
    a = [_i16(x * 1000.0 / codec.STANDARD_GRAVITY_M_S2) for x in acc]
    g = [_i16(x * 1000.0) for x in gyro]
    m = [_i16(x * 1000.0) for x in mag]
    return t_ms, a, g, m, _i16(temperature_c * 100.0) or 1  # 0 means "unknown" in MAVLink


def scaled_imu(src):
    imu = _new_sample(src, "SCALED_IMU")
    if imu is None:
        return None
    acc, gyro, mag = _corrected(src, imu)
    t_ms, a, g, m, temp = _scaled(imu.time_usec, acc, gyro, mag, imu.temperature_c)
    return mavlink.MAVLink_scaled_imu_message(t_ms, *a, *g, *m, temp)


def raw_imu(src):
    imu = _new_sample(src, "RAW_IMU")
    if imu is None:
        return None
    _, a, g, m, temp = _scaled(imu.time_usec, imu.acc_frd_m_s2, imu.gyro_frd_rad_s, imu.mag_frd_gauss, imu.temperature_c)
    return mavlink.MAVLink_raw_imu_message(imu.time_usec, *a, *g, *m, 0, temp)


# name -> builder; the default rates are the protocol's (``mavreact.protocol.stream_rates``)
BUILDERS = {
    "HIGHRES_IMU": highres_imu,
    "SCALED_IMU": scaled_imu,
    "RAW_IMU": raw_imu,
}
