"""The reactive law with feed-forward: the paper's law on a set-point, bounded as its
docstring proves, better than the plain law on a circle, and worse when its sign is broken."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from mavreact.control.controllers import ControllerConfig, controller_bounds
from mavreact.control.feedforward import FeedForward, reactive_ff_control, reference_rates
from mavreact.control.gains import CASE1
from mavreact.control.law import Reference
from mavreact.reproduce.cases import circle_case
from mavreact.reproduce.run import run_case

M = 4.34


def _on_circle(case):
    p0 = case.reference(0.0)
    return dataclasses.replace(case, initial_state=(*p0.pos_ned_m, 1.0, 0.0, 0.0, 0.0, *p0.vel_ned_m_s,
                                                    0.0, 0.0, 0.0))


def _rms_after(result, t0_s):
    e = result.error_m[result.t_s >= t0_s]
    return float(np.sqrt(np.mean(e * e)))


def test_that_on_a_set_point_it_is_the_papers_law_bit_for_bit():
    plain = run_case("case1", duration_s=3.0)
    ff = run_case("case1", duration_s=3.0, controller=ControllerConfig("reactive-ff"))
    assert np.array_equal(plain.state, ff.state)
    assert np.array_equal(plain.command, ff.command)


def test_that_the_torque_is_bounded_for_any_state_and_reference():
    """‖τ‖ ≤ α + k_ω(‖ω‖ + ω̄max) + τ̄max pointwise (so ≤ 2 k_ω ω_B once ‖ω‖ ≤ ω_B), and the
    fed-forward rate and torque respect their caps, however wild the reference."""
    rng = np.random.default_rng(7)
    ff = FeedForward()
    g = CASE1
    for _ in range(2000):
        q = rng.normal(size=4)
        q = tuple(q / np.linalg.norm(q))
        w = tuple(rng.normal(0, 3, 3))
        ref = Reference(tuple(rng.normal(0, 20, 3)), tuple(rng.normal(0, 10, 3)), tuple(rng.normal(0, 15, 3)),
                        None, 0.0, tuple(rng.normal(0, 50, 3)), tuple(rng.normal(0, 200, 3)))
        out = reactive_ff_control(tuple(rng.normal(0, 20, 3)), tuple(rng.normal(0, 5, 3)), q, w, ref, g, M, ff=ff)
        wb, tb = reference_rates(q, ref, M, ff)
        assert math.sqrt(sum(v * v for v in wb)) <= ff.rate_max_rad_s + 1e-12
        assert math.sqrt(sum(v * v for v in tb)) <= ff.torque_max_nm + 1e-12
        tau = math.sqrt(out[1] ** 2 + out[2] ** 2 + out[3] ** 2)
        bound = g.alpha + g.k_omega * (math.sqrt(sum(v * v for v in w)) + ff.rate_max_rad_s) + ff.torque_max_nm
        assert tau <= bound + 1e-9


def test_that_rate_and_torque_stay_within_the_proven_bounds_in_closed_loop():
    """A tight fast circle (r = 2 m at 4 m/s: the reference asks for more than the caps) from
    the paper's rest start: ‖ω‖ ≤ ω_B and ‖τ‖ ≤ 2 k_ω ω_B throughout."""
    b = controller_bounds("reactive-ff")
    assert b["omega_bound_rad_s"] == pytest.approx((5.0 + 3.0 * 0.5 + 0.5) / 3.0)
    assert b["torque_bound_nm"] == pytest.approx(2.0 * (5.0 + 3.0 * 0.5 + 0.5))
    result = run_case(circle_case(2.0, 4.0, 10.0), controller=ControllerConfig("reactive-ff"), physics_rate_hz=200.0)
    assert result.omega_max_rad_s <= b["omega_bound_rad_s"]
    assert result.tau_max_nm <= b["torque_bound_nm"]


def test_that_on_the_5_m_s_circle_it_beats_the_plain_law_and_a_broken_sign_is_worse():
    case = _on_circle(circle_case(10.0, 5.0, 22.0))
    plain = run_case(case, physics_rate_hz=200.0)
    ff = run_case(case, controller=ControllerConfig("reactive-ff"), physics_rate_hz=200.0)
    broken = run_case(case, controller=ControllerConfig("reactive-ff", feedforward=FeedForward(sign=-1.0)),
                      physics_rate_hz=200.0)
    rms_plain, rms_ff, rms_broken = (_rms_after(r, 20.0) for r in (plain, ff, broken))
    assert 0.6 < rms_plain < 0.75  # the 665 mm
    assert rms_ff < 0.01 * rms_plain
    assert rms_broken > 1.5 * rms_plain
    assert ff.tau_max_nm < CASE1.torque_bound_nm  # and within the paper's own 2α
