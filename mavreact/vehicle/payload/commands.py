"""The payload's MAV_CMDs: one handler each, for COMMAND_LONG / COMMAND_INT from any ground
station and for the DO_ items of a flying mission alike, declared in ``COMMANDS`` (the vehicle's
registry, ``mavreact.vehicle.link.registry``). A handler is ``handler(ctx, cmd, link) ->
(MavResult, reason)``, as in ``mavreact.vehicle.link.commands``; ``cmd.params`` are param1..7
(COMMAND_INT / mission items: param5/6 latitude/longitude in degrees).
"""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from mavreact.vehicle.commander.state_machine import MavResult

from . import messages as msgs
from .actuators import (
    FIRST_AUX,
    FIXED_OUTPUTS,
    MAX_REPEAT_CYCLES,
    N_OUTPUTS,
    PWM_MAX,
    PWM_MIN,
    RELAY_OUTPUTS,
)
from .camera import (
    CAMERA_MODE_IMAGE,
    CAMERA_MODE_IMAGE_SURVEY,
    CAMERA_MODE_VIDEO,
    MAX_DISTANCE_M,
    MAX_INTERVAL_S,
    MIN_INTERVAL_S,
)

OK = (MavResult.ACCEPTED, "")
RELATIVE_FRAMES = (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
MODE_NAMES = {CAMERA_MODE_IMAGE: "image", CAMERA_MODE_VIDEO: "video", CAMERA_MODE_IMAGE_SURVEY: "survey"}


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


def _int(x, what: str) -> int:
    if not _finite(x) or x != int(x):
        raise ValueError(f"{what} must be a whole number, got {x!r}")
    return int(x)


def _denied(ctx, reason: str):
    ctx.reject()
    return MavResult.DENIED, reason


# ------------------------------------------------------------------ camera
def image_start_capture(ctx, cmd, link):
    _, interval, count, seq = cmd.params[:4]
    cam = ctx.payload.camera
    if not (_finite(interval) and _finite(count)) or interval < 0 or count < 0 or count != int(count):
        return _denied(ctx, f"image capture: interval {interval!r} s and count {count!r} must be >= 0")
    count = int(count)
    if count == 1:
        if _finite(seq) and seq != 0 and seq == cam.last_sequence:
            return OK  # a repeated command (our ACK was lost): the picture was taken
        cam.last_sequence = seq if _finite(seq) else None
        cam.shoot_once()
        return OK
    if not MIN_INTERVAL_S <= interval <= MAX_INTERVAL_S:
        return _denied(ctx, f"image capture: interval must be {MIN_INTERVAL_S:g}..{MAX_INTERVAL_S:g} s "
                          f"for {count or 'unlimited'} images, got {interval:g}")
    cam.start_interval(interval, count or None, ctx.autopilot.t_s)
    ctx.payload.event("camera", f"camera: interval capture every {interval:g} s"
                              + (f", {count} images" if count else ""))
    return OK


def image_stop_capture(ctx, cmd, link):
    cam = ctx.payload.camera
    was = cam.capturing_interval
    cam.stop_all()
    if was:
        ctx.payload.event("camera", f"camera: capture stopped after {cam.image_count} images")
    return OK


def digicam_control(ctx, cmd, link):
    if cmd.params[4] == 1:
        ctx.payload.camera.shoot_once()
    return OK


def digicam_configure(ctx, cmd, link):
    return OK  # exposure settings: the simulated camera has none to change


def set_cam_trigg_dist(ctx, cmd, link):
    dist, _, once = cmd.params[:3]
    if not _finite(dist) or not (dist in (0, -1) or 0 < dist <= MAX_DISTANCE_M):
        return _denied(ctx, f"trigger distance: {dist!r} m is not > 0, 0 (pause) or -1 (stop)")
    cam = ctx.payload.camera
    cam.set_trigger_distance(dist)
    if _finite(once) and once > 0:
        cam.shoot_once()
    text = (f"camera: trigger every {dist:g} m" if dist > 0 else
            "camera: distance trigger paused" if dist == 0 else "camera: distance trigger off")
    ctx.payload.event("camera", text)
    return OK


def set_cam_trigg_interval(ctx, cmd, link):
    ms = cmd.params[0]
    if not _finite(ms):
        return _denied(ctx, f"trigger interval: {ms!r} ms is not a number")
    cam = ctx.payload.camera
    if ms < 0:
        return OK  # -1: leave the interval as it is (only the shutter time would change)
    if ms == 0:
        cam.stop_interval()
        ctx.payload.event("camera", "camera: interval trigger off")
        return OK
    if not MIN_INTERVAL_S <= ms / 1000.0 <= MAX_INTERVAL_S:
        return _denied(ctx, f"trigger interval: must be {MIN_INTERVAL_S * 1000:g}..{MAX_INTERVAL_S * 1000:g} ms, "
                          f"got {ms:g}")
    cam.start_interval(ms / 1000.0, None, ctx.autopilot.t_s)
    ctx.payload.event("camera", f"camera: trigger every {ms:g} ms")
    return OK


def trigger_control(ctx, cmd, link):
    enable, reset, pause = cmd.params[:3]
    cam = ctx.payload.camera
    if enable == 0 or pause == 1:
        cam.stop_all()
    if reset == 1:
        cam.image_count = 0
    return OK


def set_camera_mode(ctx, cmd, link):
    mode = cmd.params[1]
    if mode not in MODE_NAMES:
        return _denied(ctx, f"camera mode: {mode!r} is not 0 (image), 1 (video) or 2 (survey)")
    cam = ctx.payload.camera
    if int(mode) != cam.mode:
        cam.mode = int(mode)
        ctx.payload.event("camera", f"camera: {MODE_NAMES[cam.mode]} mode")
    return OK


def reset_camera_settings(ctx, cmd, link):
    ctx.payload.camera.mode = CAMERA_MODE_IMAGE
    return OK


def video_start_capture(ctx, cmd, link):
    if ctx.payload.camera.start_video(ctx.autopilot.t_s):
        ctx.payload.event("video", "camera: video recording started")
    return OK


def video_stop_capture(ctx, cmd, link):
    since = ctx.payload.camera.stop_video()
    if since is not None:
        ctx.payload.event("video", f"camera: video recording stopped ({ctx.autopilot.t_s - since:.1f} s)")
    return OK


def _camera_message(name: str):
    msg_id = getattr(mavlink, f"MAVLINK_MSG_ID_{name}")

    def handler(ctx, cmd, link):
        if cmd.params[0] == 0:
            return OK  # param1 0: "do not send"
        ctx.payload.request(msg_id, cmd.params, link)
        return OK
    return handler


# ------------------------------------------------------------------ gimbal and region of interest
def _device_ok(device) -> bool:
    return not _finite(device) or int(device) in (0, msgs.GIMBAL_DEVICE_ID, msgs.CAMERA_COMPID,
                                                  mavlink.MAV_COMP_ID_GIMBAL)


def gimbal_manager_pitchyaw(ctx, cmd, link):
    pitch, yaw, pitch_rate, yaw_rate, flags, _, device = cmd.params
    if not _device_ok(device):
        return _denied(ctx, f"gimbal: no gimbal device {device:g} (this vehicle has device {msgs.GIMBAL_DEVICE_ID})")
    flags = int(flags) if _finite(flags) else 0
    g = ctx.payload.gimbal
    if flags & mavlink.GIMBAL_MANAGER_FLAGS_RETRACT or flags & mavlink.GIMBAL_MANAGER_FLAGS_NEUTRAL:
        ctx.payload.set_roi(None)
        return OK
    if _finite(pitch) or _finite(yaw):
        ctx.payload.roi_ned_m, ctx.payload.roi_next_waypoint = None, False
        g.set_angles(pitch if _finite(pitch) else None, yaw if _finite(yaw) else None,
                     bool(flags & mavlink.GIMBAL_MANAGER_FLAGS_YAW_LOCK))
    elif _finite(pitch_rate) or _finite(yaw_rate):
        ctx.payload.roi_ned_m, ctx.payload.roi_next_waypoint = None, False
        g.set_rates(pitch_rate if _finite(pitch_rate) else 0.0, yaw_rate if _finite(yaw_rate) else 0.0)
    return OK


def _control_id(value, current: int, own: int, sender: int) -> int:
    """DO_GIMBAL_MANAGER_CONFIGURE's rule for one sysid/compid: >= 0 set, -1 unchanged,
    -2 the vehicle itself, -3 released if the sender holds it."""
    if not _finite(value) or value == -1:
        return current
    if value == -2:
        return own
    if value == -3:
        return 0 if current in (sender, 0) else current
    if value < 0 or value > 255:
        raise ValueError(f"gimbal control id {value!r} is not 0..255, -1, -2 or -3")
    return int(value)


def gimbal_manager_configure(ctx, cmd, link):
    p = cmd.params
    if not _device_ok(p[6]):
        return _denied(ctx, f"gimbal: no gimbal device {p[6]:g}")
    pl = ctx.payload
    sender = getattr(cmd, "source", (0, 0))
    pl.primary_control = (_control_id(p[0], pl.primary_control[0], ctx.sysid, sender[0]),
                          _control_id(p[1], pl.primary_control[1], 1, sender[1]))
    pl.secondary_control = (_control_id(p[2], pl.secondary_control[0], ctx.sysid, sender[0]),
                            _control_id(p[3], pl.secondary_control[1], 1, sender[1]))
    return OK


def mount_configure(ctx, cmd, link):
    return OK


def mount_control(ctx, cmd, link):
    pitch, _, yaw, _, _, _, mode = cmd.params
    mode = int(mode) if _finite(mode) else mavlink.MAV_MOUNT_MODE_MAVLINK_TARGETING
    if mode in (mavlink.MAV_MOUNT_MODE_RETRACT, mavlink.MAV_MOUNT_MODE_NEUTRAL):
        ctx.payload.set_roi(None)
        return OK
    if mode == mavlink.MAV_MOUNT_MODE_HOME_LOCATION:
        home = ctx.autopilot.home_ned_m
        if home is None:
            return MavResult.TEMPORARILY_REJECTED, "mount: no home position yet"
        ctx.payload.set_roi(home)
        return OK
    if mode != mavlink.MAV_MOUNT_MODE_MAVLINK_TARGETING:
        return MavResult.UNSUPPORTED, f"mount: mode {mode} is not supported (0, 1, 2 and 6 are)"
    ctx.payload.roi_ned_m, ctx.payload.roi_next_waypoint = None, False
    ctx.payload.gimbal.set_angles(pitch if _finite(pitch) else None, yaw if _finite(yaw) else None)
    return OK


def _location_ned(ctx, cmd, lat, lon, alt):
    if not (_finite(lat) and _finite(lon) and -90 <= lat <= 90 and -180 <= lon <= 180) or (lat == 0 and lon == 0):
        raise ValueError(f"region of interest: latitude/longitude {lat!r}, {lon!r} are not a location")
    if not _finite(alt):
        alt_amsl = ctx.home_alt_m()
    elif cmd.frame in RELATIVE_FRAMES:
        alt_amsl = alt + ctx.home_alt_m()
    else:
        alt_amsl = alt  # MAV_FRAME_GLOBAL (COMMAND_LONG): AMSL, as PX4 reads it
    target = ctx.payload.to_ned(lat, lon, alt_amsl)
    if math.hypot(target[0], target[1]) > 100_000:
        raise ValueError("region of interest: more than 100 km away")
    return target


def set_roi_location(ctx, cmd, link):
    if not _device_ok(cmd.params[0]):
        return _denied(ctx, f"region of interest: no gimbal device {cmd.params[0]:g}")
    lat, lon, alt = cmd.params[4:7]
    target = _location_ned(ctx, cmd, lat, lon, alt)
    ctx.payload.set_roi(target)
    ctx.payload.event("roi", f"region of interest {lat:.7f}, {lon:.7f}")
    return OK


def set_roi_none(ctx, cmd, link):
    had = ctx.payload.roi_ned_m is not None or ctx.payload.roi_next_waypoint
    ctx.payload.set_roi(None)
    if had:
        ctx.payload.event("roi", "region of interest cleared")
    return OK


def set_roi(ctx, cmd, link):
    mode = cmd.params[0]
    if mode == mavlink.MAV_ROI_NONE:
        return set_roi_none(ctx, cmd, link)
    if mode == mavlink.MAV_ROI_LOCATION:
        lat, lon, alt = cmd.params[4:7]
        ctx.payload.set_roi(_location_ned(ctx, cmd, lat, lon, alt))
        ctx.payload.event("roi", f"region of interest {lat:.7f}, {lon:.7f}")
        return OK
    if mode == mavlink.MAV_ROI_WPNEXT:
        ctx.payload.set_roi_next_waypoint()
        ctx.payload.event("roi", "region of interest: the next waypoint")
        return OK
    if mode == mavlink.MAV_ROI_WPINDEX:
        return _roi_item(ctx, cmd)
    if mode == mavlink.MAV_ROI_TARGET:
        # PX4's navigator accepts it and publishes the ROI, which nothing then flies (vmount: "TODO is this
        # even supported?"; the heading follows only a location): the ROI before it is replaced by none
        ctx.payload.set_roi(None)
        ctx.payload.event("roi", "region of interest: mode 4 (target) accepted as PX4 does; no target is tracked, "
                               "heading and gimbal are no longer aimed")
        return OK
    return MavResult.UNSUPPORTED, f"region of interest: mode {mode!r} is not supported (0 to 4 are)"


def set_roi_wpnext_offset(ctx, cmd, link):
    """DO_SET_ROI_WPNEXT_OFFSET (196): look at the mission's next waypoint with the heading
    turned by the yaw offset (param7, deg; QGroundControl's structure scan sends 90 to face the
    structure). The pitch and roll offsets (param5, param6) are not applied to the gimbal."""
    yaw = cmd.params[6]
    yaw_rad = math.radians(yaw) if math.isfinite(yaw) else 0.0
    ctx.payload.set_roi_next_waypoint(yaw_rad)
    ctx.payload.event("roi", f"region of interest: the next waypoint, heading offset {math.degrees(yaw_rad):g} deg")
    return OK


def _roi_item(ctx, cmd):
    from mavreact.mission import geo
    seq = _int(cmd.params[1], "region of interest: item")
    store = ctx.mission.store
    if not 0 <= seq < store.count:
        return _denied(ctx, f"region of interest: no mission item {seq}")
    item = store.items[seq]
    home = ctx.home
    h = geo.horizontal_ned(item, home, ctx.origin)
    d = geo.down_m(item, home, ctx.origin)
    if h is None:
        return _denied(ctx, f"region of interest: mission item {seq} has no position")
    ctx.payload.set_roi((h[0], h[1], d if d is not None else 0.0))
    ctx.payload.event("roi", f"region of interest: mission item {seq}")
    return OK


# ------------------------------------------------------------------ actuators
def _servo_output(ctx, n) -> int:
    out = _int(n, "servo")
    if out < 1 or out > N_OUTPUTS:
        raise ValueError(f"servo {out} is not an output (1..{N_OUTPUTS})")
    if out < FIRST_AUX:
        raise ValueError(f"servo {out} is a motor (outputs 1-4 drive the rotors)")
    if out in FIXED_OUTPUTS:
        raise ValueError(f"servo {out} is the {_fixed_name(out)}: use its own command")
    return out


def _fixed_name(out: int) -> str:
    from .actuators import GRIPPER_OUTPUT, PARACHUTE_OUTPUT, WINCH_OUTPUT
    return {GRIPPER_OUTPUT: "gripper", WINCH_OUTPUT: "winch", PARACHUTE_OUTPUT: "parachute"}.get(
        out, f"relay {RELAY_OUTPUTS.index(out)}" if out in RELAY_OUTPUTS else "output")


def _pwm(x) -> int:
    pwm = _int(x, "PWM")
    if not (pwm == 0 or PWM_MIN <= pwm <= PWM_MAX):
        raise ValueError(f"PWM {pwm} us is outside {PWM_MIN}..{PWM_MAX} (0: off)")
    return pwm


def set_servo(ctx, cmd, link):
    out, pwm = _servo_output(ctx, cmd.params[0]), _pwm(cmd.params[1])
    ctx.payload.actuators.set_servo(out, pwm)
    ctx.payload.outputs_changed()
    ctx.payload.event("servo", f"servo {out}: {pwm} us")
    return OK


def _relay(n) -> int:
    r = _int(n, "relay")
    if not 0 <= r < len(RELAY_OUTPUTS):
        raise ValueError(f"relay {r} is not a relay (0..{len(RELAY_OUTPUTS) - 1})")
    return r


def set_relay(ctx, cmd, link):
    r, setting = _relay(cmd.params[0]), _int(cmd.params[1], "relay setting")
    act = ctx.payload.actuators
    if setting not in (0, 1, 2):
        raise ValueError(f"relay setting {setting} is not 0 (off), 1 (on) or 2 (toggle)")
    on = (not act.relays[r]) if setting == 2 else bool(setting)
    act.set_relay(r, on)
    ctx.payload.outputs_changed()
    ctx.payload.event("relay", f"relay {r}: {'on' if on else 'off'}")
    return OK


def _cycles(count, period):
    n = _int(count, "repeat count")
    if not 1 <= n <= MAX_REPEAT_CYCLES:
        raise ValueError(f"repeat count {n} is not 1..{MAX_REPEAT_CYCLES}")
    if not (_finite(period) and 0.01 <= period <= 3600):
        raise ValueError(f"cycle time {period!r} s is not 0.01..3600")
    return n, float(period)


def repeat_servo(ctx, cmd, link):
    out, pwm = _servo_output(ctx, cmd.params[0]), _pwm(cmd.params[1])
    n, period = _cycles(cmd.params[2], cmd.params[3])
    ctx.payload.actuators.repeat_servo(out, pwm, n, period, ctx.autopilot.t_s)
    ctx.payload.event("servo", f"servo {out}: {n} cycles to {pwm} us every {period:g} s")
    return OK


def repeat_relay(ctx, cmd, link):
    r = _relay(cmd.params[0])
    n, period = _cycles(cmd.params[1], cmd.params[2])
    ctx.payload.actuators.repeat_relay(r, n, period, ctx.autopilot.t_s)
    ctx.payload.event("relay", f"relay {r}: {n} cycles every {period:g} s")
    return OK


def gripper(ctx, cmd, link):
    inst, action = cmd.params[0], cmd.params[1]
    if _finite(inst) and int(inst) not in (0, 1):
        return _denied(ctx, f"gripper: no gripper {inst:g} (this vehicle has gripper 1)")
    if action not in (mavlink.GRIPPER_ACTION_RELEASE, mavlink.GRIPPER_ACTION_GRAB):
        return _denied(ctx, f"gripper: action {action!r} is not 0 (release) or 1 (grab)")
    grab = action == mavlink.GRIPPER_ACTION_GRAB
    ctx.payload.actuators.gripper(grab)
    ctx.payload.outputs_changed()
    ctx.payload.event("gripper", "gripper: grab" if grab else "gripper: release")
    return OK


def winch(ctx, cmd, link):
    inst, action, length, rate = cmd.params[:4]
    if _finite(inst) and int(inst) not in (0, 1):
        return _denied(ctx, f"winch: no winch {inst:g} (this vehicle has winch 1)")
    act = ctx.payload.actuators
    w = act.winch
    a = _int(action, "winch action")
    from .actuators import WINCH_LINE_M, WINCH_MAX_RATE_M_S
    if a == mavlink.WINCH_RELAXED:
        w.locked, w.rate_m_s, w.target_m = False, 0.0, None
        text = "winch: relaxed"
    elif a == mavlink.WINCH_RELATIVE_LENGTH_CONTROL:
        if not _finite(length):
            raise ValueError(f"winch: length {length!r} m is not a number")
        w.target_m = min(WINCH_LINE_M, max(0.0, w.length_m + length))
        w.target_rate_m_s = min(abs(rate), WINCH_MAX_RATE_M_S) if _finite(rate) and rate != 0 else WINCH_MAX_RATE_M_S
        w.locked = True
        text = f"winch: line to {w.target_m:.1f} m"
    elif a == mavlink.WINCH_RATE_CONTROL:
        if not (_finite(rate) and abs(rate) <= WINCH_MAX_RATE_M_S):
            raise ValueError(f"winch: rate {rate!r} m/s is not within +-{WINCH_MAX_RATE_M_S:g}")
        w.target_m, w.rate_m_s, w.locked = None, float(rate), False
        text = f"winch: {rate:+.2f} m/s"
    elif a in (mavlink.WINCH_LOCK, mavlink.WINCH_HOLD):
        w.target_m, w.rate_m_s, w.locked = None, 0.0, True
        text = f"winch: {'locked' if a == mavlink.WINCH_LOCK else 'holding'} at {w.length_m:.1f} m"
    elif a == mavlink.WINCH_RETRACT:
        w.target_m, w.target_rate_m_s, w.locked = 0.0, WINCH_MAX_RATE_M_S, True
        text = "winch: retracting"
    elif a == mavlink.WINCH_LOAD_LINE:
        w.length_m, w.target_m, w.rate_m_s, w.locked = 0.0, None, 0.0, True
        text = "winch: line loaded"
    elif a == mavlink.WINCH_ABANDON_LINE:
        w.length_m, w.target_m, w.rate_m_s, w.locked = WINCH_LINE_M, None, 0.0, True
        text = "winch: line abandoned"
    elif a == mavlink.WINCH_LOAD_PAYLOAD:
        w.target_m, w.rate_m_s, w.locked = None, 0.0, True
        text = "winch: payload loaded"
    elif a == mavlink.WINCH_DELIVER:
        state = ctx.state
        height = -(state.pos_ned_m[2] - (ctx.autopilot.home_ned_m or (0, 0, 0))[2]) if state is not None else 0.0
        w.target_m, w.target_rate_m_s, w.locked = min(WINCH_LINE_M, max(0.0, height)), WINCH_MAX_RATE_M_S, True
        text = f"winch: delivering, line to {w.target_m:.1f} m"
    else:
        return _denied(ctx, f"winch: action {a} is not a WINCH_ACTIONS value (0-9)")
    ctx.payload._winch_used = True
    act.step(ctx.autopilot.t_s)
    ctx.payload.outputs_changed()
    ctx.payload.event("winch", text)
    return OK


def parachute(ctx, cmd, link):
    from mavreact.vehicle.commander.state_machine import LandedState
    action = cmd.params[0]
    act = ctx.payload.actuators
    if action == mavlink.PARACHUTE_DISABLE:
        act.parachute_enabled = False
        ctx.payload.event("parachute", "parachute disabled")
        return OK
    if action == mavlink.PARACHUTE_ENABLE:
        act.parachute_enabled = True
        ctx.payload.event("parachute", "parachute enabled")
        return OK
    if action != mavlink.PARACHUTE_RELEASE:
        return _denied(ctx, f"parachute: action {action!r} is not 0 (disable), 1 (enable) or 2 (release)")
    if act.parachute_released:
        return OK
    if not act.parachute_enabled:
        return _denied(ctx, "parachute: disabled (DO_PARACHUTE 1 enables it)")
    if not ctx.autopilot.armed or ctx.autopilot.landed == LandedState.ON_GROUND:
        return _denied(ctx, "parachute: not flying")
    act.release_parachute()
    ctx.payload.outputs_changed()
    ctx.autopilot.disarm(True, "flight terminated, parachute released")
    ctx.send_named("HEARTBEAT")  # disarmed, at once: before a mission's progress reports that follow
    ctx.payload.event("parachute", "parachute released", 2)
    return OK


COMMANDS = {
    mavlink.MAV_CMD_IMAGE_START_CAPTURE: image_start_capture,
    mavlink.MAV_CMD_IMAGE_STOP_CAPTURE: image_stop_capture,
    mavlink.MAV_CMD_DO_DIGICAM_CONTROL: digicam_control,
    mavlink.MAV_CMD_DO_DIGICAM_CONFIGURE: digicam_configure,
    mavlink.MAV_CMD_DO_SET_CAM_TRIGG_DIST: set_cam_trigg_dist,
    mavlink.MAV_CMD_DO_SET_CAM_TRIGG_INTERVAL: set_cam_trigg_interval,
    mavlink.MAV_CMD_DO_TRIGGER_CONTROL: trigger_control,
    mavlink.MAV_CMD_SET_CAMERA_MODE: set_camera_mode,
    mavlink.MAV_CMD_RESET_CAMERA_SETTINGS: reset_camera_settings,
    mavlink.MAV_CMD_VIDEO_START_CAPTURE: video_start_capture,
    mavlink.MAV_CMD_VIDEO_STOP_CAPTURE: video_stop_capture,
    mavlink.MAV_CMD_REQUEST_CAMERA_INFORMATION: _camera_message("CAMERA_INFORMATION"),
    mavlink.MAV_CMD_REQUEST_CAMERA_SETTINGS: _camera_message("CAMERA_SETTINGS"),
    mavlink.MAV_CMD_REQUEST_STORAGE_INFORMATION: _camera_message("STORAGE_INFORMATION"),
    mavlink.MAV_CMD_REQUEST_CAMERA_CAPTURE_STATUS: _camera_message("CAMERA_CAPTURE_STATUS"),
    mavlink.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW: gimbal_manager_pitchyaw,
    mavlink.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE: gimbal_manager_configure,
    mavlink.MAV_CMD_DO_MOUNT_CONTROL: mount_control,
    mavlink.MAV_CMD_DO_MOUNT_CONFIGURE: mount_configure,
    mavlink.MAV_CMD_DO_SET_ROI_LOCATION: set_roi_location,
    mavlink.MAV_CMD_DO_SET_ROI_NONE: set_roi_none,
    mavlink.MAV_CMD_DO_SET_ROI: set_roi,
    mavlink.MAV_CMD_DO_SET_ROI_WPNEXT_OFFSET: set_roi_wpnext_offset,
    mavlink.MAV_CMD_DO_SET_SERVO: set_servo,
    mavlink.MAV_CMD_DO_SET_RELAY: set_relay,
    mavlink.MAV_CMD_DO_REPEAT_SERVO: repeat_servo,
    mavlink.MAV_CMD_DO_REPEAT_RELAY: repeat_relay,
    mavlink.MAV_CMD_DO_GRIPPER: gripper,
    mavlink.MAV_CMD_DO_WINCH: winch,
    mavlink.MAV_CMD_DO_PARACHUTE: parachute,
}

# the commands the camera component (compid 100) answers itself
CAMERA_COMMANDS = frozenset({
    mavlink.MAV_CMD_IMAGE_START_CAPTURE, mavlink.MAV_CMD_IMAGE_STOP_CAPTURE, mavlink.MAV_CMD_DO_DIGICAM_CONTROL,
    mavlink.MAV_CMD_DO_DIGICAM_CONFIGURE, mavlink.MAV_CMD_DO_SET_CAM_TRIGG_DIST,
    mavlink.MAV_CMD_DO_SET_CAM_TRIGG_INTERVAL, mavlink.MAV_CMD_DO_TRIGGER_CONTROL, mavlink.MAV_CMD_SET_CAMERA_MODE,
    mavlink.MAV_CMD_RESET_CAMERA_SETTINGS, mavlink.MAV_CMD_VIDEO_START_CAPTURE, mavlink.MAV_CMD_VIDEO_STOP_CAPTURE,
    mavlink.MAV_CMD_REQUEST_CAMERA_INFORMATION, mavlink.MAV_CMD_REQUEST_CAMERA_SETTINGS,
    mavlink.MAV_CMD_REQUEST_STORAGE_INFORMATION, mavlink.MAV_CMD_REQUEST_CAMERA_CAPTURE_STATUS,
    mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
})
