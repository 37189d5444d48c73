"""The stick modes on MANUAL_CONTROL, as PX4 flies them for a joystick on QGC or MAVSDK's

if TYPE_CHECKING:
    from mavreact.estimation.state import VehicleState
``manual_control``: position, altitude and stabilized.

Sticks (PX4's ``mavlink_receiver``): pitch = x/1000 (forward +), roll = y/1000 (right +),
throttle = 2 z/1000 − 1 (z in [0, 1000], centre 500 = 0), yaw = r/1000 (clockwise +). Each
stick passes PX4's deadzone (``MPC_HOLD_DZ``) and expo (``MPC_*_EXPO``).

- Position: the sticks ask for a velocity in the heading frame (``MPC_VEL_MANUAL`` at full
  stick, climb ``MPC_Z_VEL_MAX_UP`` / descent ``MPC_Z_VEL_MAX_DN``) and a yaw rate
  (``MPC_MAN_Y_MAX``); ``ReferenceShaper`` turns that into a reference that accelerates within
  ``MPC_ACC_HOR`` and stops (and holds) when the sticks centre: the reactive law is the tracker.
- Altitude: the vertical axis as in position; the horizontal sticks ask for a tilt
  (``MPC_MAN_TILT_MAX`` at full stick), flown as the acceleration g tan(tilt) with the
  horizontal position and velocity free (the vehicle coasts when the sticks centre, as PX4's).
- Stabilized: roll/pitch sticks give the attitude, the yaw stick a yaw rate, the throttle the
  normalised thrust (PX4's ``MPC_THR_CURVE`` 0: ``MPC_MANTHR_MIN`` at 0, ``MPC_THR_HOVER`` at
  mid stick, 1 at full), flown by the law's attitude part.

A stick mode needs MANUAL_CONTROL younger than ``COM_RC_LOSS_T`` to be entered; its loss in
flight triggers ``NAV_RCL_ACT`` (the autopilot's failsafe).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from mavreact.control.attitude import AttitudeTarget, max_thrust_n
from mavreact.control.law import WORLD_GRAVITY_M_S2
from mavreact.protocol.modes import FlightMode
from mavreact.vehicle.navigator.plan import LAND_LEAD_M, Heading, Plan, Vec3, heading_from_yaw
from mavreact.vehicle.navigator.shaper import CapsOfParams, ReferenceShaper
from sitl.quaternion import from_euler, to_euler

if TYPE_CHECKING:
    from mavreact.estimation.state import VehicleState

MAX_STEP_S = 0.05


@dataclass(frozen=True)
class Sticks:
    """Normalised sticks in [-1, 1] and the wall time they came (None: never)."""

    pitch: float = 0.0
    roll: float = 0.0
    throttle: float = 0.0
    yaw: float = 0.0
    wall_s: float | None = None

    def fresh(self, wall_s: float, timeout_s: float) -> bool:
        return self.wall_s is not None and wall_s - self.wall_s < timeout_s


def _axis(raw: int) -> float:
    return min(max(raw / 1000.0, -1.0), 1.0)


def sticks_from_manual_control(msg, wall_s: float) -> Sticks:
    return Sticks(_axis(msg.x), _axis(msg.y), min(max(msg.z / 1000.0, 0.0), 1.0) * 2.0 - 1.0, _axis(msg.r), wall_s)


def expo_deadzone(value: float, expo: float, deadzone: float) -> float:
    """PX4's ``math::expo_deadzone``: the deadzone removed and rescaled, then (1-e) x + e x³."""
    v = min(max(value, -1.0), 1.0)
    dz = min(max(deadzone, 0.0), 0.99)
    v = 0.0 if abs(v) <= dz else (v - math.copysign(dz, v)) / (1.0 - dz)
    e = min(max(expo, 0.0), 1.0)
    return (1.0 - e) * v + e * v * v * v


def climb_rate_m_s(sticks: Sticks, params) -> float:
    """Down velocity (NED, m/s) of the throttle stick: up is negative."""
    t = expo_deadzone(sticks.throttle, params["MPC_Z_MAN_EXPO"], params["MPC_HOLD_DZ"])
    return -t * (params["MPC_Z_VEL_MAX_UP"] if t > 0 else params["MPC_Z_VEL_MAX_DN"])


def yaw_rate_rad_s(sticks: Sticks, params) -> float:
    return math.radians(params["MPC_MAN_Y_MAX"]) * expo_deadzone(sticks.yaw, params["MPC_YAW_EXPO"],
                                                                params["MPC_HOLD_DZ"])


def thrust_fraction(sticks: Sticks, params) -> float:
    """Stabilized throttle curve: min at 0, hover at mid stick, full at 1."""
    z = 0.5 * (sticks.throttle + 1.0)
    lo, hover = params["MPC_MANTHR_MIN"], params["MPC_THR_HOVER"]
    if z < 0.5:
        return lo + (hover - lo) * z / 0.5
    return hover + (1.0 - hover) * (z - 0.5) / 0.5


class StickPlan(Plan):
    """The three stick modes; ``mode`` picks which axes are stick-driven."""

    def __init__(self, autopilot, mode: FlightMode) -> None:
        self.autopilot = autopilot
        self.mode = mode
        self.shaper = ReferenceShaper()
        self._caps = CapsOfParams()
        self._fresh = True
        state = autopilot.state
        self.yaw_rad = to_euler(state.q)[2] if state is not None else 0.0
        self.yaw_rate = 0.0
        self._t_s: float | None = None

    def _sticks(self) -> Sticks:
        s = self.autopilot.sticks
        return s if s is not None else Sticks()

    def _advance_yaw(self, t_s: float, sticks: Sticks) -> None:
        dt = 0.0 if self._t_s is None else min(max(t_s - self._t_s, 0.0), MAX_STEP_S)
        self._t_s = t_s
        self.yaw_rate = yaw_rate_rad_s(sticks, self.autopilot.params)
        self.yaw_rad += self.yaw_rate * dt

    def sample(self, t_s: float, state: VehicleState) -> tuple[Vec3, Vec3, Vec3]:
        params = self.autopilot.params
        sticks = self._sticks()
        self._advance_yaw(t_s, sticks)
        if self._fresh:
            self.shaper.reset(state.pos_ned_m, state.vel_ned_m_s, t_s)
            self._fresh = False
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        vz = climb_rate_m_s(sticks, params)
        if self.mode is FlightMode.POSITION:
            fwd = expo_deadzone(sticks.pitch, params["MPC_XY_MAN_EXPO"], params["MPC_HOLD_DZ"])
            right = expo_deadzone(sticks.roll, params["MPC_XY_MAN_EXPO"], params["MPC_HOLD_DZ"])
            n = math.hypot(fwd, right)
            if n > 1.0:
                fwd, right = fwd / n, right / n
            v = params["MPC_VEL_MANUAL"]
            vel_sp = (v * (c * fwd - s * right), v * (s * fwd + c * right), vz)
            caps = self._caps.get(params, v_xy_m_s=params["MPC_VEL_MANUAL"])
            pos, vel, acc = self.shaper.step(t_s, caps, None, vel_sp)
        else:  # altitude: the vertical axis only; horizontally a tilt, flown as an acceleration
            caps = self._caps.get(params)
            _, vel, acc = self.shaper.step(t_s, caps, None, (0.0, 0.0, vz))
            tilt = math.radians(params["MPC_MAN_TILT_MAX"])
            a_fwd = WORLD_GRAVITY_M_S2 * math.tan(tilt * sticks.pitch)  # stick forward: nose down, forward
            a_right = WORLD_GRAVITY_M_S2 * math.tan(tilt * sticks.roll)
            pos = (state.pos_ned_m[0], state.pos_ned_m[1], self.shaper.pos[2])
            vel = (state.vel_ned_m_s[0], state.vel_ned_m_s[1], vel[2])
            acc = (c * a_fwd - s * a_right, s * a_fwd + c * a_right, acc[2])
            self.shaper.pos = pos
            self.shaper.vel = vel
        # never more than LAND_LEAD_M below the vehicle: on the ground a descent asks for a
        # gentle push, not for an ever-growing one
        if pos[2] > state.pos_ned_m[2] + LAND_LEAD_M:
            pos = (pos[0], pos[1], state.pos_ned_m[2] + LAND_LEAD_M)
            self.shaper.pos = pos
        return pos, vel, acc

    def attitude_target(self, t_s: float, state: VehicleState) -> AttitudeTarget | None:
        if self.mode is not FlightMode.STABILIZED:
            return None
        params = self.autopilot.params
        sticks = self._sticks()
        self._advance_yaw(t_s, sticks)
        tilt = math.radians(params["MPC_MAN_TILT_MAX"])
        q_d = from_euler(tilt * sticks.roll, -tilt * sticks.pitch, self.yaw_rad)
        thrust_n = thrust_fraction(sticks, params) * max_thrust_n(params.mixer_geometry)
        return AttitudeTarget(q_d, (0.0, 0.0, self.yaw_rate), thrust_n)

    def yaw_reference(self, t_s: float, state: VehicleState) -> tuple[Heading | None, float] | None:
        return heading_from_yaw(self.yaw_rad), self.yaw_rate

    def done(self, t_s: float, state: VehicleState) -> bool:
        return False


def stick_mode_plan(mode: FlightMode):
    def build(autopilot):
        return StickPlan(autopilot, mode), ""
    return build


def on_manual_control(ctx, inbound) -> None:
    """MANUAL_CONTROL: the latest sticks (every mode reads them; the stick modes fly them)."""
    msg = inbound.msg
    if msg.target not in (0, ctx.sysid) or not ctx.write_allowed(inbound):
        return
    ctx.autopilot.sticks = sticks_from_manual_control(msg, ctx.wall())


MESSAGES = {"MANUAL_CONTROL": on_manual_control}
