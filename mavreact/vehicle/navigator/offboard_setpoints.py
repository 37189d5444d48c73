"""Offboard set-point messages: SET_POSITION_TARGET_LOCAL_NED, SET_POSITION_TARGET_GLOBAL_INT
and SET_ATTITUDE_TARGET, read as PX4's ``mavlink_receiver`` reads them and handed to the
autopilot in local NED (``offboard``). A refused write (signing) is dropped, as PX4 drops it;
absurd values (NaN, out of range) raise ValueError, which the vehicle counts as rejected.
"""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from mavreact.control.attitude import AttitudeTarget, max_thrust_n
from mavreact.control.law import WORLD_GRAVITY_M_S2
from mavreact.protocol import codec
from mavreact.vehicle.navigator import offboard
from sitl.quaternion import to_euler

MAV_COMP_ID_AUTOPILOT1 = 1
MAX_SETPOINT_M = 1e5
MAX_SETPOINT_M_S = 100.0
MAX_SETPOINT_M_S2 = 100.0
MAX_SETPOINT_YAW_RAD = 100.0  # any angle is within 2 pi; a larger one is not a heading but bad input
GLOBAL_FRAMES = (mavlink.MAV_FRAME_GLOBAL_INT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                 mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT)


def _for_me(ctx, msg) -> bool:
    return msg.target_system in (0, ctx.sysid) and msg.target_component in (0, MAV_COMP_ID_AUTOPILOT1)


_POS_IGNORE = 0b111
_VEL_IGNORE = 0b111 << 3
_ACC_IGNORE = 0b111 << 6
_FORCE = 1 << 9
_YAW_IGNORE = 1 << 10
_YAW_RATE_IGNORE = 1 << 11
_ATT_RATES_IGNORE = 0b111  # SET_ATTITUDE_TARGET: body roll, pitch, yaw rate
_ATT_THROTTLE_IGNORE = 1 << 6
_ATT_ATTITUDE_IGNORE = 1 << 7
MAX_SETPOINT_RATE_RAD_S = 100.0


def _vec(values, limit):
    if not all(math.isfinite(x) and abs(x) <= limit for x in values):
        raise ValueError(f"set-point {values!r} is not finite or exceeds {limit:g}")
    return tuple(float(x) for x in values)


def _fields(msg, pos):
    """``(pos, vel, acc, yaw, yaw_rate)`` of a SET_POSITION_TARGET_* by its type_mask (None: ignored)."""
    mask = msg.type_mask
    pos = None if mask & _POS_IGNORE == _POS_IGNORE else pos()
    vel = None if mask & _VEL_IGNORE == _VEL_IGNORE else _vec((msg.vx, msg.vy, msg.vz), MAX_SETPOINT_M_S)
    acc = None if mask & _ACC_IGNORE == _ACC_IGNORE else _vec((msg.afx, msg.afy, msg.afz), MAX_SETPOINT_M_S2)
    yaw = yaw_rate = None
    if not mask & _YAW_IGNORE:
        if not (math.isfinite(msg.yaw) and abs(msg.yaw) <= MAX_SETPOINT_YAW_RAD):
            raise ValueError(f"set-point yaw {msg.yaw!r} rad is not finite or exceeds {MAX_SETPOINT_YAW_RAD:g}")
        yaw = float(msg.yaw)
    elif not mask & _YAW_RATE_IGNORE:
        if not (math.isfinite(msg.yaw_rate) and abs(msg.yaw_rate) <= MAX_SETPOINT_RATE_RAD_S):
            raise ValueError(f"set-point yaw rate {msg.yaw_rate!r} rad/s is not finite or exceeds "
                             f"{MAX_SETPOINT_RATE_RAD_S:g}")
        yaw_rate = float(msg.yaw_rate)
    return pos, vel, acc, yaw, yaw_rate


def set_position_target_local_ned(ctx, inbound) -> None:
    msg = inbound.msg
    if not _for_me(ctx, msg) or not ctx.write_allowed(inbound):
        return
    if msg.coordinate_frame not in offboard.SUPPORTED_FRAMES or msg.type_mask & _FORCE:
        ctx.reject()
        return
    pos, vel, acc, yaw, yaw_rate = _fields(msg, lambda: _vec((msg.x, msg.y, msg.z), MAX_SETPOINT_M))
    state = ctx.autopilot.state
    if state is None:
        return  # no position to refer a set-point to yet
    pos, vel, acc = offboard.to_local(msg.coordinate_frame, pos, vel, acc, state.pos_ned_m, to_euler(state.q)[2])
    if pos is None and vel is None and acc is None:
        ctx.reject()  # nothing to fly (a position in a body frame is ignored, as PX4 does)
        return
    ctx.autopilot.offboard_setpoint(pos, vel, acc, yaw, ctx.wall(), yaw_rate)


def set_position_target_global_int(ctx, inbound) -> None:
    """The global set-point (MAVSDK's ``set_position_global``): latitude/longitude with an AMSL
    (GLOBAL_INT), above-home (RELATIVE_ALT_INT) or above-ground (TERRAIN_ALT_INT: the ground
    here is the origin's altitude) altitude; velocity and acceleration NED."""
    msg = inbound.msg
    if not _for_me(ctx, msg) or not ctx.write_allowed(inbound):
        return
    if msg.coordinate_frame not in GLOBAL_FRAMES or msg.type_mask & _FORCE:
        ctx.reject()
        return

    def local_position():
        lat, lon, alt = codec.e7_to_deg(msg.lat_int), codec.e7_to_deg(msg.lon_int), float(msg.alt)
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0 and math.isfinite(alt) and abs(alt) < 20000.0):
            raise ValueError(f"global set-point {lat!r}, {lon!r}, {alt!r} is out of range")
        if msg.coordinate_frame == mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT:
            alt += ctx.home_alt_m()
        elif msg.coordinate_frame == mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT:
            alt += ctx.origin.alt_m
        return _vec(ctx.estimator.frame.to_ned(lat, lon, alt), MAX_SETPOINT_M)

    pos, vel, acc, yaw, yaw_rate = _fields(msg, local_position)
    if ctx.autopilot.state is None:
        return
    if pos is None and vel is None and acc is None:
        ctx.reject()
        return
    ctx.autopilot.offboard_setpoint(pos, vel, acc, yaw, ctx.wall(), yaw_rate)


def set_attitude_target(ctx, inbound) -> None:
    """SET_ATTITUDE_TARGET: attitude (q) or body rates, with normalised thrust [0, 1]."""
    msg = inbound.msg
    if not _for_me(ctx, msg) or not ctx.write_allowed(inbound):
        return
    mask = msg.type_mask
    q = None
    if not mask & _ATT_ATTITUDE_IGNORE:
        q = tuple(float(x) for x in msg.q)
        norm = math.sqrt(sum(x * x for x in q)) if all(math.isfinite(x) for x in q) else 0.0
        if norm < 1e-3:
            ctx.reject()  # PX4 drops the whole message (and it is no offboard signal)
            return
        q = tuple(x / norm for x in q)
    rates = None
    if mask & _ATT_RATES_IGNORE != _ATT_RATES_IGNORE:
        rates = _vec((0.0 if mask & 1 else msg.body_roll_rate, 0.0 if mask & 2 else msg.body_pitch_rate,
                      0.0 if mask & 4 else msg.body_yaw_rate), MAX_SETPOINT_RATE_RAD_S)
    if q is None and rates is None:
        ctx.reject()
        return
    p = ctx.params
    if mask & _ATT_THROTTLE_IGNORE:
        thrust_n = p.mass_kg * WORLD_GRAVITY_M_S2  # no thrust given: hover
    else:
        if not (math.isfinite(msg.thrust) and 0.0 <= msg.thrust <= 1.0):
            raise ValueError(f"attitude set-point thrust {msg.thrust!r} is outside [0, 1]")
        thrust_n = float(msg.thrust) * max_thrust_n(p.mixer_geometry)
    ctx.autopilot.offboard_attitude(AttitudeTarget(q, rates, thrust_n), ctx.wall())


MESSAGES = {
    "SET_POSITION_TARGET_LOCAL_NED": set_position_target_local_ned,
    "SET_POSITION_TARGET_GLOBAL_INT": set_position_target_global_int,
    "SET_ATTITUDE_TARGET": set_attitude_target,
}
