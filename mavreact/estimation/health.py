"""The estimator's health as PX4 reports it: ESTIMATOR_STATUS flags and test ratios, the
SYS_STATUS sensor bits, the pre-arm checks and the position-validity events of the failsafe.

- **Flags** (``ESTIMATOR_STATUS_FLAGS``, the EKF_STATUS_REPORT-like bits): attitude, horizontal
  and vertical velocity, relative/absolute horizontal position, absolute vertical position,
  and ``CONST_POS_MODE`` while no aiding is fused (PX4 sets it before GPS is used).
- **Test ratios**: the largest innovation test ratio of the last fusion of each kind
  (``innov^2 / (gate^2 S)``; above 1 the measurement was rejected).
- **Validity**: the horizontal position is valid while GPS was fused in the last
  ``COM_POS_FS_DELAY`` seconds and its 1-sigma is within ``COM_POS_FS_EPH``; losing it is the
  failsafe's trigger (``mavreact.vehicle.estimator_failsafe``).
- **Pre-arm** (PX4's commander ``estimatorCheck``): refused until tilt and heading are aligned,
  GPS has passed its checks and is fused, and the test ratios are below ``COM_ARM_EKF_*``.
"""
from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

SENSOR_TIMEOUT_US = 500_000  # a sensor silent this long is unhealthy (SYS_STATUS)


class EstimatorHealth:
    """Facts about the estimator the vehicle reports; ``update_validity`` runs each exchange."""

    def __init__(self) -> None:
        self.all_time_us = None  # the last sample that carried every sensor
        self.gyro_time_us = self.accel_time_us = None
        self.mag_time_us = self.baro_time_us = self.gps_time_us = None
        self.tilt_aligned = self.yaw_aligned = False
        self.aligned_us: int | None = None
        self.gps_fix_ok = False
        self.gps_frozen = False  # the receiver repeats its fix while the vehicle moves (frozen_gps)
        self.gps_checks_passed = False
        self.gps_fusing = False
        self.gps_period_s: float | None = None
        self.last_gps_fix_us: int | None = None
        self.last_aiding_us: int | None = None
        self.vel_ratio = self.pos_horiz_ratio = self.pos_vert_ratio = self.mag_ratio = self.gps_hgt_ratio = 0.0
        self.pos_horiz_accuracy_m = self.pos_vert_accuracy_m = float("inf")
        self.position_valid = False
        self.bad_acc_vertical = False  # EKF2's bad vertical accelerometer flag (estimator.BADACC_*)
        self.now_us = 0

    def update_validity(self, now_us: int, est) -> None:
        """Refresh the accuracies and the position validity (each exchange, cheap)."""
        self.now_us = now_us
        pnn, pee, pdd = est.ekf.position_variances()  # without settling the filter's deferred work
        ph = max(pnn, pee) ** 0.5
        self.pos_horiz_accuracy_m = ph
        self.pos_vert_accuracy_m = max(pdd, 0.0) ** 0.5
        p = est.params
        recent = self.last_aiding_us is not None and now_us - self.last_aiding_us <= p["COM_POS_FS_DELAY"] * 1e6
        self.position_valid = recent and (p["COM_POS_FS_EPH"] == 0 or ph <= p["COM_POS_FS_EPH"])

    # ----------------------------------------------------------------- reports
    def flags(self) -> int:
        f = 0
        if self.tilt_aligned and self.yaw_aligned and self.gyro_ok() and self.accel_ok():  # the filter integrates both
            f |= mavlink.ESTIMATOR_ATTITUDE
        if self.tilt_aligned:
            f |= mavlink.ESTIMATOR_VELOCITY_VERT | mavlink.ESTIMATOR_POS_VERT_ABS
        if self.position_valid:
            f |= (mavlink.ESTIMATOR_VELOCITY_HORIZ | mavlink.ESTIMATOR_POS_HORIZ_REL
                  | mavlink.ESTIMATOR_POS_HORIZ_ABS | mavlink.ESTIMATOR_PRED_POS_HORIZ_REL
                  | mavlink.ESTIMATOR_PRED_POS_HORIZ_ABS)
        elif self.tilt_aligned and self.last_aiding_us is None:
            f |= mavlink.ESTIMATOR_CONST_POS_MODE
        return f

    def _fresh(self, t_us, imu: bool = True) -> bool:
        """Did the sensor last report within the timeout? An IMU unit (``imu``) also counts the
        samples that carried every HIL_SENSOR field (``all_time_us``)."""
        a = self.all_time_us
        if imu and a is not None and (t_us is None or a > t_us):
            t_us = a
        return t_us is not None and self.now_us - t_us <= SENSOR_TIMEOUT_US

    def gyro_ok(self) -> bool:
        return self._fresh(self.gyro_time_us)

    def accel_ok(self) -> bool:
        return self._fresh(self.accel_time_us)

    def sensor_health_bits(self) -> int:
        """SYS_STATUS ``onboard_control_sensors_health`` bits this estimator vouches for."""
        bits = 0
        if self.gyro_ok():
            bits |= mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO
        if self.accel_ok():
            bits |= mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
        if self._fresh(self.mag_time_us):
            bits |= mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG
        if self._fresh(self.baro_time_us):
            bits |= mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
        # healthy once PX4's GPS checks have passed (not at the first fix): MAVSDK's
        # is_global_position_ok reads this bit, and its examples arm as soon as it is set
        if self._fresh(self.gps_time_us, imu=False) and self.gps_fix_ok and self.gps_checks_passed:
            bits |= mavlink.MAV_SYS_STATUS_SENSOR_GPS
        if self.flags() & mavlink.ESTIMATOR_ATTITUDE:
            bits |= mavlink.MAV_SYS_STATUS_AHRS
        return bits

    def prearm_failure(self, params) -> str | None:
        """Why arming must be refused now (PX4's wording where it has one), or None."""
        if not (self.tilt_aligned and self.yaw_aligned):
            return "Preflight Fail: ekf2 not aligned (waiting for the vehicle to rest)"
        for name, t in (("Gyro", self.gyro_time_us), ("Accel", self.accel_time_us), ("Compass", self.mag_time_us),
                        ("Barometer", self.baro_time_us)):
            if not self._fresh(t):
                return f"Preflight Fail: {name} Sensor missing"
        if not self.gps_checks_passed:
            return "Preflight Fail: GPS checks not passed for 10 s"
        if not self.position_valid:
            return "Preflight Fail: horizontal position estimate invalid"
        checks = (("position", self.pos_horiz_ratio, "COM_ARM_EKF_POS"), ("velocity", self.vel_ratio, "COM_ARM_EKF_VEL"),
                  ("height", self.pos_vert_ratio, "COM_ARM_EKF_HGT"), ("yaw", self.mag_ratio, "COM_ARM_EKF_YAW"))
        for what, ratio, limit in checks:
            if ratio > params[limit]:
                return f"Preflight Fail: {what} estimate error (test ratio {ratio:.2f} > {params[limit]:g})"
        return None


def estimator_status_message(time_usec: int, h: EstimatorHealth):
    """``ESTIMATOR_STATUS`` (230) of the health."""
    inf = float("inf")
    return mavlink.MAVLink_estimator_status_message(
        time_usec, h.flags(), h.vel_ratio, h.pos_horiz_ratio, h.pos_vert_ratio, h.mag_ratio, 0.0, 0.0,
        h.pos_horiz_accuracy_m if h.pos_horiz_accuracy_m < inf else 0.0,
        h.pos_vert_accuracy_m if h.pos_vert_accuracy_m < inf else 0.0)
