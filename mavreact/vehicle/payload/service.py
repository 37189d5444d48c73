"""The vehicle's payload: camera, gimbal, region of interest and auxiliary outputs, served to
every ground station and to the mission alike.

``Payload(vehicle)`` holds the simulated camera (``camera.Camera``), the gimbal
(``gimbal.Gimbal``), the actuators (``actuators.Actuators``) and the region of interest. The
vehicle calls ``step(state)`` once per control step (sim time: triggers, gimbal motion, output
cycles), ``aim(ref, state)`` on the reference the law will track (the heading turned to the
region of interest, the one place the ROI touches the flight), and ``tick(wall_s)`` with its
timers (the camera component's heartbeat and the payload's telemetry streams, and the
pictures taken since the last tick). The command handlers (``payload.commands``) act on it.
"""
from __future__ import annotations

import logging
import math
import time

from pymavlink.dialects.v20 import common as mavlink

from mavreact.vehicle.link.streams import Scheduler
from sitl.quaternion import to_euler

from . import messages as msgs
from .actuators import Actuators
from .camera import Camera
from .gimbal import Gimbal, look_at
from .log import (
    CAPTURES_HEADER,
    EVENTS_HEADER,
    Capture,
    CsvLog,
    PayloadEvent,
    capture_row,
    event_row,
)

log = logging.getLogger(__name__)  # the CLI decides where it goes and how much (-v, -q)

ROI_MODES = ("MISSION", "HOLD")  # flight modes in which the heading turns to the region of interest
ROI_MIN_DISTANCE_M = 1.0  # closer than this (horizontally) the heading is left as it was
PARACHUTE_REST_S = 1.0
GIMBAL_PERIOD_S = 0.02  # the gimbal's update period (sim time, 50 Hz)
MAX_CAPTURES_KEPT = 100_000


def _stream(rate_hz, builder, compid):
    return (rate_hz, (builder, compid))


STREAMS = {
    "CAMERA_HEARTBEAT": _stream(1.0, lambda p: msgs.camera_heartbeat(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                                                     p.v.autopilot.mode.custom_mode),
                                msgs.CAMERA_COMPID),
    "CAMERA_CAPTURE_STATUS": _stream(1.0, lambda p: msgs.camera_capture_status(p.t_s, p.camera), msgs.CAMERA_COMPID),
    "GIMBAL_DEVICE_ATTITUDE_STATUS": _stream(10.0, lambda p: msgs.gimbal_device_attitude_status(p.t_s, p.gimbal),
                                             None),
    "GIMBAL_MANAGER_STATUS": _stream(1.0, lambda p: p.manager_status(), None),
    "WINCH_STATUS": _stream(1.0, lambda p: p.winch_status(), msgs.WINCH_COMPID),
}
# messages answered on request (MAV_CMD_REQUEST_MESSAGE): name -> (builder(payload, params), compid)
ON_REQUEST = {
    "CAMERA_INFORMATION": (lambda p, a: msgs.camera_information(p.t_s), msgs.CAMERA_COMPID),
    "CAMERA_SETTINGS": (lambda p, a: msgs.camera_settings(p.t_s, p.camera), msgs.CAMERA_COMPID),
    "CAMERA_CAPTURE_STATUS": (lambda p, a: msgs.camera_capture_status(p.t_s, p.camera), msgs.CAMERA_COMPID),
    "STORAGE_INFORMATION": (lambda p, a: msgs.storage_information(p.t_s, p.camera), msgs.CAMERA_COMPID),
    "CAMERA_IMAGE_CAPTURED": (lambda p, a: p.image_captured(a), msgs.CAMERA_COMPID),
    "GIMBAL_MANAGER_INFORMATION": (lambda p, a: msgs.gimbal_manager_information(p.t_s), None),
    "GIMBAL_DEVICE_INFORMATION": (lambda p, a: msgs.gimbal_device_information(p.t_s), None),
    "GIMBAL_DEVICE_ATTITUDE_STATUS": (lambda p, a: msgs.gimbal_device_attitude_status(p.t_s, p.gimbal), None),
    "GIMBAL_MANAGER_STATUS": (lambda p, a: p.manager_status(), None),
    "WINCH_STATUS": (lambda p, a: p.winch_status(force=True), msgs.WINCH_COMPID),
}
CAMERA_MESSAGES = frozenset(n for n, (_, c) in ON_REQUEST.items() if c == msgs.CAMERA_COMPID)
MSG_ID = {name: getattr(mavlink, f"MAVLINK_MSG_ID_{name}") for name in ON_REQUEST}
MSG_ID["CAMERA_HEARTBEAT"] = mavlink.MAVLINK_MSG_ID_HEARTBEAT
MSG_NAME = {v: k for k, v in MSG_ID.items() if k != "CAMERA_HEARTBEAT"}


def open_logs(captures_csv: str | None, events_csv: str | None) -> tuple[CsvLog | None, CsvLog | None]:
    """``captures.csv`` / ``payload_events.csv`` started (``FILE.part`` until ``Payload.close``);
    an OSError leaves nothing open."""
    captures = CsvLog(captures_csv, CAPTURES_HEADER) if captures_csv else None
    try:
        events = CsvLog(events_csv, EVENTS_HEADER) if events_csv else None
    except OSError:
        if captures is not None:
            captures.close()
        raise
    return captures, events


class Payload:
    def __init__(self, vehicle, capture_log: CsvLog | None = None, event_log: CsvLog | None = None) -> None:
        """``capture_log`` / ``event_log``: ``captures.csv`` / ``payload_events.csv`` (``open_logs``)."""
        self.v = vehicle
        self.camera = Camera()
        self.gimbal = Gimbal()
        self.actuators = Actuators()
        self.roi_ned_m: tuple | None = None  # the region of interest (NED m), or None
        self.roi_next_waypoint = False  # DO_SET_ROI WPNEXT: look at the mission's next point
        self.roi_yaw_offset_rad = 0.0  # DO_SET_ROI_WPNEXT_OFFSET: the heading that far from the next point's bearing
        self.primary_control = (0, 0)  # gimbal manager: (sysid, compid) in control
        self.secondary_control = (0, 0)
        self.scheduler = Scheduler(STREAMS)
        self.asked_links: set = set()  # links whose ground tool asked for a payload stream (``set_interval``)
        self.captures: list[Capture] = []
        self.events: list[PayloadEvent] = []
        self._outbox: list[tuple] = []  # (message, compid) to send at the next tick
        self.capture_log = capture_log
        self.event_log = event_log
        self.boot_utc_us = int(time.time() * 1e6)
        self.aux = None  # controls[4..15] for the simulator, None while every output rests
        self._last_heading = None
        self._rest_since: float | None = None
        self._winch_used = False
        self._gimbal_t_s = -math.inf
        self.errors = 0  # payload steps that raised (a bug; reported on stderr, the flight goes on)

    # ------------------------------------------------------------------ logs
    def close(self) -> None:
        for log in (self.capture_log, self.event_log):
            if log is not None:
                log.close()

    # ------------------------------------------------------------------ facts
    @property
    def t_s(self) -> float:
        return self.v.autopilot.t_s

    def _where(self):
        s = self.v.state
        if s is None:
            return math.nan, math.nan, math.nan, (math.nan, math.nan, math.nan)
        return s.lat_deg, s.lon_deg, s.alt_m, tuple(s.pos_ned_m)

    def event(self, kind: str, detail: str, severity: int = 6) -> None:
        """Log an event with its time and place, and announce it (STATUSTEXT)."""
        lat, lon, alt, ned = self._where()
        ev = PayloadEvent(self.t_s, kind, detail, lat, lon, alt, ned)
        self.events.append(ev)
        if self.event_log is not None:
            self.event_log.write(event_row(ev))
        self.v.statustext(detail, severity)

    def to_ned(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> tuple:
        return tuple(self.v.estimator.frame.to_ned(lat_deg, lon_deg, alt_amsl_m))

    # ------------------------------------------------------------------ the control step
    def step(self, state) -> None:
        """Once per control step, after the controls went out. A payload bug must not take the
        autopilot down: it is counted and reported (the first few) and the flight goes on."""
        try:
            self._step(state)
        except Exception as exc:
            self._failed("step", exc)

    def _failed(self, where: str, exc: Exception) -> None:
        self.errors += 1
        if self.errors <= 3:
            log.warning("payload %s failed: %r", where, exc)

    def _step(self, state) -> None:
        t = state.t_s
        cam = self.camera
        if cam.active:
            n = cam.step(t, state.pos_ned_m)
            first = cam.image_count - n
            for k in range(n):
                self._take(state, first + k)
        g = self.gimbal
        if self.roi_next_waypoint:
            goal = self.v.mission.goal_ned_m() if self.v.mission is not None else None
            if goal is not None and goal != g.roi_ned_m:
                g.set_roi(goal)
        if g.moving:
            if t - self._gimbal_t_s >= GIMBAL_PERIOD_S:  # a mount moves at most 1.2 deg in 20 ms
                self._gimbal_t_s = t
                g.step(t, state.pos_ned_m, to_euler(state.q)[2])
        elif g.pitch_rate_deg_s or g.yaw_rate_deg_s or not g.at_rest:
            g.idle()
        act = self.actuators
        if act.busy:
            act.step(t)
            self.aux = act.aux_controls()
        if act.parachute_released:
            self._parachute_landing(state)

    def _take(self, state, index: int) -> None:
        rpy = tuple(math.degrees(a) for a in to_euler(state.q))
        c = Capture(state.t_s, index, state.lat_deg, state.lon_deg, state.alt_m, state.alt_m - self.v.home_alt_m(),
                    tuple(state.q), rpy, tuple(state.pos_ned_m), (self.gimbal.pitch_deg, self.gimbal.yaw_deg),
                    f"IMG_{index:05d}.jpg")
        if len(self.captures) < MAX_CAPTURES_KEPT:
            self.captures.append(c)
        if self.capture_log is not None:
            self.capture_log.write(capture_row(c))
        self._outbox.append((msgs.camera_trigger(c), None))
        self._outbox.append((msgs.camera_image_captured(c, self.boot_utc_us), msgs.CAMERA_COMPID))

    def _parachute_landing(self, state) -> None:
        """Under the canopy and disarmed: resting on the ground for a second is landed."""
        from mavreact.vehicle.commander.state_machine import LandedState
        ap = self.v.autopilot
        if ap.landed == LandedState.ON_GROUND:
            return
        speed = math.sqrt(sum(v * v for v in state.vel_ned_m_s))
        if speed < 0.1:
            if self._rest_since is None:
                self._rest_since = state.t_s
            elif state.t_s - self._rest_since >= PARACHUTE_REST_S:
                ap.landed = LandedState.ON_GROUND
                self.event("parachute", "landed under the parachute")
        else:
            self._rest_since = None

    def aim(self, ref, state):
        """``ref`` with its heading turned to the region of interest (in the auto modes that
        honour one), else ``ref`` unchanged."""
        if self.roi_ned_m is None and not self.roi_next_waypoint:
            return ref
        try:
            return self._aim(ref, state)
        except Exception as exc:
            self._failed("aim", exc)
            return ref

    def _aim(self, ref, state):
        target = self.gimbal.roi_ned_m if (self.roi_ned_m is not None or self.roi_next_waypoint) else None
        if target is None or self.v.autopilot.mode.name not in ROI_MODES:
            return ref
        bearing, _, horizontal = look_at(state.pos_ned_m, target)
        if self.roi_next_waypoint:
            bearing += self.roi_yaw_offset_rad
        rate = 0.0
        if horizontal >= ROI_MIN_DISTANCE_M:
            self._last_heading = (math.cos(bearing), math.sin(bearing))
            # the bearing turns as the vehicle moves: dβ/dt = (de vn - dn ve) / h², fed forward
            # from the reference velocity so that the yaw law does not lag behind it
            dn, de = target[0] - state.pos_ned_m[0], target[1] - state.pos_ned_m[1]
            vn, ve = ref.vel_ned_m_s[0], ref.vel_ned_m_s[1]
            rate = (de * vn - dn * ve) / (horizontal * horizontal)
        if self._last_heading is None:
            return ref
        return ref._replace(heading_ned=self._last_heading, yaw_rate_rad_s=rate)

    # ------------------------------------------------------------------ region of interest
    def set_roi(self, roi_ned_m) -> None:
        self.roi_next_waypoint = False
        self.roi_yaw_offset_rad = 0.0
        self.roi_ned_m = tuple(roi_ned_m) if roi_ned_m is not None else None
        self.gimbal.set_roi(self.roi_ned_m)
        if roi_ned_m is None:
            self._last_heading = None

    def set_roi_next_waypoint(self, yaw_offset_rad: float = 0.0) -> None:
        self.roi_ned_m = None
        self.roi_next_waypoint = True
        self.roi_yaw_offset_rad = yaw_offset_rad

    # ------------------------------------------------------------------ outputs
    def outputs_changed(self) -> None:
        self.aux = self.actuators.aux_controls()

    def servo_pwm(self) -> list[int]:
        """SERVO_OUTPUT_RAW servo5..16 (µs, 0 = not driven)."""
        return self.actuators.aux_pwm()

    # ------------------------------------------------------------------ telemetry
    def tick(self, wall_s: float) -> None:
        out, self._outbox = self._outbox, []
        for msg, compid in out:
            self.v.send(msg, None, compid)
        due = self.scheduler.due(wall_s)
        if not due:
            return
        # the payload's streams go to the links of the normal profile, and to those that asked
        # for them: the fleet profile leaves them off, as
        # PX4's minimal mode has no camera or gimbal streams
        links = [lk for lk in self.v.links if (lk.profile == "normal" or lk in self.asked_links)
                 and lk.has_receivers()]
        if not links:
            return
        for name in due:
            builder, compid = STREAMS[name][1]
            msg = builder(self)
            if msg is not None:
                for lk in links:
                    self.v.send(msg, lk, compid)

    def next_deadline(self) -> float:
        return self.scheduler.next_deadline()

    def manager_status(self):
        return msgs.gimbal_manager_status(self.t_s, self.gimbal, self.primary_control, self.secondary_control)

    def winch_status(self, force: bool = False):
        if not (self._winch_used or force):
            return None
        return msgs.winch_status(self.t_s, self.actuators.winch)

    def image_captured(self, params):
        """CAMERA_IMAGE_CAPTURED of picture param2 (-1 or absent: the last one), or None."""
        index = params[1] if len(params) > 1 else -1
        if not self.captures:
            return None
        if index is None or not math.isfinite(index) or index < 0:
            c = self.captures[-1]
        else:
            k = int(index)
            if k >= len(self.captures) or self.captures[k].index != k:
                return None
            c = self.captures[k]
        return msgs.camera_image_captured(c, self.boot_utc_us)

    def request(self, msg_id: int, params, link) -> bool | None:
        """Answer MAV_CMD_REQUEST_MESSAGE for a payload message: True sent, False nothing to
        send (yet), None not a payload message."""
        name = MSG_NAME.get(msg_id)
        if name is None:
            return None
        builder, compid = ON_REQUEST[name]
        msg = builder(self, params)
        if msg is None:
            return False
        self.v.send(msg, link, compid)
        return True

    def set_interval(self, msg_id: int, interval_us: float, link=None) -> bool:
        """SET_MESSAGE_INTERVAL of a payload stream; ``link``, the link it came in on, gets the
        payload's streams from now on whatever its profile."""
        name = MSG_NAME.get(msg_id)
        if name is None or not self.scheduler.set_interval(name, interval_us):
            return False
        if link is not None:
            self.asked_links.add(link)
        return True

    def interval_us(self, msg_id: int) -> int | None:
        """A payload stream's interval (MESSAGE_INTERVAL's), or None: not a payload stream."""
        name = MSG_NAME.get(msg_id)
        return self.scheduler.interval_us(name) if name in self.scheduler.streams else None
