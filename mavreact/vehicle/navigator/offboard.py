"""Offboard mode as PX4 flies it: SET_POSITION_TARGET_LOCAL_NED (position, velocity,
acceleration, in the local or a body frame) and SET_ATTITUDE_TARGET (attitude or body rates
with thrust).

Acceptance (PX4's ``OffboardChecks``): offboard may be entered, and stays, while the last
set-point of any kind is younger than ``COM_OF_LOSS_T``. One set-point is enough: MAVSDK sends
one, switches the mode a few milliseconds later and then streams at 20 Hz.

Frames (PX4's ``mavlink_receiver``, plus the offset frames of the MAVLink spec):
``LOCAL_NED`` as given; ``LOCAL_OFFSET_NED`` a position relative to the vehicle's (velocity
and acceleration NED); ``BODY_NED`` / ``BODY_FRD`` velocity and acceleration rotated from
the heading frame (a position in them is ignored, as PX4 ignores it); ``BODY_OFFSET_NED`` a
position offset, velocity and acceleration, all in the heading frame.

The plan flies a position or velocity set-point through ``ReferenceShaper`` (PX4's caps), an
acceleration-only set-point as is (position and velocity free), and an attitude set-point as
an ``AttitudeTarget`` for the law's attitude part (``mavreact.control.attitude``).
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

from pymavlink.dialects.v20 import common as mavlink

from mavreact.control.attitude import AttitudeTarget
from mavreact.vehicle.navigator.plan import Heading, Plan, Vec3
from mavreact.vehicle.navigator.shaper import CapsOfParams, ReferenceShaper, cap_acceleration
from sitl.quaternion import to_euler

if TYPE_CHECKING:
    from mavreact.estimation.state import VehicleState

ZERO = (0.0, 0.0, 0.0)
LOCAL_FRAMES = (mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_LOCAL_OFFSET_NED)
BODY_FRAMES = (mavlink.MAV_FRAME_BODY_NED, mavlink.MAV_FRAME_BODY_FRD, mavlink.MAV_FRAME_BODY_OFFSET_NED)
SUPPORTED_FRAMES = LOCAL_FRAMES + BODY_FRAMES


class Setpoint(NamedTuple):
    """A SET_POSITION_TARGET_LOCAL_NED in the local NED frame; None: not controlled."""

    pos_ned_m: tuple | None = None
    vel_ned_m_s: tuple | None = None
    acc_ned_m_s2: tuple | None = None
    yaw_rad: float | None = None
    yaw_rate_rad_s: float | None = None


def _rotate_by_yaw(v, yaw_rad: float):
    if v is None:
        return None
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])


def to_local(frame: int, pos, vel, acc, vehicle_pos_ned_m, vehicle_yaw_rad: float):
    """``(pos, vel, acc)`` of a set-point in ``frame`` as local NED; ValueError for a frame
    PX4 does not fly."""
    if frame == mavlink.MAV_FRAME_LOCAL_NED:
        return pos, vel, acc
    if frame == mavlink.MAV_FRAME_LOCAL_OFFSET_NED:
        p = None if pos is None else tuple(a + b for a, b in zip(vehicle_pos_ned_m, pos))
        return p, vel, acc
    if frame in BODY_FRAMES:
        p = None
        if frame == mavlink.MAV_FRAME_BODY_OFFSET_NED and pos is not None:
            p = tuple(a + b for a, b in zip(vehicle_pos_ned_m, _rotate_by_yaw(pos, vehicle_yaw_rad)))
        return p, _rotate_by_yaw(vel, vehicle_yaw_rad), _rotate_by_yaw(acc, vehicle_yaw_rad)
    raise ValueError(f"coordinate frame {frame} is not supported for set-points (local or body frames only)")


def accepts(last_setpoint_wall_s: float | None, wall_s: float, loss_timeout_s: float) -> bool:
    """PX4's offboard signal rule: the last set-point is younger than ``COM_OF_LOSS_T``."""
    return last_setpoint_wall_s is not None and wall_s < last_setpoint_wall_s + loss_timeout_s


class OffboardPlan(Plan):
    """Flies the latest offboard set-point; ``sample`` gives the law's (pos, vel, acc)."""

    def __init__(self, params=None) -> None:
        self.params = params
        self.setpoint = Setpoint()
        self.attitude: AttitudeTarget | None = None  # the latest SET_ATTITUDE_TARGET, when that is the last kind
        self.shaper = ReferenceShaper()
        self._caps = CapsOfParams()
        self.fixed = False  # ``fly``'s constant set-point: tracked as is, unshaped (the paper's case 1)
        self._fresh = True  # the shaper restarts from the vehicle's state at the next sample
        self._yaw_ref_rad: float | None = None
        self._yaw_t_s = 0.0  # sim time _yaw_ref_rad was last advanced to (set with it)

    # ------------------------------------------------------------------ input
    def update(self, pos, vel, acc, yaw_rad=None, yaw_rate_rad_s=None) -> None:
        was_velocity = self.setpoint.pos_ned_m is None
        self.setpoint = Setpoint(pos, vel, acc, yaw_rad, yaw_rate_rad_s)
        self.attitude = None
        if yaw_rate_rad_s is None:
            self._yaw_ref_rad = None
        if pos is not None and was_velocity:
            self._fresh = True  # from velocity (position free) to position: start where the vehicle is

    def update_attitude(self, target: AttitudeTarget) -> None:
        self.attitude = target
        self._fresh = True  # a later position/velocity set-point starts from the state

    def restart(self) -> None:
        """Entering offboard: the reference starts at the vehicle's state, not where it was left."""
        self._fresh = True
        self._yaw_ref_rad = None

    # ------------------------------------------------------------------ output
    def sample(self, t_s: float, state: VehicleState) -> tuple[Vec3, Vec3, Vec3]:
        sp = self.setpoint
        here = tuple(state.pos_ned_m) if state is not None else ZERO
        vel_now = tuple(state.vel_ned_m_s) if state is not None else ZERO
        if self.fixed or self.params is None:
            return (sp.pos_ned_m or here), (sp.vel_ned_m_s or ZERO), (sp.acc_ned_m_s2 or ZERO)
        caps = self._caps.get(self.params)
        if sp.pos_ned_m is None and sp.vel_ned_m_s is None:
            self.shaper.reset(here, vel_now, t_s)  # acceleration only: position and velocity are free
            return here, vel_now, cap_acceleration(sp.acc_ned_m_s2 or ZERO, caps)
        if self._fresh:
            self.shaper.reset(here, vel_now, t_s)
            self._fresh = False
        pos, vel, acc = self.shaper.step(t_s, caps, sp.pos_ned_m, sp.vel_ned_m_s)
        if sp.acc_ned_m_s2 is not None:
            acc = tuple(a + f for a, f in zip(acc, sp.acc_ned_m_s2))
        if sp.pos_ned_m is None:
            self.shaper.pos = here  # velocity control: the position is free (PX4)
            pos = here
        return pos, vel, acc

    def attitude_target(self, t_s: float, state: VehicleState) -> AttitudeTarget | None:
        """The SET_ATTITUDE_TARGET to fly, when that is the latest kind of set-point."""
        return self.attitude

    def yaw_reference(self, t_s: float, state: VehicleState) -> tuple[Heading | None, float] | None:
        """``(heading, yaw rate)`` for a yaw-rate set-point, else None (the autopilot's heading)."""
        rate = self.setpoint.yaw_rate_rad_s
        if rate is None or self.attitude is not None or state is None:
            return None
        if self._yaw_ref_rad is None:
            self._yaw_ref_rad, self._yaw_t_s = to_euler(state.q)[2], t_s
        self._yaw_ref_rad += rate * min(max(t_s - self._yaw_t_s, 0.0), 0.05)
        self._yaw_t_s = t_s
        return (math.cos(self._yaw_ref_rad), math.sin(self._yaw_ref_rad)), rate

    def jerk_snap(self, t_s: float, state: VehicleState) -> tuple[Vec3, Vec3]:
        """Zero: the set-point messages carry no jerk or snap (the feed-forward controllers get none)."""
        return ZERO, ZERO

    def done(self, t_s: float, state: VehicleState) -> bool:
        return False
