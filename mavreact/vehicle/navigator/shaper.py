"""A reference that moves towards a set-point within PX4's speed and acceleration caps.

PX4's position controller turns a position error into a velocity set-point
(``v = MPC_XY_P e + v_ff``), caps it (``MPC_XY_VEL_MAX``, ``MPC_Z_VEL_MAX_UP/DN``) and lets the
tilt limit bound the acceleration. The reactive law tracks a *reference* (p_d, v_d, a_d)
instead of a velocity set-point, so the same rule is applied to the reference: its velocity
goes towards the capped velocity set-point with a bounded acceleration (``MPC_ACC_HOR``, PX4's
acceleration of the velocity-controlled modes, ``MPC_ACC_UP_MAX``, ``MPC_ACC_DOWN_MAX``) through
a fast first-order filter (so the acceleration, and the tilt the law asks for, has no steps),
and its position integrates that velocity. Far from the set-point the speed also keeps a
stopping distance (half the braking budget: the law needs the rest to follow), so a step
arrives without overshoot; near it the P law takes over, as PX4's does.

``ReferenceShaper.step`` is called once per control step on sim time; the shaper is pure
state + arithmetic, no IO.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

ZERO = (0.0, 0.0, 0.0)
VELOCITY_GAIN_1_S = 4.0  # reference velocity error -> acceleration (the P loop is damped: zeta ~ 1)
ACCEL_GAIN_1_S = 16.0  # acceleration filter (1/16 s), well inside the law's attitude response
MAX_STEP_S = 0.05  # a longer gap between control steps (a paused sim) is integrated as this


@dataclass(frozen=True)
class MotionCaps:
    """Speed (m/s) and acceleration (m/s²) caps and position gains (1/s)."""

    v_xy_m_s: float = 12.0
    v_up_m_s: float = 3.0
    v_down_m_s: float = 1.5
    a_xy_m_s2: float = 3.0
    a_up_m_s2: float = 4.0
    a_down_m_s2: float = 3.0
    kp_xy_1_s: float = 0.95
    kp_z_1_s: float = 1.0

    @classmethod
    def from_params(cls, params, v_xy_m_s: float | None = None, a_xy_m_s2: float | None = None) -> MotionCaps:
        """PX4's offboard caps from the parameter table; a mode may lower the horizontal ones."""
        v_xy = params["MPC_XY_VEL_MAX"] if v_xy_m_s is None else min(v_xy_m_s, params["MPC_XY_VEL_MAX"])
        a_xy = params["MPC_ACC_HOR"] if a_xy_m_s2 is None else a_xy_m_s2
        return cls(v_xy, params["MPC_Z_VEL_MAX_UP"], params["MPC_Z_VEL_MAX_DN"], a_xy, params["MPC_ACC_UP_MAX"],
                   params["MPC_ACC_DOWN_MAX"], params["MPC_XY_P"], params["MPC_Z_P"])


class CapsOfParams:
    """``MotionCaps.from_params`` kept until a parameter changes (``params.version``) or the mode's
    own caps do: the modes that shape a reference (offboard, follow-me, position) ask at every
    control step, and the caps only change with a parameter."""

    __slots__ = ("_caps", "_key")

    def __init__(self) -> None:
        self._key: tuple | None = None
        self._caps: MotionCaps | None = None

    def get(self, params, v_xy_m_s: float | None = None, a_xy_m_s2: float | None = None) -> MotionCaps:
        key = (id(params), params.version, v_xy_m_s, a_xy_m_s2)
        if key != self._key or self._caps is None:
            self._caps = MotionCaps.from_params(params, v_xy_m_s, a_xy_m_s2)
            self._key = key
        return self._caps


def _approach_speed(distance_m: float, kp_1_s: float, brake_m_s2: float) -> float:
    """Speed towards a point ``distance`` away: the P law, within the speed that can still
    stop in that distance braking at half the acceleration cap (the rest is the reference's
    margin to follow): v = sqrt(2 (a/2) d)."""
    return min(kp_1_s * distance_m, math.sqrt(brake_m_s2 * distance_m))


def velocity_setpoint(pos_m, pos_sp_m, vel_ff_m_s, caps: MotionCaps, rel_xy_max_m_s: float | None = None) -> tuple:
    """PX4's velocity set-point for a position set-point (NED): P law + feed-forward, capped.
    ``rel_xy_max`` caps the P law's horizontal part alone (the speed relative to a moving
    set-point, as follow-me's ``FLW_TGT_MAX_VEL``)."""
    ff = vel_ff_m_s if vel_ff_m_s is not None else ZERO
    ex, ey, ez = pos_sp_m[0] - pos_m[0], pos_sp_m[1] - pos_m[1], pos_sp_m[2] - pos_m[2]
    d = math.hypot(ex, ey)
    speed = _approach_speed(d, caps.kp_xy_1_s, caps.a_xy_m_s2)
    if rel_xy_max_m_s is not None:
        speed = min(speed, rel_xy_max_m_s)
    s = speed / d if d > 1e-9 else 0.0
    brake_z = caps.a_up_m_s2 if ez > 0 else caps.a_down_m_s2  # going down, it brakes upwards
    vz = math.copysign(_approach_speed(abs(ez), caps.kp_z_1_s, brake_z), ez)
    return cap_velocity((ff[0] + s * ex, ff[1] + s * ey, ff[2] + vz), caps)


def cap_velocity(vel_m_s, caps: MotionCaps) -> tuple:
    """Horizontal speed within ``v_xy``, climb within ``v_up``, descent within ``v_down`` (NED)."""
    vx, vy, vz = vel_m_s
    h = math.hypot(vx, vy)
    if h > caps.v_xy_m_s:
        k = caps.v_xy_m_s / h
        vx, vy = vx * k, vy * k
    return vx, vy, min(max(vz, -caps.v_up_m_s), caps.v_down_m_s)


def cap_acceleration(acc_m_s2, caps: MotionCaps) -> tuple:
    ax, ay, az = acc_m_s2
    h = math.hypot(ax, ay)
    if h > caps.a_xy_m_s2:
        k = caps.a_xy_m_s2 / h
        ax, ay = ax * k, ay * k
    return ax, ay, min(max(az, -caps.a_up_m_s2), caps.a_down_m_s2)


class ReferenceShaper:
    """The reference (p, v, a) flown towards a position or velocity set-point."""

    def __init__(self) -> None:
        self.pos = ZERO
        self.vel = ZERO
        self.acc = ZERO
        self.t_s: float | None = None

    def reset(self, pos_m, vel_m_s=ZERO, t_s: float | None = None) -> None:
        """Start from the vehicle's state: no jump in the reference."""
        self.pos, self.vel, self.acc, self.t_s = tuple(pos_m), tuple(vel_m_s), ZERO, t_s

    def step(self, t_s: float, caps: MotionCaps, pos_sp_m=None, vel_sp_m_s=None,
             rel_xy_max_m_s: float | None = None) -> tuple:
        """Advance to ``t_s`` towards ``pos_sp`` (with ``vel_sp`` as feed-forward) or, without a
        position, towards the velocity ``vel_sp``; returns the reference (p, v, a)."""
        dt = 0.0 if self.t_s is None else min(max(t_s - self.t_s, 0.0), MAX_STEP_S)
        self.t_s = t_s
        if pos_sp_m is not None:
            v_des = velocity_setpoint(self.pos, pos_sp_m, vel_sp_m_s, caps, rel_xy_max_m_s)
        else:
            v_des = cap_velocity(vel_sp_m_s if vel_sp_m_s is not None else ZERO, caps)
        a_cmd = cap_acceleration(tuple(VELOCITY_GAIN_1_S * (d - v) for d, v in zip(v_des, self.vel)), caps)
        acc = tuple(a + ACCEL_GAIN_1_S * (c - a) * dt for c, a in zip(a_cmd, self.acc))
        vel = cap_velocity(tuple(v + a * dt for v, a in zip(self.vel, acc)), caps)  # the caps are hard
        if dt > 0.0:
            acc = tuple((v1 - v0) / dt for v1, v0 in zip(vel, self.vel))
        self.pos = tuple(p + 0.5 * (v0 + v1) * dt for p, v0, v1 in zip(self.pos, self.vel, vel))
        self.vel, self.acc = vel, acc
        return self.pos, self.vel, self.acc
