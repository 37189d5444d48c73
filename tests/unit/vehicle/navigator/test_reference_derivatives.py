"""Every trajectory generator's jerk and snap are the derivatives of its acceleration (checked
by central differences), so the feed-forward controllers get the reference's true rates."""
from __future__ import annotations

import math

import pytest

from mavreact.mission.loiter import LoiterCircle
from mavreact.mission.stages import Circle, Descend, Goto, Hold, Limits
from mavreact.mission.trajectory import MinJerkSegment
from mavreact.reproduce.cases import Circle as PaperCircle
from mavreact.vehicle.navigator import plan as plans
from mavreact.vehicle.navigator.offboard import OffboardPlan

H = 1e-4


def _diff(f, t):
    a, b = f(t + H), f(t - H)
    return tuple((x - y) / (2 * H) for x, y in zip(a, b))


def _check(acc_of_t, jerk_snap_of_t, times, tol=2e-4):
    """jerk = d acc/dt and snap = d jerk/dt at each time (relative to the signal's size)."""
    for t in times:
        jerk, snap = jerk_snap_of_t(t)
        num_jerk = _diff(acc_of_t, t)
        num_snap = _diff(lambda s: jerk_snap_of_t(s)[0], t)
        scale_j = max(1.0, max(abs(v) for v in jerk))
        scale_s = max(1.0, max(abs(v) for v in snap))
        assert all(abs(a - b) <= tol * scale_j for a, b in zip(jerk, num_jerk)), (t, jerk, num_jerk)
        assert all(abs(a - b) <= tol * scale_s for a, b in zip(snap, num_snap)), (t, snap, num_snap)


def test_that_the_min_jerk_segment_gives_its_jerk_and_snap():
    seg = MinJerkSegment((0.0, 0.0, -5.0), (30.0, -12.0, -9.0), 2.0, 5.0, 3.0, 4.0)
    times = [seg.t0_s + f * seg.duration_s for f in (0.05, 0.2, 0.5, 0.77, 0.95)]
    _check(lambda t: seg.sample(t)[2], seg.jerk_snap, times)
    assert seg.jerk_snap(seg.t0_s - 1.0) == ((0.0,) * 3, (0.0,) * 3)
    assert seg.jerk_snap(seg.end_time_s + 1.0) == ((0.0,) * 3, (0.0,) * 3)
    # the quintic's jerk at the start is 60 D / T³ along the line
    j0 = seg.jerk_snap(seg.t0_s + 1e-9)[0]
    assert j0[0] == pytest.approx(60.0 * 30.0 / seg.duration_s ** 3, rel=1e-6)


@pytest.mark.parametrize("direction", [1, -1])
def test_that_the_loiter_circle_gives_its_jerk_and_snap_on_ramps_and_in_cruise(direction):
    c = LoiterCircle((3.0, -4.0, -10.0), 10.0, 2.0, 1.0, 5.0, 3.0, 0.3, direction)
    tr = c.ramp_s
    times = [1.0 + tr * f for f in (0.1, 0.4, 0.8)] + [1.0 + tr + 0.5 * c.cruise_s] + \
            [c.end_time_s - tr * f for f in (0.7, 0.3)]
    _check(lambda t: c.sample(t)[2], c.jerk_snap, times)
    # in cruise it is the paper's circle: |jerk| = r ω³, |snap| = r ω⁴
    jerk, snap = c.jerk_snap(1.0 + tr + 0.5 * c.cruise_s)
    assert math.hypot(*jerk[:2]) == pytest.approx(10.0 * c.rate_rad_s ** 3, rel=1e-9)
    assert math.hypot(*snap[:2]) == pytest.approx(10.0 * c.rate_rad_s ** 4, rel=1e-9)


def test_that_the_paper_circle_gives_its_jerk_and_snap():
    c = PaperCircle(c1_m=10.0, c2_rad_s=0.5, c4_m=2.0, c5_rad_s=0.7)
    _check(c.acceleration, lambda t: (c.jerk(t), c.snap(t)), [0.3, 2.0, 7.1])


def test_that_mission_stages_pass_jerk_and_snap_on():
    lim = Limits()
    goto = Goto((0.0, 0.0, -5.0), (20.0, 10.0, -5.0), 0.0, lim, 2.0)
    _check(lambda t: goto.sample(t)[2], goto.jerk_snap, [0.5, 2.0, 4.0])
    circle = Circle(LoiterCircle((0.0, 0.0, -10.0), 10.0, 1.0, 0.0, 5.0, 3.0))
    _check(lambda t: circle.sample(t)[2], circle.jerk_snap, [0.3, 1.5, 6.0])
    descend = Descend((0.0, 0.0, -5.0), 0.0, 0.7)
    _check(lambda t: descend.sample(t)[2], descend.jerk_snap, [0.2, 0.5, 0.8, 1.5])
    assert Hold((1.0, 2.0, 3.0), 5.0).jerk_snap(1.0) == ((0.0,) * 3, (0.0,) * 3)


def test_that_flight_mode_plans_pass_jerk_and_snap_on():
    lim = plans.Limits(cruise_speed_m_s=5.0, climb_speed_m_s=3.0, descent_speed_m_s=1.5, accel_m_s2=3.0, jerk_m_s3=4.0)
    seg_plan = plans.SegmentPlan([plans.segment((0.0, 0.0, 0.0), (0.0, 0.0, -10.0), 0.0, lim),
                                  plans.segment((0.0, 0.0, -10.0), (15.0, 0.0, -10.0), 10.0, lim)])
    _check(lambda t: seg_plan.sample(t, None)[2], lambda t: seg_plan.jerk_snap(t, None), [1.0, 3.0, 12.0])
    ret = plans.return_plan((5.0, 5.0, -10.0), (0.0, 0.0, 0.0), 0.0, 30.0, lim, 0.7)
    _check(lambda t: ret.sample(t, None)[2], lambda t: ret.jerk_snap(t, None), [1.0, 5.0])
    for plan in (plans.Hold((0.0, 0.0, -3.0)), OffboardPlan(), plans.LandPlan((0.0, 0.0, -3.0), 0.0, 0.7)):
        assert plan.jerk_snap(1.0, None) == ((0.0,) * 3, (0.0,) * 3)


def test_that_the_orbit_gives_its_jerk_and_snap_on_the_approach_and_the_circle():
    from mavreact.vehicle.commander.state_machine import Autopilot
    from mavreact.vehicle.navigator.orbit import Orbit, OrbitPlan, OrbitYaw
    from mavreact.vehicle.services.params import ParamTable
    ap = Autopilot(ParamTable())
    plan = OrbitPlan(Orbit((0.0, 0.0, -10.0), 8.0, 4.0, OrbitYaw.UNCONTROLLED), ap, (20.0, 0.0, -10.0), 0.0)
    t_on = plan.approach.end_time_s
    _check(lambda t: plan.sample(t, None)[2], lambda t: plan.jerk_snap(t, None),
           [0.3 * t_on, 0.7 * t_on, t_on + 0.5, t_on + 20.0])


def test_that_a_spline_leg_gives_its_jerk_and_snap():
    from mavreact.mission.stages import SplineLeg
    leg = SplineLeg((0.0, 0.0, -10.0), (3.0, 1.0, 0.0), (30.0, 12.0, -14.0), (2.0, -1.0, 0.0), 1.0, Limits(), 2.0)
    T = leg.duration_s
    _check(lambda t: leg.sample(t)[2], leg.jerk_snap, [1.0 + f * T for f in (0.1, 0.35, 0.6, 0.9)])
