"""Orbit mode as PX4's (``FlightTaskOrbit``): MAV_CMD_DO_ORBIT, flown on the paper's circle.

``DO_ORBIT``: param1 radius (m; positive clockwise, negative counter-clockwise seen from
above, NaN keeps the current one), param2 tangential speed (m/s, NaN keeps it), param3 yaw
behaviour (``ORBIT_YAW_BEHAVIOUR``, NaN: the current one), lat/lon (NaN or both 0: the current
centre, or, when not orbiting, a centre one radius south of the vehicle, as PX4's orbit task
starts), param7 altitude AMSL (NaN: the current).
As PX4 does, the altitude is read AMSL whatever the frame (MAVSDK's ``do_orbit`` sends an
absolute altitude in a relative frame).

The vehicle first flies a minimum-jerk segment to the nearest point of the circle, then the
circle of ``mavreact.mission.loiter`` (the paper's case 2 form p_d = c + r [sin θ, cos θ, 0],
its phase ramped up from rest within the acceleration limit). The mode is PX4's POSCTL/ORBIT
custom mode; ``ORBIT_EXECUTION_STATUS`` is streamed while it flies.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as mavlink

from mavreact.mission.loiter import LoiterCircle, entry_phase_rad
from mavreact.protocol import codec
from mavreact.protocol.modes import FlightMode
from mavreact.vehicle.navigator.plan import Heading, Limits, Plan, Vec3, heading_from_yaw, segment
from sitl.quaternion import to_euler

if TYPE_CHECKING:
    from mavreact.estimation.state import VehicleState

DEFAULT_RADIUS_M = 10.0
DEFAULT_SPEED_M_S = 1.0
MIN_RADIUS_M = 1.0
ENDLESS_TURNS = 1e9


class OrbitYaw(enum.IntEnum):
    """``ORBIT_YAW_BEHAVIOUR``."""

    FRONT_TO_CENTRE = 0
    HOLD_INITIAL_HEADING = 1
    UNCONTROLLED = 2
    FRONT_TANGENT = 3
    RC_CONTROLLED = 4


@dataclass(frozen=True)
class Orbit:
    centre_ned_m: tuple
    radius_m: float  # signed: > 0 clockwise (MAVLink), < 0 counter-clockwise
    speed_m_s: float
    yaw: OrbitYaw


class OrbitPlan(Plan):
    """Approach the circle, then fly it; ``yaw_reference`` gives the yaw behaviour."""

    def __init__(self, orbit: Orbit, autopilot, pos_ned_m, t_s: float) -> None:
        self.orbit = orbit
        self.autopilot = autopilot
        params = autopilot.params
        c = orbit.centre_ned_m
        theta0 = entry_phase_rad(c, pos_ned_m)
        r = abs(orbit.radius_m)
        entry = (c[0] + r * math.sin(theta0), c[1] + r * math.cos(theta0), c[2])
        self.approach = segment(tuple(pos_ned_m), entry, t_s, Limits.from_params(params))
        direction = -1 if orbit.radius_m > 0 else 1  # the loiter circle's +1 is counter-clockwise
        self.circle = LoiterCircle(tuple(c), r, ENDLESS_TURNS, self.approach.end_time_s, orbit.speed_m_s,
                                   params["MPC_ACC_HOR"], theta0, direction)
        state = autopilot.state
        self.initial_yaw_rad = to_euler(state.q)[2] if state is not None else 0.0
        self._rc_yaw_rad: float | None = None
        self._rc_t_s = t_s

    def sample(self, t_s: float, state: VehicleState) -> tuple[Vec3, Vec3, Vec3]:
        if t_s < self.approach.end_time_s:
            return self.approach.sample(t_s)
        return self.circle.sample(t_s)

    def jerk_snap(self, t_s: float, state: VehicleState) -> tuple[Vec3, Vec3]:
        """The reference's jerk and snap (for the feed-forward controllers)."""
        if t_s < self.approach.end_time_s:
            return self.approach.jerk_snap(t_s)
        return self.circle.jerk_snap(t_s)

    def on_circle(self, t_s: float) -> bool:
        return t_s >= self.approach.end_time_s

    def yaw_reference(self, t_s: float, state: VehicleState) -> tuple[Heading | None, float] | None:
        yaw = self.orbit.yaw
        if yaw is OrbitYaw.UNCONTROLLED:
            return None, 0.0
        if yaw is OrbitYaw.HOLD_INITIAL_HEADING:
            return heading_from_yaw(self.initial_yaw_rad), 0.0
        if yaw is OrbitYaw.RC_CONTROLLED:
            return self._rc_heading(t_s)
        pos, vel, _ = self.sample(t_s, state)
        c = self.orbit.centre_ned_m
        if yaw is OrbitYaw.FRONT_TANGENT:
            dx, dy = vel[0], vel[1]
        else:
            dx, dy = c[0] - pos[0], c[1] - pos[1]
        n = math.hypot(dx, dy)
        if n < 1e-3:
            return None, 0.0
        rate = -self.circle.direction * self.circle.phase(t_s)[1] if self.on_circle(t_s) else 0.0
        return (dx / n, dy / n), rate

    def _rc_heading(self, t_s: float):
        """Yaw on the stick (MANUAL_CONTROL r) at MPC_MAN_Y_MAX, heading held when centred."""
        if self._rc_yaw_rad is None:
            self._rc_yaw_rad = self.initial_yaw_rad
        ap = self.autopilot
        rate = 0.0
        sticks = ap.sticks
        if sticks is not None and sticks.wall_s is not None and ap.sticks_fresh(sticks.wall_s):
            rate = sticks.yaw * math.radians(ap.params["MPC_MAN_Y_MAX"])
        self._rc_yaw_rad += rate * min(max(t_s - self._rc_t_s, 0.0), 0.05)
        self._rc_t_s = t_s
        return heading_from_yaw(self._rc_yaw_rad), rate

    def done(self, t_s: float, state: VehicleState) -> bool:
        return False


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


def orbit_from_command(v, params7) -> tuple[Orbit | None, str]:
    """The orbit a DO_ORBIT asks for (NaN fields from the current orbit or the vehicle)."""
    radius, speed, yaw, _, lat, lon, alt = params7
    ap = v.autopilot
    current = ap.plan.orbit if ap.mode is FlightMode.ORBIT and isinstance(ap.plan, OrbitPlan) else None
    here = tuple(ap.state.pos_ned_m)
    if not _finite(radius):
        radius = current.radius_m if current is not None else DEFAULT_RADIUS_M
    if not MIN_RADIUS_M <= abs(radius) <= ap.params["MC_ORBIT_RAD_MAX"]:
        return None, (f"orbit denied: radius {radius:g} m outside [{MIN_RADIUS_M:g}, "
                      f"{ap.params['MC_ORBIT_RAD_MAX']:g}] m")
    if not _finite(speed) or speed == 0.0:
        speed = current.speed_m_s if current is not None else DEFAULT_SPEED_M_S
    if speed < 0.0:
        radius, speed = -radius, -speed  # a negative speed turns the other way
    speed = min(speed, ap.params["MPC_XY_VEL_MAX"])
    if _finite(yaw):
        try:
            yaw_mode = OrbitYaw(int(yaw))
        except ValueError:
            return None, f"orbit denied: yaw behaviour {yaw:g} is not an ORBIT_YAW_BEHAVIOUR"
    else:
        yaw_mode = current.yaw if current is not None else OrbitYaw.FRONT_TO_CENTRE
    if _finite(lat) and _finite(lon) and (lat != 0.0 or lon != 0.0):
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
            return None, "orbit denied: centre out of range"
        ned = v.estimator.frame.to_ned(lat, lon, v.origin.alt_m)
        centre_ne = (ned[0], ned[1])
    elif current is not None:
        centre_ne = current.centre_ned_m[:2]
    else:
        centre_ne = (here[0] - abs(radius), here[1])  # PX4: the vehicle on the circle's north point
    if _finite(alt):
        if abs(alt) > 20000.0:
            return None, "orbit denied: altitude out of range"
        z = v.origin.alt_m - alt  # AMSL, as PX4 reads it
    else:
        z = current.centre_ned_m[2] if current is not None else here[2]
    if math.hypot(centre_ne[0] - here[0], centre_ne[1] - here[1]) > 10000.0:
        return None, "orbit denied: centre more than 10 km away"
    return Orbit((centre_ne[0], centre_ne[1], z), float(radius), float(speed), yaw_mode), ""


def start_orbit(autopilot, orbit: Orbit):
    """Fly ``orbit`` from where the reference is now (so a changed orbit does not jump)."""
    from mavreact.protocol.enums import MavResult
    from mavreact.protocol.modes import LandedState
    ap = autopilot
    if not ap.armed or ap.landed != LandedState.IN_AIR or ap.state is None:
        return MavResult.DENIED, "orbit denied: not flying"
    pos = ap.plan.sample(ap.t_s, ap.state)[0] if ap.plan is not None else ap.state.pos_ned_m
    return ap.enter_mode_plan(FlightMode.ORBIT, 0.0, OrbitPlan(orbit, ap, pos, ap.t_s))


def do_orbit(ctx, cmd, link):
    """MAV_CMD_DO_ORBIT (COMMAND_INT or COMMAND_LONG)."""
    from mavreact.protocol.enums import MavResult
    if ctx.autopilot.state is None:
        return MavResult.TEMPORARILY_REJECTED, "orbit: no position yet"
    orbit, reason = orbit_from_command(ctx, cmd.params)
    if orbit is None:
        ctx.reject()
        return MavResult.DENIED, reason
    return start_orbit(ctx.autopilot, orbit)


def orbit_mode_plan(autopilot):
    """Orbit chosen as a mode (DO_SET_MODE POSCTL/ORBIT): PX4's default circle around here."""
    from mavreact.protocol.modes import LandedState
    ap = autopilot
    state = ap.state
    if state is None or not ap.armed or ap.landed != LandedState.IN_AIR:
        return None, "orbit denied: not flying"
    here = tuple(state.pos_ned_m)
    centre = (here[0] - DEFAULT_RADIUS_M, here[1], here[2])  # the vehicle on the circle's north point (PX4)
    orbit = Orbit(centre, DEFAULT_RADIUS_M, DEFAULT_SPEED_M_S, OrbitYaw.FRONT_TO_CENTRE)
    return OrbitPlan(orbit, ap, here, ap.t_s), ""


def orbit_execution_status(src):
    """ORBIT_EXECUTION_STATUS while orbiting (PX4: frame MAV_FRAME_GLOBAL, altitude AMSL)."""
    ap = src.autopilot
    if ap.mode is not FlightMode.ORBIT or not isinstance(ap.plan, OrbitPlan) or src.state is None:
        return None
    orbit = ap.plan.orbit
    lat, lon, alt = src.estimator.frame.to_geodetic(orbit.centre_ned_m)
    return mavlink.MAVLink_orbit_execution_status_message(
        src.state.time_usec, orbit.radius_m, mavlink.MAV_FRAME_GLOBAL, codec.deg_to_e7(lat), codec.deg_to_e7(lon),
        alt)


COMMANDS = {mavlink.MAV_CMD_DO_ORBIT: do_orbit}
