"""MAVLink messages of the payload: the camera component's and the gimbal manager's.

Pure builders: each takes the payload's state and returns a pymavlink message. The camera is
its own component (``CAMERA_COMPID``, MAV_COMP_ID_CAMERA), as MAVSDK's camera plugin and
QGroundControl's camera manager expect it: every component that sends a heartbeat is asked
for ``CAMERA_INFORMATION``, and a camera is listed once it answers. The gimbal manager is
the autopilot itself (compid 1), managing a gimbal that is not a MAVLink device (gimbal device
id ``GIMBAL_DEVICE_ID`` = 1), as PX4's gimbal module with ``MNT_MODE_OUT`` = AUX.
"""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from mavreact.protocol import codec

from .camera import CAMERA_MODE_VIDEO
from .gimbal import PITCH_MAX_DEG, PITCH_MIN_DEG, YAW_MAX_DEG, YAW_MIN_DEG

CAMERA_COMPID = mavlink.MAV_COMP_ID_CAMERA  # 100
WINCH_COMPID = mavlink.MAV_COMP_ID_WINCH  # 169: the winch and the gripper, where MAVSDK's plugins send
GIMBAL_DEVICE_ID = 1  # a non-MAVLink gimbal on the autopilot (1..6)

# The simulated camera: a 1-inch 20 MP sensor behind an 8.8 mm lens (the Sony RX100's numbers,
# a camera in QGroundControl's survey list): 13.2 x 8.8 mm, 5472 x 3648 px.
VENDOR = "mavreact"
MODEL = "sim-camera-20mp"
FOCAL_LENGTH_MM = 8.8
SENSOR_W_MM, SENSOR_H_MM = 13.2, 8.8
RESOLUTION_W_PX, RESOLUTION_H_PX = 5472, 3648
STORAGE_MIB = 64 * 1024.0
IMAGE_MIB = 8.0

CAMERA_FLAGS = (mavlink.CAMERA_CAP_FLAGS_CAPTURE_IMAGE | mavlink.CAMERA_CAP_FLAGS_CAPTURE_VIDEO
                | mavlink.CAMERA_CAP_FLAGS_HAS_MODES | mavlink.CAMERA_CAP_FLAGS_CAN_CAPTURE_IMAGE_IN_VIDEO_MODE
                | mavlink.CAMERA_CAP_FLAGS_CAN_CAPTURE_VIDEO_IN_IMAGE_MODE)
GIMBAL_MANAGER_CAPS = (mavlink.GIMBAL_MANAGER_CAP_FLAGS_HAS_NEUTRAL | mavlink.GIMBAL_MANAGER_CAP_FLAGS_HAS_ROLL_LOCK
                       | mavlink.GIMBAL_MANAGER_CAP_FLAGS_HAS_PITCH_AXIS
                       | mavlink.GIMBAL_MANAGER_CAP_FLAGS_HAS_PITCH_FOLLOW
                       | mavlink.GIMBAL_MANAGER_CAP_FLAGS_HAS_PITCH_LOCK | mavlink.GIMBAL_MANAGER_CAP_FLAGS_HAS_YAW_AXIS
                       | mavlink.GIMBAL_MANAGER_CAP_FLAGS_HAS_YAW_FOLLOW | mavlink.GIMBAL_MANAGER_CAP_FLAGS_HAS_YAW_LOCK
                       | mavlink.GIMBAL_MANAGER_CAP_FLAGS_SUPPORTS_INFINITE_YAW
                       | mavlink.GIMBAL_MANAGER_CAP_FLAGS_CAN_POINT_LOCATION_GLOBAL)


def _chars(text: str, n: int) -> list[int]:
    data = text.encode("ascii")[:n]
    return list(data) + [0] * (n - len(data))


def _ms(t_s: float) -> int:
    return codec.usec_to_ms_u32(int(t_s * 1e6))


# ------------------------------------------------------------------ camera (compid 100)
def camera_heartbeat(base_mode: int = 0, custom_mode: int = 0):
    """The camera's HEARTBEAT. It carries the autopilot's custom mode (without the armed bit):
    MAVSDK's follow-me plugin reads the mode from every HEARTBEAT of the system, and one with
    mode 0 would end follow-me on the ground station's side (``set_target_location``: NOT_ACTIVE)."""
    return mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_CAMERA, mavlink.MAV_AUTOPILOT_INVALID, base_mode,
                                             custom_mode, mavlink.MAV_STATE_ACTIVE, 3)


def camera_information(t_s: float):
    return mavlink.MAVLink_camera_information_message(
        _ms(t_s), _chars(VENDOR, 32), _chars(MODEL, 32), 0x01000000, FOCAL_LENGTH_MM, SENSOR_W_MM, SENSOR_H_MM,
        RESOLUTION_W_PX, RESOLUTION_H_PX, 0, CAMERA_FLAGS, 0, b"", 0, 0)


def camera_settings(t_s: float, camera):
    return mavlink.MAVLink_camera_settings_message(_ms(t_s), camera.mode, 1.0, math.nan)


def camera_capture_status(t_s: float, camera):
    if camera.capturing_interval:
        image_status = 3 if camera.image_count else 2  # interval set and running (3: a picture is being written)
    else:
        image_status = 0
    video = 1 if camera.video_since_s is not None else 0
    interval = camera.interval_s or 0.0
    return mavlink.MAVLink_camera_capture_status_message(
        _ms(t_s), image_status, video, interval, int(camera.recording_time_s(t_s) * 1000), _available_mib(camera),
        camera.image_count)


def _available_mib(camera) -> float:
    return max(0.0, STORAGE_MIB - IMAGE_MIB * camera.image_count)


def storage_information(t_s: float, camera):
    used = STORAGE_MIB - _available_mib(camera)
    return mavlink.MAVLink_storage_information_message(
        _ms(t_s), 1, 1, mavlink.STORAGE_STATUS_READY, STORAGE_MIB, used, STORAGE_MIB - used, 90.0, 60.0,
        mavlink.STORAGE_TYPE_MICROSD, b"sim-sd", mavlink.STORAGE_USAGE_FLAG_SET | mavlink.STORAGE_USAGE_FLAG_PHOTO
        | mavlink.STORAGE_USAGE_FLAG_VIDEO)


def camera_image_captured(capture, boot_utc_us: int):
    return mavlink.MAVLink_camera_image_captured_message(
        _ms(capture.t_s), boot_utc_us + int(capture.t_s * 1e6), 0, codec.deg_to_e7(capture.lat_deg),
        codec.deg_to_e7(capture.lon_deg), codec.m_to_mm(capture.alt_m), codec.m_to_mm(capture.rel_alt_m),
        list(capture.q), capture.index, 1, capture.file_name.encode("ascii"))


def camera_trigger(capture):
    """From the autopilot, as PX4's camera_trigger sends it (trigger sequence = image index)."""
    return mavlink.MAVLink_camera_trigger_message(int(capture.t_s * 1e6), capture.index)


def video_mode(camera) -> bool:
    return camera.mode == CAMERA_MODE_VIDEO


# ------------------------------------------------------------------ gimbal manager (compid 1)
def gimbal_manager_information(t_s: float):
    r = math.radians
    return mavlink.MAVLink_gimbal_manager_information_message(
        _ms(t_s), GIMBAL_MANAGER_CAPS, GIMBAL_DEVICE_ID, 0.0, 0.0, r(PITCH_MIN_DEG), r(PITCH_MAX_DEG),
        r(YAW_MIN_DEG), r(YAW_MAX_DEG))


def gimbal_device_information(t_s: float):
    r = math.radians
    caps = GIMBAL_MANAGER_CAPS & 0xFFFF
    return mavlink.MAVLink_gimbal_device_information_message(
        _ms(t_s), b"mavreact", b"sim-gimbal-2axis", b"", 0x01000000, 0, 0, caps, 0, 0.0, 0.0,
        r(PITCH_MIN_DEG), r(PITCH_MAX_DEG), r(YAW_MIN_DEG), r(YAW_MAX_DEG), GIMBAL_DEVICE_ID)


def gimbal_manager_status(t_s: float, gimbal, primary: tuple[int, int], secondary: tuple[int, int]):
    flags = mavlink.GIMBAL_MANAGER_FLAGS_ROLL_LOCK | mavlink.GIMBAL_MANAGER_FLAGS_PITCH_LOCK
    if gimbal.yaw_lock:
        flags |= mavlink.GIMBAL_MANAGER_FLAGS_YAW_LOCK
    return mavlink.MAVLink_gimbal_manager_status_message(_ms(t_s), flags, GIMBAL_DEVICE_ID, primary[0], primary[1],
                                                         secondary[0], secondary[1])


def gimbal_device_attitude_status(t_s: float, gimbal):
    """The mount's attitude relative to the vehicle (yaw in the vehicle frame), with the
    yaw relative to the vehicle in ``delta_yaw`` too."""
    flags = (mavlink.GIMBAL_DEVICE_FLAGS_ROLL_LOCK | mavlink.GIMBAL_DEVICE_FLAGS_PITCH_LOCK
             | mavlink.GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME)
    if gimbal.yaw_lock:
        flags |= mavlink.GIMBAL_DEVICE_FLAGS_YAW_LOCK
    r = math.radians
    return mavlink.MAVLink_gimbal_device_attitude_status_message(
        0, 0, _ms(t_s), flags, list(gimbal.quaternion()), 0.0, r(gimbal.pitch_rate_deg_s), r(gimbal.yaw_rate_deg_s),
        0, r(gimbal.yaw_deg), r(gimbal.yaw_rate_deg_s), GIMBAL_DEVICE_ID)


def winch_status(t_s: float, winch):
    status = mavlink.MAV_WINCH_STATUS_HEALTHY
    if winch.speed_m_s > 0:
        status |= mavlink.MAV_WINCH_STATUS_MOVING
    if winch.locked and winch.target_m is None:
        status |= mavlink.MAV_WINCH_STATUS_CLUTCH_ENGAGED
    if winch.length_m <= 0.0:
        status |= mavlink.MAV_WINCH_STATUS_FULLY_RETRACTED
    return mavlink.MAVLink_winch_status_message(int(t_s * 1e6), winch.length_m, winch.speed_m_s, 0.0, 0.0, 0.0, 0,
                                                status)
