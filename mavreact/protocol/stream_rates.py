"""Telemetry stream rates of a vehicle's links: one table per profile, shared by the vehicle
(``mavreact.vehicle.link.streams`` builds and schedules the messages) and the ground side (the
bus bridge asks for the normal rates of what the fleet profile leaves off).

``NORMAL_RATES`` are PX4 SITL's "normal"/"onboard" rates, what a GCS or API link streams;
0 Hz: off until a ground station asks (SET_MESSAGE_INTERVAL). PX4's onboard link streams
HIGHRES_IMU at 50 Hz; SCALED_IMU and RAW_IMU only on request.
"""
from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

# message name -> default rate Hz of the normal profile
NORMAL_RATES = {
    "HEARTBEAT": 1.0,
    "SYS_STATUS": 1.0,
    "FENCE_STATUS": 1.0,
    "ATTITUDE": 50.0,
    "ATTITUDE_QUATERNION": 50.0,
    "LOCAL_POSITION_NED": 30.0,
    "GLOBAL_POSITION_INT": 10.0,
    "GPS_RAW_INT": 5.0,
    "VFR_HUD": 4.0,
    "HOME_POSITION": 0.5,
    "EXTENDED_SYS_STATE": 1.0,
    "SERVO_OUTPUT_RAW": 10.0,
    "MISSION_CURRENT": 1.0,
    "NAMED_VALUE_FLOAT": 10.0,
    "NAMED_VALUE_INT": 1.0,
    "POSITION_TARGET_LOCAL_NED": 10.0,
    "NAV_CONTROLLER_OUTPUT": 2.0,
    "ESTIMATOR_STATUS": 1.0,
    "ORBIT_EXECUTION_STATUS": 2.0,
    "BATTERY_STATUS": 1.0,
    "TERRAIN_REPORT": 0.5,
    "HIGHRES_IMU": 50.0,
    "SCALED_IMU": 0.0,
    "RAW_IMU": 0.0,
}

# The fleet profile of the bus link (PX4's "minimal" / "low_bandwidth" modes, sized for what the
# fleet dashboard draws: mavreact.dashboard.tracker reads these): a few messages at a few Hz,
# about 20 frames a second where the "normal" profile sends about 290. Every other stream is off
# until a ground tool asks for it (SET_MESSAGE_INTERVAL on the bus), as QGroundControl asks.
FLEET_RATES = {
    "HEARTBEAT": 1.0,
    "SYS_STATUS": 1.0,
    "EXTENDED_SYS_STATE": 1.0,
    "GLOBAL_POSITION_INT": 2.0,
    "LOCAL_POSITION_NED": 2.0,
    "ATTITUDE": 2.0,
    "HOME_POSITION": 0.5,
    "MISSION_CURRENT": 1.0,
    "FENCE_STATUS": 1.0,
    "ESTIMATOR_STATUS": 0.5,
    "SERVO_OUTPUT_RAW": 1.0,
    "NAMED_VALUE_FLOAT": 1.0,
    "POSITION_TARGET_LOCAL_NED": 1.0,
    "NAV_CONTROLLER_OUTPUT": 1.0,
    "BATTERY_STATUS": 0.5,
}

# profile name -> {stream: default rate Hz} (None: NORMAL_RATES)
PROFILES = {"normal": None, "fleet": FLEET_RATES}


def profile_rates(profile: str) -> dict | None:
    """The default rates of ``profile`` (``PROFILES``); ``ValueError`` naming the choices."""
    if profile not in PROFILES:
        raise ValueError(f"stream profile {profile!r}: expected one of {', '.join(PROFILES)}")
    return PROFILES[profile]


STREAM_MSG_ID = {name: getattr(mavlink, f"MAVLINK_MSG_ID_{name}") for name in NORMAL_RATES}
