"""A mode entered at any state starts its reference from the present state.

Each mode's plan starts where the mode would like the vehicle to be: a Hold or a Land at the
present position, at rest. Entered at 14 m/s in a climb, that is a step of 14 m/s in the
reference velocity, and the law answers a step with all the force it may (the envelope keeps it
upright; without the envelope it turned the vehicle over). PX4's flight tasks start their
set-points from the present state instead (``FlightTask::activate`` / ``checkSetpoints``: a
NaN set-point is the state; the auto tasks reset their trajectory smoother to the present
position, velocity and acceleration) and brake to the mode's set-point within their limits.

``Entry`` does that for every mode: an offset (Δp, Δv), first the present state minus the
plan's first reference, added to the plan's reference and brought to zero. Δv goes towards the
velocity that closes Δp (the P law within the stopping speed, as ``shaper.velocity_setpoint``)
with the total reference velocity within ``MPC_XY_VEL_MAX``, ``MPC_Z_VEL_MAX_UP`` and
``MPC_Z_VEL_MAX_DN``, its acceleration within the braking accelerations (``BrakeCaps``) through
a short first-order filter. The plan itself is asked with the state seen from its own frame
(the present state minus the offset), so a plan that follows the vehicle (landing's lead) does
not follow the offset too. The entry ends when the offset is gone; the mode's plan then flies
alone, as before.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from mavreact.control.law import WORLD_GRAVITY_M_S2, Reference
from mavreact.vehicle.navigator.shaper import MAX_STEP_S, MotionCaps, cap_velocity

ENTRY_DV_M_S = 0.5  # a mode entered this far from its plan's first velocity starts from the state
VELOCITY_GAIN_1_S = 4.0
ACCEL_GAIN_1_S = 16.0
DONE_M = 0.02
DONE_M_S = 0.02
BRAKE_MARGIN = 0.7  # of the acceleration the envelope's thrust allows, kept for the law to follow


@dataclass(frozen=True)
class BrakeCaps:
    """Accelerations (m/s²) the entry's reference may brake with: horizontal (within the tilt
    limit, with a margin), downward (braking a climb: g - T_min/m, gravity against the envelope's
    least thrust, all the vehicle has), upward (braking a descent, with a margin)."""

    xy_m_s2: float
    down_m_s2: float
    up_m_s2: float

    @classmethod
    def from_params(cls, params) -> BrakeCaps:
        env, m, g = params.envelope, params.mass_kg, WORLD_GRAVITY_M_S2
        up = max(env.thrust_max_n * math.cos(env.tilt_max_rad) / m - g, 1.0)
        return cls(BRAKE_MARGIN * g * math.tan(env.tilt_max_rad), g - env.thrust_min_n / m, BRAKE_MARGIN * up)


def _norm(v) -> float:
    return math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


def _closing_velocity(dp, caps: MotionCaps) -> tuple:
    """The velocity that closes the offset ``dp``: P law within the stopping speed."""
    d = math.hypot(dp[0], dp[1])
    speed = min(caps.kp_xy_1_s * d, math.sqrt(caps.a_xy_m_s2 * d))
    s = speed / d if d > 1e-9 else 0.0
    dz = dp[2]
    brake = caps.a_down_m_s2 if dz > 0 else caps.a_up_m_s2
    vz = -math.copysign(min(caps.kp_z_1_s * abs(dz), math.sqrt(brake * abs(dz))), dz)
    return (-s * dp[0], -s * dp[1], vz)


class Entry:
    """The offset that starts a new mode's reference at the present state, brought to zero."""

    def __init__(self, dp, dv, t_s: float, caps: MotionCaps, brake: BrakeCaps) -> None:
        self.dp: tuple[float, ...] = tuple(dp)  # the offsets (NED m, m/s, m/s^2) being brought to zero
        self.dv: tuple[float, ...] = tuple(dv)
        self.da: tuple[float, ...] = (0.0, 0.0, 0.0)
        self.t_s = t_s
        self.caps, self.brake = caps, brake
        self.done = False

    @classmethod
    def start(cls, state, ref: Reference, t_s: float, params) -> Entry | None:
        """An entry if the vehicle moves away from the plan's first reference, else None."""
        dv = tuple(v - r for v, r in zip(state.vel_ned_m_s, ref.vel_ned_m_s))
        if _norm(dv) < ENTRY_DV_M_S:
            return None
        dp = tuple(p - r for p, r in zip(state.pos_ned_m, ref.pos_ned_m))
        return cls(dp, dv, t_s, MotionCaps.from_params(params), BrakeCaps.from_params(params))

    def plan_state(self, state):
        """The state as the plan sees it: minus the offset."""
        dp, dv = self.dp, self.dv
        return state._replace(pos_ned_m=tuple(p - d for p, d in zip(state.pos_ned_m, dp)),
                              vel_ned_m_s=tuple(v - d for v, d in zip(state.vel_ned_m_s, dv)))

    def apply(self, t_s: float, ref: Reference) -> Reference:
        """The plan's ``ref`` plus the offset advanced to ``t_s``."""
        dt = min(max(t_s - self.t_s, 0.0), MAX_STEP_S)
        self.t_s = t_s
        if dt > 0.0:
            self._advance(dt, ref.vel_ned_m_s)
        dp, dv, da = self.dp, self.dv, self.da
        if _norm(dp) < DONE_M and _norm(dv) < DONE_M_S:
            self.done = True
        p, v, a = ref.pos_ned_m, ref.vel_ned_m_s, ref.acc_ned_m_s2
        return ref._replace(pos_ned_m=(p[0] + dp[0], p[1] + dp[1], p[2] + dp[2]),
                            vel_ned_m_s=(v[0] + dv[0], v[1] + dv[1], v[2] + dv[2]),
                            acc_ned_m_s2=(a[0] + da[0], a[1] + da[1], a[2] + da[2]))

    def _advance(self, dt: float, plan_vel) -> None:
        closing = _closing_velocity(self.dp, self.caps)
        total = cap_velocity(tuple(p + c for p, c in zip(plan_vel, closing)), self.caps)
        target = tuple(t - p for t, p in zip(total, plan_vel))
        ax, ay, az = (VELOCITY_GAIN_1_S * (t - v) for t, v in zip(target, self.dv))
        h = math.hypot(ax, ay)
        if h > self.brake.xy_m_s2:
            ax, ay = ax * self.brake.xy_m_s2 / h, ay * self.brake.xy_m_s2 / h
        az = min(max(az, -self.brake.up_m_s2), self.brake.down_m_s2)
        k = min(1.0, ACCEL_GAIN_1_S * dt)
        da = tuple(a + k * (c - a) for a, c in zip(self.da, (ax, ay, az)))
        dv = tuple(v + a * dt for v, a in zip(self.dv, da))
        self.dp = tuple(p + 0.5 * (v0 + v1) * dt for p, v0, v1 in zip(self.dp, self.dv, dv))
        self.dv, self.da = dv, da
