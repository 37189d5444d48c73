"""The payload's part of the ground link: which commands the camera component answers, and
the gimbal manager's set-point messages (``GIMBAL_MANAGER_SET_ATTITUDE``, MAVSDK's stream
mode, and ``GIMBAL_MANAGER_SET_PITCHYAW``), declared in ``MESSAGES``. Handlers are
``handler(ctx, inbound)``, as in ``mavreact.vehicle.link.handlers``; set-points pass the signing rule first and are dropped otherwise.
"""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from .commands import CAMERA_COMMANDS
from .messages import CAMERA_COMPID, GIMBAL_DEVICE_ID, WINCH_COMPID
from .service import CAMERA_MESSAGES, MSG_NAME

MAV_COMP_ID_AUTOPILOT1 = 1


def camera_answers(cmd) -> bool:
    """Does the camera component (compid 100) act on ``cmd`` (else it answers UNSUPPORTED)?"""
    if cmd.command not in CAMERA_COMMANDS:
        return False
    if cmd.command in (mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL):
        p1 = cmd.params[0]
        return isinstance(p1, (int, float)) and math.isfinite(p1) and MSG_NAME.get(int(p1)) in CAMERA_MESSAGES
    return True


def winch_answers(cmd) -> bool:
    """The payload-delivery component (compid 169, MAV_COMP_ID_WINCH, where MAVSDK's winch and
    gripper plugins send): the winch and the gripper."""
    return cmd.command in (mavlink.MAV_CMD_DO_WINCH, mavlink.MAV_CMD_DO_GRIPPER)


# the vehicle's components besides the autopilot: compid -> does it act on this command?
COMPONENTS = {CAMERA_COMPID: camera_answers, WINCH_COMPID: winch_answers}


def _for_manager(ctx, msg) -> bool:
    return (msg.target_system in (0, ctx.sysid) and msg.target_component in (0, MAV_COMP_ID_AUTOPILOT1)
            and msg.gimbal_device_id in (0, GIMBAL_DEVICE_ID, mavlink.MAV_COMP_ID_GIMBAL))


def gimbal_manager_set_attitude(ctx, inbound) -> None:
    msg = inbound.msg
    if not _for_manager(ctx, msg) or not ctx.write_allowed(inbound):
        return
    from sitl.quaternion import to_euler
    q = tuple(msg.q)
    lock = bool(msg.flags & mavlink.GIMBAL_MANAGER_FLAGS_YAW_LOCK)
    pl = ctx.payload
    if all(math.isfinite(x) for x in q) and any(q):
        _, pitch, yaw = to_euler(q)
        pl.roi_ned_m, pl.roi_next_waypoint = None, False
        pl.gimbal.set_angles(math.degrees(pitch), math.degrees(yaw), lock)
    elif math.isfinite(msg.angular_velocity_y) or math.isfinite(msg.angular_velocity_z):
        pl.roi_ned_m, pl.roi_next_waypoint = None, False
        pl.gimbal.set_rates(math.degrees(msg.angular_velocity_y) if math.isfinite(msg.angular_velocity_y) else 0.0,
                            math.degrees(msg.angular_velocity_z) if math.isfinite(msg.angular_velocity_z) else 0.0)


def gimbal_manager_set_pitchyaw(ctx, inbound) -> None:
    msg = inbound.msg
    if not _for_manager(ctx, msg) or not ctx.write_allowed(inbound):
        return
    pl = ctx.payload
    lock = bool(msg.flags & mavlink.GIMBAL_MANAGER_FLAGS_YAW_LOCK)
    if math.isfinite(msg.pitch) or math.isfinite(msg.yaw):
        pl.roi_ned_m, pl.roi_next_waypoint = None, False
        pl.gimbal.set_angles(math.degrees(msg.pitch) if math.isfinite(msg.pitch) else None,
                             math.degrees(msg.yaw) if math.isfinite(msg.yaw) else None, lock)
    elif math.isfinite(msg.pitch_rate) or math.isfinite(msg.yaw_rate):
        pl.roi_ned_m, pl.roi_next_waypoint = None, False
        pl.gimbal.set_rates(math.degrees(msg.pitch_rate) if math.isfinite(msg.pitch_rate) else 0.0,
                            math.degrees(msg.yaw_rate) if math.isfinite(msg.yaw_rate) else 0.0)


MESSAGES = {
    "GIMBAL_MANAGER_SET_ATTITUDE": gimbal_manager_set_attitude,
    "GIMBAL_MANAGER_SET_PITCHYAW": gimbal_manager_set_pitchyaw,
}
