"""The loiter circle of ``NAV_LOITER_TURNS``, in the paper's case 2 trajectory form.

The paper's circle is p_d = c + [r sin(c2 t), r cos(c2 t), 0] (NED) with its analytic
velocity and acceleration. Here the phase is θ(t) instead of c2 t, so that the vehicle can
start on the circle from rest:

    p_d = c + r [sin θ, cos θ, 0]
    v_d = r θ̇ [cos θ, −sin θ, 0]
    a_d = r θ̈ [cos θ, −sin θ, 0] − r θ̇² [sin θ, cos θ, 0]

θ̇ ramps from 0 to the cruise rate ω (= c2) along the quintic smoothstep over ``ramp_s``,
stays at ω (exactly the paper's form, shifted in phase), and ramps back to 0 at the end of
the requested turns. Increasing θ runs east -> north, counter-clockwise seen from above, as
the paper's c2 > 0 does; MAVLink's positive loiter radius means clockwise, so a paper-case-2
mission item has radius −10 m.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from sitl.mathops import SCALAR

Vec3 = tuple[float, float, float]
MIN_RAMP_S = 1.0


def _smooth(u: float) -> tuple[float, float, float]:
    """Quintic smoothstep s(u), its integral S(u) and derivative s'(u) on [0, 1]."""
    u2 = u * u
    s = u2 * u * (10.0 - 15.0 * u + 6.0 * u2)
    big_s = u2 * u2 * (2.5 - 3.0 * u + u2)
    ds = 30.0 * u2 * (1.0 - 2.0 * u + u2)
    return s, big_s, ds


def clockwise(radius_param_m: float) -> bool:
    """MAVLink ``NAV_LOITER_TURNS`` param3: positive radius is clockwise."""
    return radius_param_m > 0.0


def entry_phase_rad(centre_ned_m: Vec3, pos_ned_m: Vec3) -> float:
    """Phase θ of the circle point nearest ``pos`` (θ = 0, the east point, from the centre)."""
    dn, de = pos_ned_m[0] - centre_ned_m[0], pos_ned_m[1] - centre_ned_m[1]
    if math.hypot(dn, de) < 1e-3:
        return 0.0
    return math.atan2(dn, de)  # n = r sin θ, e = r cos θ


def circle_point(centre_ned_m: Vec3, radius_m: float, theta_rad: float) -> Vec3:
    return (centre_ned_m[0] + radius_m * math.sin(theta_rad), centre_ned_m[1] + radius_m * math.cos(theta_rad),
            centre_ned_m[2])


def loiter_phase(t_s, w, tr, tc, xp=SCALAR):
    """φ, φ̇, φ̈ at ``t_s`` after the circle began, for cruise rate ``w``, ramps of ``tr`` and a
    cruise of ``tc`` s. Every branch evaluated and chosen by ``xp.where``: ``xp=ARRAY`` on
    numpy arrays (the batch campaign's runs)."""
    t = xp.minimum(xp.maximum(t_s, 0.0), 2.0 * tr + tc)
    s, big_s, ds = _smooth(xp.minimum(t / tr, 1.0))
    up = (w * tr * big_s, w * s, w * ds / tr)
    cruise = (w * tr * 0.5 + w * (t - tr), w + 0.0 * t, 0.0 * t)
    u = xp.maximum((t - tr - tc) / tr, 0.0)  # ramp down: rate w (1 - s(u))
    s, big_s, ds = _smooth(u)
    down = (w * tr * 0.5 + w * tc + w * tr * (u - big_s), w * (1.0 - s), -w * ds / tr)
    return tuple(xp.where(t < tr, a, xp.where(t <= tr + tc, b, c)) for a, b, c in zip(up, cruise, down))


def loiter_phase_d34(t_s, w, tr, tc, xp=SCALAR):
    """φ⁽³⁾, φ⁽⁴⁾ at ``t_s`` after the circle began (zero in cruise and outside), as ``loiter_phase``."""
    t = t_s
    off = (t <= 0.0) | (t >= 2.0 * tr + tc) | ((tr <= t) & (t <= tr + tc)) if xp is not SCALAR else (
        t <= 0.0 or t >= 2.0 * tr + tc or tr <= t <= tr + tc)
    rising = t < tr
    u = xp.where(rising, t / tr, (t - tr - tc) / tr)
    sign = xp.where(rising, 1.0, -1.0)
    d2s = 60.0 * u - 180.0 * u * u + 120.0 * u * u * u
    d3s = 60.0 - 360.0 * u + 360.0 * u * u
    return (xp.where(off, 0.0 * u, sign * w * d2s / (tr * tr)), xp.where(off, 0.0 * u, sign * w * d3s / (tr * tr * tr)))


def circle_motion(c, r, th, dth, ddth, sin=math.sin, cos=math.cos):
    """Position, velocity and acceleration (NED) on the circle of centre ``c``, radius ``r`` at
    phase ``th`` turning at ``dth``, ``ddth`` (``sin=np.sin, cos=np.cos`` on arrays)."""
    st, ct = sin(th), cos(th)
    pos = (c[0] + r * st, c[1] + r * ct, c[2])
    vel = (r * dth * ct, -r * dth * st, 0.0)
    acc = (r * ddth * ct - r * dth * dth * st, -r * ddth * st - r * dth * dth * ct, 0.0)
    return pos, vel, acc


def circle_jerk_snap(r, th, t1, t2, t3, t4, sin=math.sin, cos=math.cos):
    """Jerk and snap (NED) on the circle at phase ``th`` with its derivatives ``t1..t4`` (see
    ``LoiterCircle.jerk_snap``)."""
    st, ct = sin(th), cos(th)
    a, b = r * (t3 - t1 ** 3), 3.0 * r * t1 * t2
    jerk = (a * ct - b * st, -a * st - b * ct, 0.0)
    a, b = r * (t4 - 6.0 * t1 * t1 * t2), r * (4.0 * t1 * t3 + 3.0 * t2 * t2 - t1 ** 4)
    return jerk, (a * ct - b * st, -a * st - b * ct, 0.0)


@dataclass(frozen=True)
class LoiterCircle:
    """``turns`` turns of radius ``radius_m`` around ``centre_ned_m`` from phase ``theta0_rad``.

    ``speed_m_s`` and ``accel_m_s2`` bound the tangential speed (r ω) and the acceleration;
    ``direction`` is +1 (counter-clockwise from above, the paper's) or −1 (clockwise).
    """

    centre_ned_m: Vec3
    radius_m: float
    turns: float
    t0_s: float
    speed_m_s: float
    accel_m_s2: float
    theta0_rad: float = 0.0
    direction: int = 1
    rate_rad_s: float = field(init=False)
    ramp_s: float = field(init=False)
    cruise_s: float = field(init=False)

    def __post_init__(self) -> None:
        if not (self.radius_m > 0 and self.turns > 0 and self.speed_m_s > 0 and self.accel_m_s2 > 0):
            raise ValueError("loiter radius, turns, speed and acceleration must all be > 0")
        if self.direction not in (1, -1):
            raise ValueError(f"direction must be +1 or -1, got {self.direction!r}")
        r = self.radius_m
        omega = min(self.speed_m_s / r, math.sqrt(0.8 * self.accel_m_s2 / r))  # centripetal within 80 %
        ramp = max(MIN_RAMP_S, 1.875 * r * omega / (0.6 * self.accel_m_s2))  # tangential peak within 60 %
        total = 2.0 * math.pi * self.turns
        if omega * ramp > total:  # too short for two full ramps: lower the rate, no cruise
            omega = total / ramp
        cruise = (total - omega * ramp) / omega
        object.__setattr__(self, "rate_rad_s", omega)
        object.__setattr__(self, "ramp_s", ramp)
        object.__setattr__(self, "cruise_s", cruise)

    @property
    def end_time_s(self) -> float:
        return self.t0_s + 2.0 * self.ramp_s + self.cruise_s

    def in_cruise(self, t_s: float) -> bool:
        """True while the phase rate is the constant ω (the paper's steady form)."""
        return self.t0_s + self.ramp_s <= t_s <= self.t0_s + self.ramp_s + self.cruise_s

    def phase(self, t_s: float) -> tuple[float, float, float]:
        """φ, φ̇, φ̈ (rad, rad/s, rad/s²): the unsigned phase travelled since ``t0``."""
        return loiter_phase(t_s - self.t0_s, self.rate_rad_s, self.ramp_s, self.cruise_s)

    def phase_d34(self, t_s: float) -> tuple[float, float]:
        """φ⁽³⁾, φ⁽⁴⁾ (rad/s³, rad/s⁴): zero in cruise, from the smoothstep's second and third
        derivatives on the ramps."""
        return loiter_phase_d34(t_s - self.t0_s, self.rate_rad_s, self.ramp_s, self.cruise_s)

    def jerk_snap(self, t_s: float) -> tuple[Vec3, Vec3]:
        """Desired jerk (m/s³) and snap (m/s⁴), NED. With θ's derivatives θ1..θ4:
        j = r(θ3 − θ1³)[cos θ, −sin θ] − 3 r θ1 θ2 [sin θ, cos θ] and
        s = r(θ4 − 6 θ1² θ2)[cos θ, −sin θ] − r(4 θ1 θ3 + 3 θ2² − θ1⁴)[sin θ, cos θ]."""
        phi, d1, d2 = self.phase(t_s)
        d3, d4 = self.phase_d34(t_s)
        k = self.direction
        return circle_jerk_snap(self.radius_m, self.theta0_rad + k * phi, k * d1, k * d2, k * d3, k * d4)

    def sample(self, t_s: float) -> tuple[Vec3, Vec3, Vec3]:
        """Desired position (m), velocity (m/s), acceleration (m/s²), NED."""
        phi, dphi, ddphi = self.phase(t_s)
        k = self.direction
        return circle_motion(self.centre_ned_m, self.radius_m, self.theta0_rad + k * phi, k * dphi, k * ddphi)

    @property
    def exit_point_ned_m(self) -> Vec3:
        return self.sample(self.end_time_s)[0]
