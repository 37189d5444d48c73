"""The minimum-jerk segment: ends at rest on its end points, and stays within its limits."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mavreact.mission.stages import Hold
from mavreact.mission.trajectory import MinJerkSegment, speed_limit_along

coord = st.floats(-200, 200, allow_nan=False)
point = st.tuples(coord, coord, coord)
limit = st.floats(0.2, 20.0)


def _sampled(seg, n=801):
    ts = np.linspace(seg.t0_s, seg.end_time_s, n)
    p, v, a = (np.array(x) for x in zip(*(seg.sample(t) for t in ts)))
    return ts, p, v, a


@settings(max_examples=25, deadline=None)
@given(point, point, limit, limit, limit)
def test_that_a_segment_respects_its_speed_acceleration_and_jerk_limits(p0, p1, v, a, j):
    seg = MinJerkSegment(p0, p1, 3.0, v, a, j)
    ts, _, vel, acc = _sampled(seg)
    assert np.linalg.norm(vel, axis=1).max() <= v * (1 + 1e-9)
    assert np.linalg.norm(acc, axis=1).max() <= a * (1 + 1e-9)
    if seg.duration_s > 1e-3:
        jerk = np.linalg.norm(np.diff(acc, axis=0), axis=1) / np.diff(ts)
        assert jerk.max() <= j * (1 + 1e-2)


@settings(max_examples=25, deadline=None)
@given(point, point)
def test_that_a_segment_starts_and_ends_at_rest_on_its_end_points(p0, p1):
    seg = MinJerkSegment(p0, p1, 1.0, 5.0, 3.0, 4.0)
    for t, target in ((0.0, p0), (1.0, p0), (seg.end_time_s, p1), (seg.end_time_s + 5, p1)):
        pos, vel, acc = seg.sample(t)
        assert pos == pytest.approx(target, abs=1e-9)
        assert vel == pytest.approx((0, 0, 0), abs=1e-9)
        assert acc == pytest.approx((0, 0, 0), abs=1e-9)


def test_that_velocity_and_acceleration_are_the_derivatives_of_position():
    seg = MinJerkSegment((0, 0, 0), (30, -40, -10), 0.0, 5.0, 3.0, 4.0)
    ts, p, v, a = _sampled(seg, 20001)
    assert np.abs(np.gradient(p, ts, axis=0) - v)[5:-5].max() < 1e-4
    assert np.abs(np.gradient(v, ts, axis=0) - a)[5:-5].max() < 1e-4


def test_that_the_shortest_duration_is_set_by_the_binding_limit():
    # 100 m at 5 m/s: speed binds, T = 1.875 * 100 / 5 = 37.5 s
    assert MinJerkSegment((0, 0, 0), (100, 0, 0), 0, 5.0, 10.0, 100.0).duration_s == pytest.approx(37.5)
    # 1 m with tight acceleration: T = sqrt(5.7735 / 0.1)
    assert MinJerkSegment((0, 0, 0), (1, 0, 0), 0, 50.0, 0.1, 100.0).duration_s == pytest.approx(math.sqrt(57.735), rel=1e-4)


def test_that_vertical_limits_apply_along_climbs_and_descents():
    assert speed_limit_along((0, 0, -1), 5, 3, 1) == pytest.approx(3)
    assert speed_limit_along((0, 0, 1), 5, 3, 1) == pytest.approx(1)
    assert speed_limit_along((1, 0, 0), 5, 3, 1) == pytest.approx(5)
    # 45 degree climb: horizontal 5/cos45 = 7.07, vertical 3/sin45 = 4.24
    assert speed_limit_along((1, 0, -1), 5, 3, 1) == pytest.approx(3 * math.sqrt(2))


def test_that_non_positive_limits_are_refused():
    with pytest.raises(ValueError, match="v_max_m_s"):
        MinJerkSegment((0, 0, 0), (1, 0, 0), 0, 0.0, 1.0, 1.0)


def test_that_hold_stays_put():
    assert Hold((1.0, 2.0, -3.0)).sample(99.0) == ((1.0, 2.0, -3.0), (0, 0, 0), (0, 0, 0))
