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
from dataclasses import dataclass
from typing import Callable

from mavreact.control.law import Reference
from mavreact.control.noise import PAPER_CASE2_PSD


class CaseName(str, enum.Enum):
    CASE1 = "case1"
    CASE2 = "case2"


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
                         heading(t_s, yaw_rate_rad_s), yaw_rate_rad_s)

    return reference


CASES = {
    CaseName.CASE1: Case(CaseName.CASE1, 40.0, _case1_reference, 0.0),
    CaseName.CASE2: Case(CaseName.CASE2, 60.0, circle_reference(CASE2_CIRCLE, CASE2_YAW_RATE_RAD_S),
                         PAPER_CASE2_PSD, circle=CASE2_CIRCLE, yaw_rate_rad_s=CASE2_YAW_RATE_RAD_S),
}


def get_case(name: str | CaseName) -> Case:
    """The case called ``name``; a ValueError naming the valid cases otherwise."""
    try:
        return CASES[CaseName(name)]
    except ValueError:
        valid = ", ".join(c.value for c in CaseName)
        raise ValueError(f"unknown case {name!r}; choose one of {valid}") from None
