"""Follow-me as PX4's follow-target mode (AUTO/FOLLOW_TARGET), on FOLLOW_TARGET messages.

The ground station (MAVSDK's ``follow_me``, QGC) streams the target's position (and, when
``est_capabilities`` has the velocity bit, its velocity). The vehicle keeps ``FLW_TGT_DST``
metres from the target at ``FLW_TGT_FA`` degrees from the target's course (0 in front, 180
behind, clockwise positive), ``FLW_TGT_HT`` metres above home (``FLW_TGT_ALT_M`` 0 and 1: no
terrain here, so both read as above home) or above the target (2), facing the target. Each new
position is filtered as ``p = RS p_old + (1 - RS) p_new`` (``FLW_TGT_RS``: lower is more
responsive). The follow point is flown through ``ReferenceShaper`` with the target's velocity as
feed-forward, within PX4's caps; the speed relative to the target (moving round it when the
follow point changes) stays within ``FLW_TGT_MAX_VEL``.

Without a target yet the vehicle holds where it is, as PX4 does.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

from mavreact.protocol import codec
from mavreact.vehicle.navigator.plan import Heading, Plan, Vec3
from mavreact.vehicle.navigator.shaper import CapsOfParams, ReferenceShaper

if TYPE_CHECKING:
    from mavreact.estimation.state import VehicleState

POS_BIT = 1 << 0  # FOLLOW_TARGET.est_capabilities
VEL_BIT = 1 << 1
COURSE_MIN_MOVE_M = 0.5  # the target's course is taken from moves at least this long
MAX_TARGET_SPEED_M_S = 100.0


class TargetTrack:
    """The filtered target: position and velocity (NED), its course (rad)."""

    def __init__(self) -> None:
        self.pos_ned_m: tuple | None = None
        self.vel_ned_m_s = (0.0, 0.0, 0.0)
        self.course_rad: float | None = None
        self._course_from: tuple | None = None
        self.updates = 0

    def update(self, pos_ned_m, vel_ned_m_s, responsiveness: float) -> None:
        if self.pos_ned_m is None:
            self.pos_ned_m = tuple(pos_ned_m)
            self._course_from = self.pos_ned_m
        else:
            k = min(max(responsiveness, 0.0), 1.0)
            self.pos_ned_m = tuple(k * old + (1.0 - k) * new for old, new in zip(self.pos_ned_m, pos_ned_m))
        if vel_ned_m_s is not None:
            self.vel_ned_m_s = tuple(vel_ned_m_s)
        origin = self._course_from
        assert origin is not None  # set with the first position
        dn, de = self.pos_ned_m[0] - origin[0], self.pos_ned_m[1] - origin[1]
        if vel_ned_m_s is not None and math.hypot(vel_ned_m_s[0], vel_ned_m_s[1]) > 0.3:
            self.course_rad = math.atan2(vel_ned_m_s[1], vel_ned_m_s[0])
        elif math.hypot(dn, de) >= COURSE_MIN_MOVE_M:
            self.course_rad = math.atan2(de, dn)
            self._course_from = self.pos_ned_m
        self.updates += 1


def follow_point(target_ned_m, course_rad: float, params, home_z_m: float) -> tuple:
    """Where the vehicle should be (NED) for a target at ``target`` moving along ``course``."""
    angle = course_rad + math.radians(params["FLW_TGT_FA"])
    d = params["FLW_TGT_DST"]
    n, e = target_ned_m[0] + d * math.cos(angle), target_ned_m[1] + d * math.sin(angle)
    base_z = target_ned_m[2] if int(params["FLW_TGT_ALT_M"]) == 2 else home_z_m
    return n, e, base_z - params["FLW_TGT_HT"]


class FollowPlan(Plan):
    """Fly to the follow point of the latest target estimate, facing the target."""

    def __init__(self, autopilot) -> None:
        self.autopilot = autopilot
        self.shaper = ReferenceShaper()
        self._caps = CapsOfParams()
        state = autopilot.state
        self.hold = tuple(state.pos_ned_m) if state is not None else (0.0, 0.0, 0.0)
        self._fresh = True

    def _goal(self, state):
        ap = self.autopilot
        track = ap.follow_target
        if track is None or track.pos_ned_m is None:
            return self.hold, None
        course = track.course_rad
        if course is None:  # a target that has not moved yet: stay on the side the vehicle is
            dn, de = track.pos_ned_m[0] - state.pos_ned_m[0], track.pos_ned_m[1] - state.pos_ned_m[1]
            course = math.atan2(de, dn) if math.hypot(dn, de) > 0.1 else 0.0
            track.course_rad = course
        home_z = ap.home_ned_m[2] if ap.home_ned_m is not None else 0.0
        return follow_point(track.pos_ned_m, course, ap.params, home_z), track.vel_ned_m_s

    def sample(self, t_s: float, state: VehicleState) -> tuple[Vec3, Vec3, Vec3]:
        if self._fresh:
            self.shaper.reset(state.pos_ned_m, state.vel_ned_m_s, t_s)
            self._fresh = False
        goal, vel_ff = self._goal(state)
        params = self.autopilot.params
        caps = self._caps.get(params)
        return self.shaper.step(t_s, caps, goal, vel_ff, max(params["FLW_TGT_MAX_VEL"], 0.1))

    def yaw_reference(self, t_s: float, state: VehicleState) -> tuple[Heading | None, float] | None:
        track = self.autopilot.follow_target
        if track is None or track.pos_ned_m is None:
            return None
        dn, de = track.pos_ned_m[0] - state.pos_ned_m[0], track.pos_ned_m[1] - state.pos_ned_m[1]
        n = math.hypot(dn, de)
        if n < 1.0:
            return None
        return (dn / n, de / n), 0.0

    def done(self, t_s: float, state: VehicleState) -> bool:
        return False


def follow_mode_plan(autopilot):
    from mavreact.protocol.modes import LandedState
    if not autopilot.armed or autopilot.landed != LandedState.IN_AIR or autopilot.state is None:
        return None, "follow-me denied: not flying (take off first)"
    return FollowPlan(autopilot), ""


def on_follow_target(ctx, inbound) -> None:
    """FOLLOW_TARGET from a ground station: a new target position (and velocity)."""
    msg = inbound.msg
    if getattr(msg, "target_system", 0) not in (0, ctx.sysid) or not ctx.write_allowed(inbound):
        return
    if not msg.est_capabilities & POS_BIT:
        return
    lat, lon, alt = codec.e7_to_deg(msg.lat), codec.e7_to_deg(msg.lon), float(msg.alt)
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0 and math.isfinite(alt) and abs(alt) < 20000.0):
        raise ValueError(f"FOLLOW_TARGET position {lat!r}, {lon!r}, {alt!r} is out of range")
    pos = ctx.estimator.frame.to_ned(lat, lon, alt)
    vel = None
    if msg.est_capabilities & VEL_BIT:
        vel = tuple(float(x) for x in msg.vel)
        if not all(math.isfinite(x) and abs(x) <= MAX_TARGET_SPEED_M_S for x in vel):
            vel = None
    ap = ctx.autopilot
    if ap.follow_target is None:
        ap.follow_target = TargetTrack()
    ap.follow_target.update(pos, vel, ctx.params["FLW_TGT_RS"])


MESSAGES = {"FOLLOW_TARGET": on_follow_target}
