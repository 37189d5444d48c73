"""The estimator's parameters: PX4's EKF2_* / COM_* / SYS_* names where PX4 has the parameter.

``SPECS`` rows (name, default, min, max, unit, description[, integer]) are added to the vehicle's
parameter table (``mavreact.vehicle.services.params`` builds its ``ParamSpec`` from them). The noise
figures follow EKF2's meaning (the sigma of a rate over one prediction, see ``ekf.NoiseModel``);
their defaults match the simulated sensors of ``sitl/airframes/paper_quad.toml`` rather than
PX4's, which are sized for the vibration of real airframes (PX4: EKF2_GYR_NOISE 0.015,
EKF2_ACC_NOISE 0.35, EKF2_BARO_NOISE 3.5, EKF2_GPS_V_NOISE 0.3): a filter told the truth about
its sensors is one whose consistency can be tested.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

# declination of PX4's default home (Zurich) in the field sitl simulates: atan2(0.018, 0.21)
ZURICH_DECLINATION_DEG = math.degrees(math.atan2(0.018, 0.21))

SPECS: tuple[tuple, ...] = (
    ("EKF2_EN", 0, 0, 1, "", "estimator the law flies on: 0 ground truth (HIL_STATE_QUATERNION), "
     "1 the EKF on HIL_SENSOR/HIL_GPS (read at start; --estimator sets it)", True),
    ("EKF2_PREDICT_US", 10000, 1000, 20000, "us", "covariance prediction interval (EKF2's)", True),
    ("EKF2_GYR_NOISE", 0.0018, 1e-4, 1.0, "rad/s", "gyro noise for covariance prediction"),
    ("EKF2_ACC_NOISE", 0.018, 1e-3, 5.0, "m/s^2", "accelerometer noise for covariance prediction"),
    ("EKF2_GYR_B_NOISE", 3.5e-4, 0.0, 0.1, "rad/s^2", "gyro bias process noise"),
    ("EKF2_ACC_B_NOISE", 0.055, 0.0, 1.0, "m/s^3", "accelerometer bias process noise"),
    ("EKF2_GPS_P_NOISE", 0.5, 0.01, 10.0, "m", "GPS position noise floor (the receiver's eph/epv if larger)"),
    ("EKF2_GPS_P_TAU", 60.0, 0.0, 600.0, "s",
              "correlation time of the GPS position error (ours, not PX4's): each fix is fused with the "
              "variance sigma^2 2 tau / dt of its equivalent white noise; 0 fuses it as white"),
    ("EKF2_GPS_V_NOISE", 0.05, 0.01, 5.0, "m/s", "GPS velocity noise"),
    ("EKF2_BARO_NOISE", 0.1, 0.01, 15.0, "m", "barometric height noise"),
    ("EKF2_HEAD_NOISE", 0.1, 0.01, 1.0, "rad", "magnetic heading noise"),
    ("EKF2_NOAID_NOISE", 10.0, 0.5, 50.0, "m", "fake position noise while nothing aids the horizontal position"),
    ("EKF2_MAG_DECL", ZURICH_DECLINATION_DEG, -180.0, 180.0, "deg", "magnetic declination"),
    ("EKF2_GPS_P_GATE", 5.0, 1.0, 20.0, "SD", "GPS position innovation gate"),
    ("EKF2_GPS_V_GATE", 5.0, 1.0, 20.0, "SD", "GPS velocity innovation gate"),
    ("EKF2_BARO_GATE", 5.0, 1.0, 20.0, "SD", "baro height innovation gate"),
    ("EKF2_HDG_GATE", 2.6, 1.0, 20.0, "SD", "heading innovation gate"),
    ("EKF2_REQ_NSATS", 6, 4, 12, "", "satellites a fix needs before the EKF uses GPS", True),
    ("EKF2_REQ_EPH", 3.0, 1.0, 100.0, "m", "horizontal accuracy a fix needs before the EKF uses GPS"),
    ("EKF2_REQ_EPV", 5.0, 1.0, 100.0, "m", "vertical accuracy a fix needs before the EKF uses GPS"),
    ("COM_ARM_EKF_POS", 0.5, 0.1, 1.0, "", "arming: largest GPS position test ratio"),
    ("COM_ARM_EKF_VEL", 0.5, 0.1, 1.0, "", "arming: largest GPS velocity test ratio"),
    ("COM_ARM_EKF_HGT", 1.0, 0.1, 1.0, "", "arming: largest height test ratio"),
    ("COM_ARM_EKF_YAW", 0.5, 0.1, 1.0, "", "arming: largest heading test ratio"),
    ("COM_POS_FS_DELAY", 1.0, 0.0, 100.0, "s", "position loss this long after its last aiding: failsafe"),
    ("COM_POS_FS_EPH", 5.0, 0.0, 400.0, "m", "horizontal accuracy beyond which the position is invalid"),
    ("COM_FAIL_ACT_T", 5.0, 0.0, 25.0, "s", "hold this long after a failsafe triggers before its action (PX4's)"),
    ("SYS_FAILURE_EN", 0, 0, 1, "", "accept MAV_CMD_INJECT_FAILURE (1) or deny it (0), as PX4", True),
)

GPS_TIMEOUT_US = 500_000  # EKF2: no GPS fused for 0.5 s -> GPS fusion stops (dead reckoning)
GPS_HEALTHY_US = 10_000_000  # EKF2: GPS checks must pass for 10 s before GPS is used
ALIGN_US = 1_000_000  # tilt and heading from 1 s of IMU and magnetometer at rest
AUX_PERIOD_US = 40_000  # baro and heading fused at 25 Hz (gazebo: baro 50 Hz, magnetometer 20 Hz)


@dataclass(frozen=True)
class EkfConfig:
    """The filter's tuning read from the parameter table."""

    predict_us: int
    gyro_noise: float
    accel_noise: float
    gyro_bias_noise: float
    accel_bias_noise: float
    gps_p_noise: float
    gps_p_tau_s: float
    gps_v_noise: float
    baro_noise: float
    head_noise: float
    declination_rad: float
    gps_p_gate: float
    gps_v_gate: float
    baro_gate: float
    hdg_gate: float
    req_nsats: int
    req_eph: float
    req_epv: float

    @classmethod
    def from_params(cls, p) -> EkfConfig:
        return cls(int(p["EKF2_PREDICT_US"]), p["EKF2_GYR_NOISE"], p["EKF2_ACC_NOISE"], p["EKF2_GYR_B_NOISE"],
                   p["EKF2_ACC_B_NOISE"], p["EKF2_GPS_P_NOISE"], p["EKF2_GPS_P_TAU"], p["EKF2_GPS_V_NOISE"],
                   p["EKF2_BARO_NOISE"], p["EKF2_HEAD_NOISE"], math.radians(p["EKF2_MAG_DECL"]),
                   p["EKF2_GPS_P_GATE"], p["EKF2_GPS_V_GATE"], p["EKF2_BARO_GATE"], p["EKF2_HDG_GATE"],
                   int(p["EKF2_REQ_NSATS"]), p["EKF2_REQ_EPH"], p["EKF2_REQ_EPV"])
