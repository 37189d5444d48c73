"""MAV_CMD dispatch: COMMAND_LONG and COMMAND_INT normalised to one ``Command``, looked up in
the vehicle's registry (``mavreact.vehicle.link.registry``: MAV_CMD -> handler), answered with
COMMAND_ACK. Unknown commands are UNSUPPORTED. ``COMMANDS`` are the autopilot's own.

A handler is ``handler(ctx, cmd, link) -> (MavResult, reason)`` (``link``: the one to answer on;
None for a mission's DO item); a non-empty reason on a refusal is also sent as a STATUSTEXT, as PX4 does.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from pymavlink.dialects.v20 import common as mavlink

from mavreact.protocol import codec
from mavreact.protocol.modes import MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, FlightMode, mode_from_px4
from mavreact.vehicle.commander.state_machine import MavResult
from mavreact.vehicle.link.streams import MSG_NAME

FORCE_MAGIC = 21196
MAV_FRAME_GLOBAL = mavlink.MAV_FRAME_GLOBAL
RELATIVE_FRAMES = (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)


class Command(NamedTuple):
    command: int
    params: tuple  # param1..param7; for COMMAND_INT param5/6 are lat/lon in degrees
    frame: int
    is_int: bool
    confirmation: int = 0
    source: tuple = (0, 0)  # (sysid, compid) of the sender; (0, 0) for a mission item


def from_command_long(msg) -> Command:
    return Command(msg.command, (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7),
                   MAV_FRAME_GLOBAL, False, msg.confirmation, (msg.get_srcSystem(), msg.get_srcComponent()))


def from_command_int(msg) -> Command:
    """As PX4's MavlinkReceiver::handle_message_command_int: x and y in degE7, or both INT32_MAX
    for "none given" (QGroundControl's change of altitude sends DO_REPOSITION so), read as NaN
    (param5/6 of COMMAND_LONG), which every handler reads as "the current one"."""
    none = msg.x == codec.INT32_MAX and msg.y == codec.INT32_MAX
    lat, lon = (math.nan, math.nan) if none else (codec.e7_to_deg(msg.x), codec.e7_to_deg(msg.y))
    return Command(msg.command, (msg.param1, msg.param2, msg.param3, msg.param4, lat, lon, msg.z), msg.frame, True, 0,
                   (msg.get_srcSystem(), msg.get_srcComponent()))


def from_mission_item(item) -> Command:
    """A mission's DO item as the command COMMAND_INT would carry (lat/lon in degrees for
    global frames), so that one handler serves both (PX4's navigator publishes a
    ``vehicle_command`` for each)."""
    from mavreact.mission.items import GLOBAL_FRAMES
    x, y = (codec.e7_to_deg(item.x), codec.e7_to_deg(item.y)) if item.frame in GLOBAL_FRAMES else (item.x, item.y)
    return Command(item.command, (item.param1, item.param2, item.param3, item.param4, x, y, item.z), item.frame, True)


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


# ------------------------------------------------------------------ handlers
def arm_disarm(ctx, cmd: Command, link):
    p1, p2 = cmd.params[0], cmd.params[1]
    force = p2 == FORCE_MAGIC
    if p1 == 1:
        refusal = ctx.battery.arming_refusal() if not force else None
        if refusal is not None and not ctx.autopilot.armed:
            return MavResult.DENIED, refusal
        return ctx.autopilot.arm(force, ctx.sim_alive())
    if p1 == 0:
        return ctx.autopilot.disarm(force)
    ctx.reject()
    return MavResult.DENIED, f"arm/disarm: param1 must be 0 or 1, got {p1!r}"


def nav_takeoff(ctx, cmd: Command, link):
    alt = cmd.params[6]
    rel = None
    if isinstance(alt, float) and math.isinf(alt):
        ctx.reject()
        return MavResult.DENIED, "takeoff denied: altitude is infinite"
    if _finite(alt):
        home_alt = ctx.home_alt_m()
        if cmd.frame in RELATIVE_FRAMES:
            rel = alt
        elif alt > home_alt:
            rel = alt - home_alt  # PX4: param7 is AMSL
        else:
            rel = alt  # below home AMSL: read as above home (ArduPilot / MAVProxy style)
            ctx.statustext(f"takeoff altitude {alt:g} m read as above home", 6)
    return ctx.autopilot.takeoff(rel)


def nav_land(ctx, cmd, link):
    return ctx.autopilot.land()


def nav_return(ctx, cmd, link):
    return ctx.autopilot.return_to_launch()


def nav_loiter_unlim(ctx, cmd, link):
    return ctx.set_mode(FlightMode.HOLD)


def do_set_mode(ctx, cmd: Command, link):
    base, main, sub = cmd.params[0], cmd.params[1], cmd.params[2]
    if not (_finite(base) and _finite(main) and _finite(sub)):
        ctx.reject()
        return MavResult.DENIED, "set mode: parameters must be finite"
    if not int(base) & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return MavResult.UNSUPPORTED, "set mode: only PX4 custom modes are supported"
    mode = mode_from_px4(int(main), int(sub))
    if mode is None:
        if not (0 <= main <= 12 and 0 <= sub <= 12):
            ctx.reject()  # not a PX4 mode number at all
        return MavResult.DENIED, f"set mode: PX4 mode {int(main)}/{int(sub)} is not available (no RC)"
    return ctx.set_mode(mode)


def do_reposition(ctx, cmd: Command, link):
    speed, flags, _, yaw_deg, lat, lon, alt = cmd.params
    state = ctx.autopilot.state
    if state is None:
        return MavResult.TEMPORARILY_REJECTED, "reposition: no position yet"
    cur = ctx.estimator.frame.to_geodetic(state.pos_ned_m)
    lat = lat if _finite(lat) and (lat != 0 or lon != 0) else cur[0]
    lon = lon if _finite(lon) and (cmd.params[4] != 0 or cmd.params[5] != 0) else cur[1]
    if _finite(alt):
        alt_amsl = alt + ctx.home_alt_m() if cmd.frame in RELATIVE_FRAMES else alt
    else:
        alt_amsl = cur[2]
    if not (-90 <= lat <= 90 and -180 <= lon <= 180 and abs(alt_amsl) < 20000):
        return MavResult.DENIED, "reposition: target out of range"
    target = ctx.estimator.frame.to_ned(lat, lon, alt_amsl)
    if math.hypot(target[0] - state.pos_ned_m[0], target[1] - state.pos_ned_m[1]) > 10000:
        return MavResult.DENIED, "reposition: target more than 10 km away"
    yaw = math.radians(yaw_deg) if _finite(yaw_deg) else None
    return ctx.autopilot.reposition(target, speed if _finite(speed) and speed > 0 else None, yaw)


def set_message_interval(ctx, cmd: Command, link):
    """On the link the command came in on only, as PX4 sets the stream of the mavlink instance
    that received it (``MavlinkReceiver::set_message_interval``): a ground tool that asks for a
    stream gets it on its link, at its rate, and the other links keep theirs."""
    msg_id, interval = cmd.params[0], cmd.params[1]
    if not (_finite(msg_id) and _finite(interval)):
        return MavResult.DENIED, ""
    name = MSG_NAME.get(int(msg_id))
    schedules = ctx.streams(link)
    if name == "HEARTBEAT" and not all(0 <= interval <= s.default_interval_us(name) for s in schedules):
        # the link's liveness: every ground station on the link would lose the vehicle. PX4
        # refuses any HEARTBEAT interval (FAILED); a faster beat is harmless and tests use it
        return MavResult.FAILED, "message interval: the HEARTBEAT cannot be slowed or stopped"
    if name is None:
        return (MavResult.ACCEPTED, "") if ctx.payload.set_interval(int(msg_id), interval, link) else (MavResult.UNSUPPORTED, "")
    if not all([s.set_interval(name, interval) for s in schedules]):
        return MavResult.UNSUPPORTED, ""
    return MavResult.ACCEPTED, ""


def get_message_interval(ctx, cmd: Command, link):
    """The interval of the stream on the link the request came in on."""
    if not _finite(cmd.params[0]):
        return MavResult.UNSUPPORTED, ""
    msg_id = int(cmd.params[0])
    name = MSG_NAME.get(msg_id)
    schedules = ctx.streams(link)
    schedule = schedules[0] if schedules else None
    if name is not None and schedule is not None and name in schedule.streams:
        interval = schedule.interval_us(name)
    else:
        interval = ctx.payload.interval_us(msg_id)  # the camera's and gimbal's streams, set as the autopilot's
        if interval is None:
            return MavResult.UNSUPPORTED, ""
    ctx.send(mavlink.MAVLink_message_interval_message(msg_id, interval), link)
    return MavResult.ACCEPTED, ""


def request_message(ctx, cmd: Command, link):
    if not _finite(cmd.params[0]):
        return MavResult.DENIED, ""
    name = MSG_NAME.get(int(cmd.params[0]))
    if name is None:
        sent = ctx.payload.request(int(cmd.params[0]), cmd.params, link)  # the camera's and gimbal's messages
        if sent is None:
            return MavResult.UNSUPPORTED, ""
        return (MavResult.ACCEPTED, "") if sent else (MavResult.TEMPORARILY_REJECTED, "")
    if not ctx.send_named(name, link):
        return MavResult.TEMPORARILY_REJECTED, ""
    return MavResult.ACCEPTED, ""


def do_set_home(ctx, cmd: Command, link):
    """MAV_CMD_DO_SET_HOME as PX4's commander: param1 = 1 the current position, else the point
    param5/6/7 (lat, lon, altitude AMSL, or above the current home in a relative frame), all
    finite or DENIED; no position yet: TEMPORARILY_REJECTED. A mission's DO_SET_HOME comes here."""
    state = ctx.autopilot.state
    if state is None:
        return MavResult.TEMPORARILY_REJECTED, "set home: no position yet"
    use_current, lat, lon, alt = cmd.params[0], cmd.params[4], cmd.params[5], cmd.params[6]
    if _finite(use_current) and use_current > 0.5:
        home = tuple(state.pos_ned_m)
    else:
        if not (_finite(lat) and _finite(lon) and _finite(alt)):
            return MavResult.DENIED, "set home: latitude, longitude and altitude must be finite (or param1 = 1: here)"
        if not (-90 <= lat <= 90 and -180 <= lon <= 180 and abs(alt) < 20000):
            return MavResult.DENIED, "set home: position out of range"
        alt_amsl = alt + ctx.home_alt_m() if cmd.frame in RELATIVE_FRAMES else alt
        home = tuple(ctx.estimator.frame.to_ned(lat, lon, alt_amsl))
    ctx.autopilot.home_ned_m = home
    lat_h, lon_h, alt_h = ctx.estimator.frame.to_geodetic(home)
    ctx.statustext(f"home set: {lat_h:.7f}, {lon_h:.7f}, {alt_h:.1f} m AMSL", 6)
    ctx.send_named("HOME_POSITION")  # every link sees the new home at once, as PX4 publishes it
    return MavResult.ACCEPTED, ""


def request_capabilities(ctx, cmd, link):
    ctx.send_named("AUTOPILOT_VERSION", link)
    return MavResult.ACCEPTED, ""


def get_home_position(ctx, cmd, link):
    if not ctx.send_named("HOME_POSITION", link):
        return MavResult.TEMPORARILY_REJECTED, ""
    return MavResult.ACCEPTED, ""


COMMANDS = {
    mavlink.MAV_CMD_COMPONENT_ARM_DISARM: arm_disarm,
    mavlink.MAV_CMD_NAV_TAKEOFF: nav_takeoff,
    mavlink.MAV_CMD_NAV_LAND: nav_land,
    mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH: nav_return,
    mavlink.MAV_CMD_NAV_LOITER_UNLIM: nav_loiter_unlim,
    mavlink.MAV_CMD_DO_SET_MODE: do_set_mode,
    mavlink.MAV_CMD_DO_REPOSITION: do_reposition,
    mavlink.MAV_CMD_SET_MESSAGE_INTERVAL: set_message_interval,
    mavlink.MAV_CMD_GET_MESSAGE_INTERVAL: get_message_interval,
    mavlink.MAV_CMD_REQUEST_MESSAGE: request_message,
    mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: request_capabilities,
    mavlink.MAV_CMD_GET_HOME_POSITION: get_home_position,
    mavlink.MAV_CMD_DO_SET_HOME: do_set_home,
}



def dispatch(ctx, cmd: Command, link):
    """``cmd`` to its handler in the vehicle's registry: (MavResult, reason), or ``registry.ANSWERED``."""
    handler = ctx.registry.command(cmd.command)
    if handler is None:
        return MavResult.UNSUPPORTED, ""
    try:
        return handler(ctx, cmd, link)
    except (ValueError, OverflowError, ZeroDivisionError) as exc:  # absurd values never crash the vehicle
        ctx.reject()
        return MavResult.DENIED, f"command {cmd.command}: {exc}"
