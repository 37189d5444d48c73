"""The loiter circle: the paper's case 2 form in cruise, consistent derivatives, smooth ends."""
from __future__ import annotations

import math

import pytest

from mavreact.mission.loiter import LoiterCircle, circle_point, entry_phase_rad

CENTRE = (1.0, -2.0, -10.0)


def paper_case2(t):
    """Eqs. of the paper's case 2 with c1 = 10, c2 = 0.15, c3 = -10, c4 = c5 = 0."""
    c1, c2, c3 = 10.0, 0.15, -10.0
    return ((c1 * math.sin(c2 * t), c1 * math.cos(c2 * t), c3),
            (c1 * c2 * math.cos(c2 * t), -c1 * c2 * math.sin(c2 * t), 0.0),
            (-c1 * c2 ** 2 * math.sin(c2 * t), -c1 * c2 ** 2 * math.cos(c2 * t), 0.0))


def test_that_cruise_is_the_papers_circle_shifted_in_phase():
    c = LoiterCircle((0.0, 0.0, -10.0), 10.0, 3.0, t0_s=5.0, speed_m_s=1.5, accel_m_s2=3.0)
    assert c.rate_rad_s == pytest.approx(0.15)
    phi_cruise_start = c.phase(c.t0_s + c.ramp_s)[0]  # phase travelled during the ramp
    t_shift = c.t0_s + c.ramp_s - phi_cruise_start / 0.15
    for t in (c.t0_s + c.ramp_s + 1.0, c.t0_s + c.ramp_s + 17.3, c.t0_s + c.ramp_s + c.cruise_s - 0.5):
        assert c.in_cruise(t)
        for got, want in zip(c.sample(t), paper_case2(t - t_shift)):
            assert got == pytest.approx(want, abs=1e-9)


@pytest.mark.parametrize("direction", [1, -1])
def test_that_velocity_and_acceleration_are_the_derivatives_of_position(direction):
    c = LoiterCircle(CENTRE, 7.0, 1.25, t0_s=2.0, speed_m_s=2.0, accel_m_s2=1.5, theta0_rad=0.4, direction=direction)
    h = 1e-4
    t = c.t0_s
    while t < c.end_time_s:
        p_minus, v_minus, _ = c.sample(t - h)
        p_plus, v_plus, _ = c.sample(t + h)
        _, v, a = c.sample(t)
        for k in range(3):
            assert (p_plus[k] - p_minus[k]) / (2 * h) == pytest.approx(v[k], abs=1e-5)
            assert (v_plus[k] - v_minus[k]) / (2 * h) == pytest.approx(a[k], abs=1e-4)
        t += 0.37


def test_that_it_starts_and_ends_at_rest_after_the_requested_turns():
    c = LoiterCircle(CENTRE, 5.0, 2.0, t0_s=0.0, speed_m_s=3.0, accel_m_s2=2.0, theta0_rad=1.0)
    p0, v0, a0 = c.sample(0.0)
    p1, v1, a1 = c.sample(c.end_time_s)
    assert p0 == pytest.approx(circle_point(CENTRE, 5.0, 1.0))
    assert p1 == pytest.approx(p0, abs=1e-9)  # two whole turns
    assert max(map(abs, v0 + v1 + a0 + a1)) < 1e-9
    assert c.phase(c.end_time_s)[0] == pytest.approx(4 * math.pi)


def test_that_speed_and_acceleration_stay_within_limits():
    c = LoiterCircle(CENTRE, 10.0, 1.0, t0_s=0.0, speed_m_s=5.0, accel_m_s2=1.0)
    n = 2000
    for i in range(n + 1):
        _, v, a = c.sample(c.end_time_s * i / n)
        assert math.hypot(*v) <= 5.0 + 1e-9
        assert math.hypot(*a) <= 1.0 + 1e-9


def test_that_a_positive_mavlink_radius_direction_is_clockwise_seen_from_above():
    c = LoiterCircle((0.0, 0.0, 0.0), 10.0, 1.0, 0.0, 1.0, 1.0, theta0_rad=0.0, direction=-1)
    _, v, _ = c.sample(c.ramp_s + 1.0)
    p, _, _ = c.sample(c.ramp_s + 1.0)
    # clockwise from above (north up, east right): the z of (p x v) in (east, north) axes is negative
    assert p[1] * v[0] - p[0] * v[1] < 0


def test_that_the_entry_phase_is_the_nearest_circle_point():
    theta = entry_phase_rad((0.0, 0.0, -5.0), (3.0, 4.0, -5.0))
    assert circle_point((0.0, 0.0, -5.0), 10.0, theta) == pytest.approx((6.0, 8.0, -5.0))
