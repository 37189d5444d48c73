"""The paper's simulation cases: set-points, the case 2 circle and heading, noise, duration.

Case 1 (Sec. V-A): the constant set-point p_d = [5, 5, -10] m NED from rest at the origin,
level; 40 s. Case 2 (Sec. V-B): the circle
    p_d(t) = [c1 sin c2 t, c1 cos c2 t, c3 - c4 sin c5 t]
with c1 = 10 m, c2 = 0.15 rad/s, c3 = -10 m, c4 = 0 m, c5 = 0 rad/s, tracked with eq. (34);
the heading b(t) = [cos ω̄t, sin ω̄t, 0] turns at ω̄_z = 2 rad/s (ḃ = ω̄_z e3 × b, b(0) = e1)
and band-limited white noise of PSD 5e-6 is added to every state the law uses; 60 s.
Both start at rest, level, at the origin, with the paper's case 1 gains.
"""
from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass

from mavreact.control.law import Reference
from mavreact.control.noise import PAPER_CASE2_PSD


class CaseName(str, enum.Enum):
    CASE1 = "case1"
    CASE2 = "case2"
    CIRCLE = "circle"  # a steady circle of any radius and speed (``circle_case``), for comparisons


@dataclass(frozen=True)
class Circle:
    """The case 2 trajectory of the paper (m, rad/s)."""

    c1_m: float = 10.0
    c2_rad_s: float = 0.15
    c3_m: float = -10.0
    c4_m: float = 0.0
    c5_rad_s: float = 0.0

    def position(self, t_s: float) -> tuple:
        """p_d(t), m NED."""
        c1, c2, c3, c4, c5 = self.c1_m, self.c2_rad_s, self.c3_m, self.c4_m, self.c5_rad_s
        return (c1 * math.sin(c2 * t_s), c1 * math.cos(c2 * t_s), c3 - c4 * math.sin(c5 * t_s))

    def velocity(self, t_s: float) -> tuple:
        """ṗ_d(t), m/s NED."""
        c1, c2, c4, c5 = self.c1_m, self.c2_rad_s, self.c4_m, self.c5_rad_s
        return (c1 * c2 * math.cos(c2 * t_s), -c1 * c2 * math.sin(c2 * t_s), -c4 * c5 * math.cos(c5 * t_s))

    def acceleration(self, t_s: float) -> tuple:
        """p̈_d(t), m/s² NED."""
        c1, c2, c4, c5 = self.c1_m, self.c2_rad_s, self.c4_m, self.c5_rad_s
        return (-c1 * c2 * c2 * math.sin(c2 * t_s), -c1 * c2 * c2 * math.cos(c2 * t_s),
                c4 * c5 * c5 * math.sin(c5 * t_s))

    def jerk(self, t_s: float) -> tuple:
        """p_d⁽³⁾(t), m/s³ NED."""
        c1, c2, c4, c5 = self.c1_m, self.c2_rad_s, self.c4_m, self.c5_rad_s
        return (-c1 * c2 ** 3 * math.cos(c2 * t_s), c1 * c2 ** 3 * math.sin(c2 * t_s), c4 * c5 ** 3 * math.cos(c5 * t_s))

    def snap(self, t_s: float) -> tuple:
        """p_d⁽⁴⁾(t), m/s⁴ NED."""
        c1, c2, c4, c5 = self.c1_m, self.c2_rad_s, self.c4_m, self.c5_rad_s
        return (c1 * c2 ** 4 * math.sin(c2 * t_s), c1 * c2 ** 4 * math.cos(c2 * t_s), -c4 * c5 ** 4 * math.sin(c5 * t_s))


def heading(t_s: float, yaw_rate_rad_s: float) -> tuple:
    """b(t) = [cos ω̄t, sin ω̄t] (NED x, y): the solution of ḃ = ω̄_z e3 × b, b(0) = e1."""
    return (math.cos(yaw_rate_rad_s * t_s), math.sin(yaw_rate_rad_s * t_s))


@dataclass(frozen=True)
class Case:
    """One reproduction case: what the vehicle is asked to do and how it is disturbed.

    ``reference(t_s)`` gives the law's Reference at sim time t; ``noise_psd`` is the PSD of
    the white noise on the law's inputs (0: none); ``initial_state`` is the 13-state layout
    of ``sitl.model``.
    """

    name: CaseName
    duration_s: float
    reference: Callable[[float], Reference]
    noise_psd: float
    initial_state: tuple = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    circle: Circle | None = None
    yaw_rate_rad_s: float = 0.0


CASE1_SETPOINT_NED_M = (5.0, 5.0, -10.0)
_CASE1_REFERENCE = Reference(pos_ned_m=CASE1_SETPOINT_NED_M)


def _case1_reference(_t_s: float) -> Reference:
    return _CASE1_REFERENCE


CASE2_CIRCLE = Circle()
CASE2_YAW_RATE_RAD_S = 2.0


def circle_reference(circle: Circle, yaw_rate_rad_s: float) -> Callable[[float], Reference]:
    """The Reference of eq. (34) along ``circle`` with the turning heading b(t)."""

    def reference(t_s: float) -> Reference:
        return Reference(circle.position(t_s), circle.velocity(t_s), circle.acceleration(t_s),
                         heading(t_s, yaw_rate_rad_s), yaw_rate_rad_s, circle.jerk(t_s), circle.snap(t_s))

    return reference


CASES = {
    CaseName.CASE1: Case(CaseName.CASE1, 40.0, _case1_reference, 0.0),
    CaseName.CASE2: Case(CaseName.CASE2, 60.0, circle_reference(CASE2_CIRCLE, CASE2_YAW_RATE_RAD_S),
                         PAPER_CASE2_PSD, circle=CASE2_CIRCLE, yaw_rate_rad_s=CASE2_YAW_RATE_RAD_S),
}


CIRCLE_DURATION_S = 60.0


def circle_case(radius_m: float, speed_m_s: float, duration_s: float = CIRCLE_DURATION_S,
                yaw_rate_rad_s: float = 0.0) -> Case:
    """A circle of ``radius_m`` flown at ``speed_m_s`` in the paper's case 2 form (centre at the
    origin, 10 m up, c2 = speed / radius), from the case's rest start at the origin, no noise.

    ``yaw_rate_rad_s`` > 0 turns the heading as case 2 does; 0 flies without yaw control.
    ``circle_case(10, 1.5, yaw_rate_rad_s=2)`` is case 2 without its noise.
    """
    for name, v in (("radius", radius_m), ("speed", speed_m_s), ("duration", duration_s)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"circle {name} must be a finite number > 0, got {v!r}")
    circle = Circle(c1_m=float(radius_m), c2_rad_s=float(speed_m_s) / float(radius_m))
    if yaw_rate_rad_s:
        reference = circle_reference(circle, yaw_rate_rad_s)
    else:
        def reference(t_s: float) -> Reference:
            return Reference(circle.position(t_s), circle.velocity(t_s), circle.acceleration(t_s), None, 0.0,
                             circle.jerk(t_s), circle.snap(t_s))
    return Case(CaseName.CIRCLE, float(duration_s), reference, 0.0, circle=circle, yaw_rate_rad_s=yaw_rate_rad_s)


def get_case(name: str | CaseName) -> Case:
    """The case called ``name``; a ValueError naming the valid cases otherwise."""
    try:
        return CASES[CaseName(name)]
    except (ValueError, KeyError):
        valid = ", ".join(c.value for c in CASES)
        raise ValueError(f"unknown case {name!r}; choose one of {valid}") from None
