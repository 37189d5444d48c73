"""The controller's sensor readings: HIL_SENSOR and HIL_GPS from the sim link as typed SI samples.

The sim link's reader (``sitl.wire.StateReader``) hands over ``HilSensor`` / ``HilGps`` with
pymavlink's field names; here, and only here, they become SI samples (the estimator's types,
``mavreact.estimation.samples``; ``codec`` applies HIL_GPS's integer scalings). ``SensorReadings`` keeps the latest of each:

- ``vehicle.sensors.imu``: the latest ``ImuSample`` (or None before the first): specific force
  (m/s², FRD), body rates (rad/s, FRD), magnetic field (gauss, FRD), static pressure (hPa),
  pressure altitude (m AMSL), temperature (°C), ``fields_updated`` (HIL_SENSOR_UPDATED_FLAGS);
- ``vehicle.sensors.gps``: the latest ``GpsSample`` (or None): geodetic fix, NED velocity
  (m/s), ``eph_m`` / ``epv_m`` (HDOP/VDOP-scaled accuracies, m), fix type, satellites;
- ``imu_count`` / ``gps_count``: samples seen since the start (IMU streams and calibration read
  these to know a new sample arrived). Plug-in services reach them as ``ctx.sensors``.

The failure injection of ``MAV_CMD_INJECT_FAILURE`` (``mavreact.vehicle.simlink.faults``) acts here, as
PX4 SITL's simulator interface drops or freezes a sensor's messages before the estimator sees
them: ``faults`` (when set) filters each wire message before it is kept.

The conversion is lazy: a sample is built from the wire message on first access, so the
lockstep hot path pays only for keeping a reference when nobody reads the sensors.
"""
from __future__ import annotations

from mavreact.estimation.samples import GpsSample, ImuSample
from mavreact.protocol import codec

# HIL_SENSOR_UPDATED_FLAGS (MAVLink common.xml)
HIL_SENSOR_ACCEL = 0x007
HIL_SENSOR_GYRO = 0x038
HIL_SENSOR_MAG = 0x1C0
HIL_SENSOR_BARO = 0x200 | 0x800 | 0x1000  # abs pressure, pressure altitude, temperature
UINT16_UNKNOWN = 65535


def imu_from_hil(msg) -> ImuSample:
    """``HIL_SENSOR`` (pymavlink's fields, already SI) -> ImuSample."""
    return ImuSample(int(msg.time_usec), (msg.xacc, msg.yacc, msg.zacc), (msg.xgyro, msg.ygyro, msg.zgyro),
                     (msg.xmag, msg.ymag, msg.zmag), msg.abs_pressure, msg.pressure_alt, msg.temperature,
                     int(msg.fields_updated))


def gps_from_hil(msg) -> GpsSample:
    """``HIL_GPS`` (degE7, mm, cm, cm/s) -> GpsSample. ``eph``/``epv`` are HDOP/VDOP x100 in
    MAVLink; PX4's simulator interface reads them as metres x100 (``eph * 1e-2``), as here."""
    return GpsSample(int(msg.time_usec), codec.e7_to_deg(msg.lat), codec.e7_to_deg(msg.lon), codec.mm_to_m(msg.alt),
                     (codec.cm_s_to_m_s(msg.vn), codec.cm_s_to_m_s(msg.ve), codec.cm_s_to_m_s(msg.vd)),
                     None if msg.eph == UINT16_UNKNOWN else msg.eph * 0.01,
                     None if msg.epv == UINT16_UNKNOWN else msg.epv * 0.01,
                     int(msg.fix_type), int(msg.satellites_visible))


class SensorReadings:
    """The latest IMU and GPS samples of one vehicle (see the module docstring)."""

    def __init__(self) -> None:
        self._imu_msg = None
        self._imu: ImuSample | None = None
        self._gps_msg = None
        self._gps: GpsSample | None = None
        self.imu_count = 0
        self.gps_count = 0
        self.faults = None  # faults.SensorFaults, or None: nothing injected

    def on_hil_sensor(self, msg):
        """Keep a HIL_SENSOR; returns it as kept (faults applied), or None when dropped."""
        if self.faults is not None:
            msg = self.faults.filter_hil_sensor(msg)
            if msg is None:
                return None
        self._imu_msg = msg
        self._imu = None
        self.imu_count += 1
        return msg

    def on_hil_gps(self, msg):
        """Keep a HIL_GPS; returns it as kept (faults applied), or None when dropped."""
        if self.faults is not None:
            msg = self.faults.filter_hil_gps(msg)
            if msg is None:
                return None
        self._gps_msg = msg
        self._gps = None
        self.gps_count += 1
        return msg

    @property
    def imu(self) -> ImuSample | None:
        if self._imu is None and self._imu_msg is not None:
            self._imu = imu_from_hil(self._imu_msg)
        return self._imu

    @property
    def gps(self) -> GpsSample | None:
        if self._gps is None and self._gps_msg is not None:
            self._gps = gps_from_hil(self._gps_msg)
        return self._gps
