"""Sensor calibration as PX4 stores and applies it: the ``CAL_*`` / ``SENS_BOARD_*`` parameters
and the correction of a raw IMU sample with them (pure functions).

PX4's ``lib/sensor_calibration``: accelerometer ``(raw - CAL_ACC0_[XYZ]OFF) * CAL_ACC0_[XYZ]SCALE``,
gyroscope ``raw - CAL_GYRO0_[XYZ]OFF``, magnetometer ``(raw - CAL_MAG0_[XYZ]OFF) * CAL_MAG0_[XYZ]SCALE``,
then all three rotated by the board-level offsets ``SENS_BOARD_X_OFF`` / ``Y_OFF`` / ``Z_OFF``
(degrees, roll/pitch/yaw of the board in the body; level-horizon calibration sets them).
Offsets in m/s², rad/s and gauss. ``CAL_*_ID`` are the device ids PX4 SITL's simulated sensors
carry (QGroundControl reads a non-zero id as "calibrated").
"""
from __future__ import annotations

import math
from typing import NamedTuple

ACCEL_DEVICE_ID = 1310988  # PX4 SITL's simulated accelerometer and gyro (SIMULATOR bus)
GYRO_DEVICE_ID = 1310988
MAG_DEVICE_ID = 197388

AXES = "XYZ"


def param_rows():
    """(name, default, min, max, unit, description, integer) of every calibration parameter."""
    rows = [("CAL_ACC0_ID", ACCEL_DEVICE_ID, 0, 2 ** 31 - 1, "", "accelerometer 0 device id", True),
            ("CAL_GYRO0_ID", GYRO_DEVICE_ID, 0, 2 ** 31 - 1, "", "gyroscope 0 device id", True),
            ("CAL_MAG0_ID", MAG_DEVICE_ID, 0, 2 ** 31 - 1, "", "magnetometer 0 device id", True),
            ("CAL_MAG0_ROT", 0, -1, 40, "", "magnetometer 0 rotation (0: none)", True)]
    for a in AXES:
        rows.append((f"CAL_ACC0_{a}OFF", 0.0, -20.0, 20.0, "m/s^2", f"accelerometer {a} offset", False))
    for a in AXES:
        rows.append((f"CAL_ACC0_{a}SCALE", 1.0, 0.5, 1.5, "", f"accelerometer {a} scale", False))
    for a in AXES:
        rows.append((f"CAL_GYRO0_{a}OFF", 0.0, -10.0, 10.0, "rad/s", f"gyroscope {a} offset", False))
    for a in AXES:
        rows.append((f"CAL_MAG0_{a}OFF", 0.0, -10.0, 10.0, "gauss", f"magnetometer {a} offset", False))
    for a in AXES:
        rows.append((f"CAL_MAG0_{a}SCALE", 1.0, 0.1, 10.0, "", f"magnetometer {a} scale", False))
    for k in (1, 2, 3):  # no further magnetometers (QGroundControl asks for these of every PX4)
        rows += [(f"CAL_MAG{k}_ID", 0, 0, 2 ** 31 - 1, "", f"magnetometer {k} device id (0: none)", True),
                 (f"CAL_MAG{k}_ROT", -1, -1, 40, "", f"magnetometer {k} rotation (-1: none)", True)]
    rows += [("SENS_DPRES_OFF", 0.0, -1000.0, 1000.0, "Pa", "differential pressure offset (no airspeed sensor)", False),
             ("SENS_BOARD_ROT", 0, 0, 40, "", "board rotation (0: none)", True),
             ("SENS_BOARD_X_OFF", 0.0, -45.0, 45.0, "deg", "board roll offset (level horizon)", False),
             ("SENS_BOARD_Y_OFF", 0.0, -45.0, 45.0, "deg", "board pitch offset (level horizon)", False),
             ("SENS_BOARD_Z_OFF", 0.0, -45.0, 45.0, "deg", "board yaw offset", False)]
    return rows


class Calibration(NamedTuple):
    acc_off: tuple
    acc_scale: tuple
    gyro_off: tuple
    mag_off: tuple
    mag_scale: tuple
    board_rpy_rad: tuple

    @classmethod
    def from_params(cls, p) -> Calibration:
        v = lambda fmt: tuple(float(p[fmt.format(a)]) for a in AXES)  # noqa: E731
        return cls(v("CAL_ACC0_{}OFF"), v("CAL_ACC0_{}SCALE"), v("CAL_GYRO0_{}OFF"), v("CAL_MAG0_{}OFF"),
                   v("CAL_MAG0_{}SCALE"), tuple(math.radians(float(p[f"SENS_BOARD_{a}_OFF"])) for a in AXES))


def euler_matrix(roll: float, pitch: float, yaw: float) -> tuple:
    """The rotation matrix of ZYX Euler angles (rows), as PX4's ``Dcmf(Eulerf(r, p, y))``."""
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    return ((cp * cy, sr * sp * cy - cr * sy, cr * sp * cy + sr * sy),
            (cp * sy, sr * sp * sy + cr * cy, cr * sp * sy - sr * cy),
            (-sp, sr * cp, cr * cp))


def rotate(m, v) -> tuple:
    return tuple(m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2] for i in range(3))


def correct(cal: Calibration, acc, gyro, mag) -> tuple:
    """(acc m/s², gyro rad/s, mag gauss) of a raw sample, calibrated as PX4 does."""
    m = euler_matrix(*cal.board_rpy_rad)
    a = rotate(m, tuple((r - o) * s for r, o, s in zip(acc, cal.acc_off, cal.acc_scale)))
    g = rotate(m, tuple(r - o for r, o in zip(gyro, cal.gyro_off)))
    b = rotate(m, tuple((r - o) * s for r, o, s in zip(mag, cal.mag_off, cal.mag_scale)))
    return a, g, b


class Corrector:
    """Keeps the ``Calibration`` of a ``ParamTable`` current (rebuilt when ``version`` moves)."""

    def __init__(self, params) -> None:
        self.params = params
        self._version = None
        self._cal = None

    @property
    def calibration(self) -> Calibration:
        if self._version != self.params.version or self._cal is None:
            self._cal = Calibration.from_params(self.params)
            self._version = self.params.version
        return self._cal

    def __call__(self, imu) -> tuple:
        return correct(self.calibration, imu.acc_frd_m_s2, imu.gyro_frd_rad_s, imu.mag_frd_gauss)


class HilCorrector:
    """Calibrates a raw ``HIL_SENSOR`` (``sitl.wire.HilSensor``) for the estimator, as PX4's
    ``vehicle_imu`` hands the EKF calibrated data: the message itself while the calibration is
    the identity (no cost), else a copy with accelerometer, gyro and magnetometer corrected."""

    def __init__(self, params) -> None:
        self.corrector = Corrector(params)
        self._version = None
        self._identity = True

    def __call__(self, msg):
        p = self.corrector.params
        if p.version != self._version:
            self._version = p.version
            c = self.corrector.calibration
            self._identity = (c.acc_off == c.gyro_off == c.mag_off == c.board_rpy_rad == (0.0, 0.0, 0.0)
                              and c.acc_scale == c.mag_scale == (1.0, 1.0, 1.0))
        if self._identity:
            return msg
        (ax, ay, az), (gx, gy, gz), (mx, my, mz) = correct(
            self.corrector.calibration, (msg.xacc, msg.yacc, msg.zacc), (msg.xgyro, msg.ygyro, msg.zgyro),
            (msg.xmag, msg.ymag, msg.zmag))
        return msg._replace(xacc=ax, yacc=ay, zacc=az, xgyro=gx, ygyro=gy, zgyro=gz, xmag=mx, ymag=my, zmag=mz)
