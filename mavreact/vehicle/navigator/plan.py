"""What each flight mode flies: small objects turning sim time (and the state) into a desired
position, velocity and acceleration (NED, SI) for the tracking law (34).

Every plan is a ``Plan``: ``sample(t_s, state) -> (pos, vel, acc)`` and ``done(t_s, state) ->
bool``, and, where the plan has something to say, ``jerk_snap`` (for the feed-forward
controllers), ``attitude_target`` (attitude set-points instead of a position reference),
``yaw_reference`` (a heading of its own) and ``descending_steadily`` (the land detector's cue);
a plan that derives from ``Plan`` gets the "nothing to say" answer of the others.
Straight moves are rest-to-rest minimum-jerk segments (``mavreact.mission.trajectory``) within
the PX4-named speed/acceleration/jerk limits; landing descends at a constant speed reached with
a bounded acceleration, never more than ``LAND_LEAD_M`` below the vehicle so that the law asks
for a gentle push once on the ground, not for an ever-growing one.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Protocol

from mavreact.mission import stages
from mavreact.mission.limits import Limits
from mavreact.mission.trajectory import MinJerkSegment

if TYPE_CHECKING:
    from mavreact.control.attitude import AttitudeTarget
    from mavreact.estimation.state import VehicleState

__all__ = ["Hold", "Limits", "LandPlan", "Plan", "SegmentPlan", "ThenPlan", "return_plan", "segment",
           "heading_from_yaw"]

Vec3 = tuple[float, float, float]
Heading = tuple[float, float]  # (cos yaw, sin yaw)
ZERO: Vec3 = (0.0, 0.0, 0.0)
LAND_LEAD_M = 1.0
LAND_ACCEL_M_S2 = 1.0


class Plan(Protocol):
    """What a flight mode flies (``Autopilot.plan``). ``sample`` and ``done`` are every plan's
    own; the others have a default here (a plan class derives from ``Plan`` to take them)."""

    def sample(self, t_s: float, state: VehicleState) -> tuple[Vec3, Vec3, Vec3]:
        """The desired position, velocity and acceleration (NED, SI) at sim time ``t_s``."""
        ...

    def done(self, t_s: float, state: VehicleState) -> bool:
        ...

    def jerk_snap(self, t_s: float, state: VehicleState) -> tuple[Vec3, Vec3]:
        """The reference's third and fourth derivatives (zero: a plan that has none)."""
        return ZERO, ZERO

    def attitude_target(self, t_s: float, state: VehicleState) -> AttitudeTarget | None:
        """Attitude / body-rate set-points to fly instead of ``sample`` (None: a position plan)."""
        return None

    def yaw_reference(self, t_s: float, state: VehicleState) -> tuple[Heading | None, float] | None:
        """(heading, yaw rate rad/s) of the plan's own, the heading None for no yaw control
        (None: the autopilot's heading hold)."""
        return None

    def descending_steadily(self, t_s: float) -> bool | None:
        """Is the plan descending at its landing speed (None: it does not say; the land
        detector then looks at the velocity set-point)."""
        return None


class Hold(stages.Hold, Plan):
    """The mission's hold (``mission.stages.Hold``) as a flight mode's plan."""


def segment(p0, p1, t0_s: float, limits: Limits, v_max_m_s: float | None = None) -> MinJerkSegment:
    v = limits.speed_along(p0, p1)
    if v_max_m_s is not None and v_max_m_s > 0:
        v = min(v, v_max_m_s)
    return MinJerkSegment(tuple(p0), tuple(p1), t0_s, v, limits.accel_m_s2, limits.jerk_m_s3)


class SegmentPlan(Plan):
    """Fly a chain of rest-to-rest segments, then hold the last point."""

    def __init__(self, segments: list[MinJerkSegment]) -> None:
        self.segments = segments

    @property
    def end_time_s(self) -> float:
        return self.segments[-1].end_time_s

    @property
    def end_point(self) -> tuple:
        return tuple(self.segments[-1].p1_ned_m)

    def sample(self, t_s: float, state: VehicleState) -> tuple[Vec3, Vec3, Vec3]:
        for seg in self.segments:
            if t_s < seg.end_time_s:
                return seg.sample(t_s)
        return self.segments[-1].sample(t_s)

    def jerk_snap(self, t_s: float, state: VehicleState) -> tuple[Vec3, Vec3]:
        for seg in self.segments:
            if t_s < seg.end_time_s:
                return seg.jerk_snap(t_s)
        return ZERO, ZERO

    def done(self, t_s: float, state: VehicleState) -> bool:
        return t_s >= self.end_time_s


class LandPlan(Plan):
    """Descend at ``speed`` above a fixed north/east, starting at rest at ``t0_s``."""

    def __init__(self, start_ned_m, t0_s: float, speed_m_s: float) -> None:
        self.start = tuple(start_ned_m)
        self.t0_s = t0_s
        self.speed = speed_m_s
        self.ramp_s = speed_m_s / LAND_ACCEL_M_S2

    def descending_steadily(self, t_s: float) -> bool:
        return t_s - self.t0_s >= self.ramp_s

    def sample(self, t_s: float, state: VehicleState) -> tuple[Vec3, Vec3, Vec3]:
        tau = max(0.0, t_s - self.t0_s)
        if tau < self.ramp_s:
            dz, vz, az = 0.5 * LAND_ACCEL_M_S2 * tau * tau, LAND_ACCEL_M_S2 * tau, LAND_ACCEL_M_S2
        else:
            dz, vz, az = 0.5 * LAND_ACCEL_M_S2 * self.ramp_s ** 2 + self.speed * (tau - self.ramp_s), self.speed, 0.0
        z = self.start[2] + dz
        if state is not None and z > state.pos_ned_m[2] + LAND_LEAD_M:
            z = state.pos_ned_m[2] + LAND_LEAD_M
        return (self.start[0], self.start[1], z), (0.0, 0.0, vz), (0.0, 0.0, az)

    def jerk_snap(self, t_s: float, state: VehicleState) -> tuple[Vec3, Vec3]:
        """Zero: the descent's acceleration is piecewise constant (its steps carry no snap)."""
        return ZERO, ZERO

    def done(self, t_s: float, state: VehicleState) -> bool:
        return False


class ThenPlan(Plan):
    """``first`` until it is done (by time), then ``make_second(t_end_s, end_point)``."""

    def __init__(self, first: SegmentPlan, make_second) -> None:
        self.first = first
        self.make_second = make_second
        self.second = None

    def current(self, t_s):
        if self.second is None and t_s >= self.first.end_time_s:
            self.second = self.make_second(self.first.end_time_s, self.first.end_point)
        return self.second if self.second is not None else self.first

    def sample(self, t_s: float, state: VehicleState) -> tuple[Vec3, Vec3, Vec3]:
        return self.current(t_s).sample(t_s, state)

    def jerk_snap(self, t_s: float, state: VehicleState) -> tuple[Vec3, Vec3]:
        return self.current(t_s).jerk_snap(t_s, state)

    def done(self, t_s: float, state: VehicleState) -> bool:
        return self.current(t_s).done(t_s, state)

    def descending_steadily(self, t_s: float) -> bool:
        plan = self.current(t_s)
        return isinstance(plan, LandPlan) and plan.descending_steadily(t_s)


def return_plan(pos_ned_m, home_ned_m, t0_s: float, return_alt_m: float, limits: Limits, land_speed_m_s: float):
    """PX4's return: climb to the return altitude above home (or stay higher), fly over home,
    land."""
    z_rtl = min(pos_ned_m[2], home_ned_m[2] - return_alt_m)
    p1 = (pos_ned_m[0], pos_ned_m[1], z_rtl)
    p2 = (home_ned_m[0], home_ned_m[1], z_rtl)
    climb = segment(pos_ned_m, p1, t0_s, limits)
    cruise = segment(p1, p2, climb.end_time_s, limits)
    return ThenPlan(SegmentPlan([climb, cruise]), lambda t, p: LandPlan(p, t, land_speed_m_s))


def heading_from_yaw(yaw_rad: float) -> tuple:
    return (math.cos(yaw_rad), math.sin(yaw_rad))
