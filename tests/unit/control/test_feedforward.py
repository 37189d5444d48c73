"""The reactive law with feed-forward: the paper's law on a set-point with the paper's gains,
the flatness terms against finite differences, the reference a solution of the closed loop
(scipy), the paper's Theorem 2 bounds kept pointwise and in closed loop, within 1.5x of
SE(3) on the 5 m/s circle, and worse than no feed-forward when its sign is broken."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mavreact.control.controllers import ControllerConfig, controller_bounds
from mavreact.control.feedforward import (
    DEFAULT_FEEDFORWARD,
    PAPER_GAINS_FEEDFORWARD,
    FeedForward,
    FeedForwardError,
    reactive_ff_control,
    reference_rates,
)
from mavreact.control.gains import CASE1
from mavreact.control.law import Reference
from mavreact.reproduce.cases import Circle, circle_case
from mavreact.reproduce.run import run_case

M, G = 4.34, 9.81
J = np.array([0.082, 0.0845, 0.1377])
E3 = np.array([0.0, 0.0, 1.0])
# a circle that also climbs and sinks, so that every component of jerk and snap is non-zero
WAVY = Circle(c1_m=6.0, c2_rad_s=0.6, c3_m=-10.0, c4_m=1.5, c5_rad_s=0.9)


def _ref(c: Circle, t):
    return Reference(c.position(t), c.velocity(t), c.acceleration(t), None, 0.0, c.jerk(t), c.snap(t))


def _on_circle(case):
    p0 = case.reference(0.0)
    return dataclasses.replace(case, initial_state=(*p0.pos_ned_m, 1.0, 0.0, 0.0, 0.0, *p0.vel_ned_m_s,
                                                    0.0, 0.0, 0.0))


def _rms_after(result, t0_s):
    e = result.error_m[result.t_s >= t0_s]
    return float(np.sqrt(np.mean(e * e)))


def _thrust_axis(t):
    """z_d(t) = f_d/‖f_d‖, f_d = m (g e3 − p̈_d): the independent path (numpy, no jerk/snap)."""
    f = M * (G * E3 - np.array(WAVY.acceleration(t)))
    return f / np.linalg.norm(f)


def _quat_from_R(r):
    w = math.sqrt(max(0.0, 1.0 + r[0, 0] + r[1, 1] + r[2, 2])) / 2.0
    return (w, (r[2, 1] - r[1, 2]) / (4 * w), (r[0, 2] - r[2, 0]) / (4 * w), (r[1, 0] - r[0, 1]) / (4 * w))


def _aligned_attitude(zd):
    """A body→NED rotation whose body z is ``zd`` (x kept near north)."""
    x = np.array([1.0, 0.0, 0.0]) - zd[0] * zd
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(zd, x), zd])


def test_that_with_the_papers_gains_on_a_set_point_it_is_the_papers_law_bit_for_bit():
    plain = run_case("case1", duration_s=3.0)
    ff = run_case("case1", duration_s=3.0, controller=ControllerConfig("reactive-ff", feedforward=PAPER_GAINS_FEEDFORWARD))
    assert np.array_equal(plain.state, ff.state)
    assert np.array_equal(plain.command, ff.command)


def test_that_the_fed_forward_rate_and_acceleration_are_those_of_the_thrust_axis():
    """w = z_d × ż_d and ẇ against central differences of z_d(t) and of w(t)."""
    ff = FeedForward(rate_max_rad_s=100.0, torque_max_nm=100.0)
    h = 1e-4
    for t in (0.3, 1.7, 4.2):
        zd = _thrust_axis(t)
        dz = (_thrust_axis(t + h) - _thrust_axis(t - h)) / (2 * h)
        w_of = lambda s: np.cross(_thrust_axis(s), (_thrust_axis(s + h) - _thrust_axis(s - h)) / (2 * h))  # noqa: E731
        dw = (w_of(t + 1e-3) - w_of(t - 1e-3)) / 2e-3
        r = _aligned_attitude(zd)
        wb, tb = reference_rates(_quat_from_R(r), _ref(WAVY, t), M, ff)
        w = np.cross(zd, dz)
        assert np.allclose(wb, r.T @ w, atol=1e-6)
        assert np.linalg.norm(w) > 0.1  # a real test: the reference turns
        wbn = r.T @ w
        assert np.allclose(tb, J * (r.T @ dw) + np.cross(wbn, J * wbn), atol=2e-4)


def test_that_started_on_the_reference_it_stays_on_it():
    """The reference is a solution of the closed loop: rigid body integrated by scipy, started
    on the wavy circle with body z on z_d and ω = ω̄; the error stays at the integrator's.
    Without the feed-forward the same start leaves the reference (the terms matter)."""
    ff = FeedForward(rate_max_rad_s=10.0, torque_max_nm=10.0)
    zd = _thrust_axis(0.0)
    q0 = _quat_from_R(_aligned_attitude(zd))
    w0, _ = reference_rates(q0, _ref(WAVY, 0.0), M, ff)

    def worst_error(law_ff):
        def f(t, s):
            p, v, q, w = s[0:3], s[3:6], s[6:10] / np.linalg.norm(s[6:10]), s[10:13]
            out = reactive_ff_control(tuple(p), tuple(v), tuple(q), tuple(w), _ref(WAVY, t), CASE1, M, G, ff=law_ff)
            qw, qx, qy, qz = q
            rz = np.array([2 * (qx * qz + qw * qy), 2 * (qy * qz - qw * qx), 1 - 2 * (qx * qx + qy * qy)])
            dq = 0.5 * np.array([-qx * w[0] - qy * w[1] - qz * w[2], qw * w[0] + qy * w[2] - qz * w[1],
                                 qw * w[1] + qz * w[0] - qx * w[2], qw * w[2] + qx * w[1] - qy * w[0]])
            return np.concatenate([v, G * E3 - out[0] * rz / M, dq, (np.array(out[1:4]) - np.cross(w, J * w)) / J])

        s0 = np.concatenate([WAVY.position(0.0), WAVY.velocity(0.0), q0, w0])
        sol = solve_ivp(f, (0.0, 2.0), s0, rtol=1e-9, atol=1e-11, dense_output=True)
        return max(np.linalg.norm(sol.sol(t)[0:3] - np.array(WAVY.position(t))) for t in np.linspace(0, 2, 21))

    assert worst_error(ff) < 1e-5
    assert worst_error(FeedForward(rate_max_rad_s=0.0, torque_max_nm=0.0)) > 1e-3


def test_that_the_torque_is_capped_at_alpha_and_keeps_the_sign_of_the_papers_for_any_state():
    """‖τ‖ ≤ α, and ωᵀτ ≤ ‖ω‖(α − k_ω‖ω‖)·s with s = ‖τ‖/‖u − k_ω ω‖ ∈ (0, 1], u the injected
    torque (‖u‖ ≤ α): Theorem 2's premise; the fed-forward rate and torque within their caps,
    however wild the reference and the state."""
    rng = np.random.default_rng(7)
    ff = DEFAULT_FEEDFORWARD
    g = CASE1
    capped = 0
    for _ in range(2000):
        q = rng.normal(size=4)
        q = tuple(q / np.linalg.norm(q))
        w = np.array(rng.normal(0, 3, 3))
        ref = Reference(tuple(rng.normal(0, 20, 3)), tuple(rng.normal(0, 10, 3)), tuple(rng.normal(0, 15, 3)),
                        None, 0.0, tuple(rng.normal(0, 50, 3)), tuple(rng.normal(0, 200, 3)))
        out = reactive_ff_control(tuple(rng.normal(0, 20, 3)), tuple(rng.normal(0, 5, 3)), q, tuple(w), ref, g, M,
                                  ff=ff)
        wb, tb = reference_rates(q, ref, M, ff)
        assert np.linalg.norm(wb) <= ff.rate_max_rad_s + 1e-12
        assert np.linalg.norm(tb) <= ff.torque_max_nm + 1e-12
        tau = np.array(out[1:4])
        assert np.linalg.norm(tau) <= g.alpha * (1 + 1e-12)
        nw = np.linalg.norm(w)
        if nw > g.alpha / g.k_omega:
            assert w @ tau < 0  # V̇ < 0 outside the ball
        capped += np.linalg.norm(tau) > g.alpha * (1 - 1e-9)
        # thrust (32) = ‖f_u‖, whose feedback part is capped at m a_max
        f_ref = np.linalg.norm(M * (G * E3 - np.array(ref.acc_ned_m_s2)))
        assert out[0] <= f_ref + M * ff.accel_max_m_s2 + 1e-9
    assert capped > 100  # the cap was exercised


def test_that_rate_and_torque_stay_within_the_papers_bounds_in_closed_loop():
    """A tight fast circle (r = 2 m at 4 m/s: the reference asks for more than the caps) from
    the paper's rest start: ‖ω‖ ≤ (α/k_ω)√(J_max/J_min), ‖ω − ω̄‖ ≤ that + ω̄max and ‖τ‖ ≤ α
    throughout."""
    b = controller_bounds("reactive-ff")
    assert b["omega_bound_rad_s"] == pytest.approx(5.0 / 3.0 * math.sqrt(0.1377 / 0.082))
    assert b["torque_bound_nm"] == pytest.approx(5.0)
    case = circle_case(2.0, 4.0, 10.0)
    result = run_case(case, controller=ControllerConfig("reactive-ff"), physics_rate_hz=200.0)
    assert result.omega_max_rad_s <= b["omega_bound_rad_s"]
    assert result.tau_max_nm <= b["torque_bound_nm"] * (1 + 1e-12)
    ff = DEFAULT_FEEDFORWARD
    worst = 0.0
    for t, x in zip(result.t_s, result.state):
        wb, _ = reference_rates(tuple(x[3:7]), case.reference(t), M, ff)
        worst = max(worst, float(np.linalg.norm(x[10:13] - np.array(wb))))
    assert worst <= ff.rate_error_bound_rad_s(CASE1)
    assert result.omega_max_rad_s > 0.7 * b["omega_bound_rad_s"]  # a real test: the loop works hard


def test_that_a_tumbling_start_is_brought_within_the_rate_bound():
    """From ‖ω(0)‖ = 4 rad/s: V = ½ωᵀJω falls while ‖ω‖ > α/k_ω, and once under the proven
    bound ‖ω‖ stays there."""
    case = _on_circle(circle_case(10.0, 5.0, 3.0))
    x0 = list(case.initial_state)
    x0[10:13] = [3.0, -2.0, 1.732]
    result = run_case(dataclasses.replace(case, initial_state=tuple(x0)), controller=ControllerConfig("reactive-ff"),
                      physics_rate_hz=500.0)
    w = result.state[:, 10:13]
    v = 0.5 * np.sum(J * w * w, axis=1)
    n = np.linalg.norm(w, axis=1)
    outside = n[:-1] > 5.0 / 3.0
    assert outside[:3].all() and np.all(np.diff(v)[outside] < 0)
    bound = controller_bounds("reactive-ff")["omega_bound_rad_s"]
    first_in = int(np.argmax(n <= bound))
    assert first_in > 0 and np.all(n[first_in:] <= bound)
    assert result.tau_max_nm <= 5.0 * (1 + 1e-12)  # α, to rounding


def test_that_from_the_papers_rest_starts_it_converges():
    """Case 1's set-point 12 m away and case 2's circle with the heading spun at 2 rad/s
    (no noise): the capped correction keeps the tilts holdable (without it both fly away)."""
    one = run_case("case1", controller=ControllerConfig("reactive-ff"), duration_s=25.0, physics_rate_hz=200.0)
    assert one.error_m.max() <= 12.3 and one.error_m[-1] < 1e-3
    two = run_case(circle_case(10.0, 1.5, 30.0, yaw_rate_rad_s=2.0), controller=ControllerConfig("reactive-ff"),
                   physics_rate_hz=200.0)
    assert two.error_m[-1] < 1e-3
    uncapped = ControllerConfig("reactive-ff", feedforward=FeedForward(accel_max_m_s2=math.inf))
    assert run_case("case1", controller=uncapped, duration_s=25.0, physics_rate_hz=200.0).error_m[-1] > 100.0


def test_that_on_the_5_m_s_circle_it_is_within_1_5x_of_se3():
    case = _on_circle(circle_case(10.0, 5.0, 22.0))
    ff = run_case(case, controller=ControllerConfig("reactive-ff"), physics_rate_hz=200.0)
    se3 = run_case(case, controller=ControllerConfig("se3"), physics_rate_hz=200.0)
    rms_ff, rms_se3 = _rms_after(ff, 20.0), _rms_after(se3, 20.0)
    assert rms_ff < 1e-6
    assert rms_ff <= 1.5 * max(rms_se3, 1e-9)
    assert ff.tau_max_nm <= CASE1.alpha * (1 + 1e-12)


def test_that_a_broken_sign_is_worse_than_the_plain_law():
    """On the 5 m/s circle, with the paper's gains: the feed-forward beats the plain law and
    a reversed one is worse than it; with the tracking gains, a reversed feed-forward is worse
    than the same law with none."""
    case = _on_circle(circle_case(10.0, 5.0, 22.0))

    def rms(controller=None):
        return _rms_after(run_case(case, controller=controller, physics_rate_hz=200.0), 20.0)

    paper = PAPER_GAINS_FEEDFORWARD
    rms_plain = rms()
    rms_ff = rms(ControllerConfig("reactive-ff", feedforward=paper))
    rms_broken = rms(ControllerConfig("reactive-ff", feedforward=dataclasses.replace(paper, sign=-1.0)))
    assert 0.6 < rms_plain < 0.75  # the 665 mm
    assert rms_ff < 0.01 * rms_plain
    assert rms_broken > 1.5 * rms_plain
    none = FeedForward(rate_max_rad_s=0.0, torque_max_nm=0.0)
    rms_none = rms(ControllerConfig("reactive-ff", feedforward=none))
    rms_tracking_broken = rms(ControllerConfig("reactive-ff", feedforward=FeedForward(sign=-1.0)))
    assert rms_tracking_broken > 1.5 * rms_none > 1.5 * rms(ControllerConfig("reactive-ff"))


@pytest.mark.parametrize("field", ["k_p", "k_d", "k_a"])
def test_that_tracking_gains_must_be_positive(field):
    with pytest.raises(FeedForwardError, match=field):
        FeedForward(**{field: 0.0})


def test_that_the_flat_scalar_path_equals_the_generic_and_the_array_paths():
    """One vehicle runs flat code (``_reference_rates_scalar``, inline caps); a batch runs the
    array-generic one. They must agree: exactly on the reference rates, and per vehicle."""
    from mavreact.control.feedforward import _reference_rates_scalar
    from sitl.mathops import ARRAY
    rng = np.random.default_rng(5)
    for _ in range(1000):
        q = rng.normal(size=4)
        q = tuple(q / np.linalg.norm(q))
        ref = Reference(tuple(rng.normal(0, 10, 3)), tuple(rng.normal(0, 5, 3)), tuple(rng.normal(0, 5, 3)), None, 0.0,
                        tuple(rng.normal(0, 20, 3)), tuple(rng.normal(0, 50, 3)))
        ff = FeedForward(rate_max_rad_s=float(rng.choice([0.0, 0.5, 100.0])),
                         torque_max_nm=float(rng.choice([0.0, 0.5, 100.0])), sign=float(rng.choice([1.0, -1.0])))
        w, t = reference_rates(q, ref, M, ff)
        assert _reference_rates_scalar(q, ref, M, ff, G) == tuple(w) + tuple(t)
    n = 40
    qs = rng.normal(size=(4, n))
    qs /= np.linalg.norm(qs, axis=0)
    pos, vel, om = rng.normal(0, 5, (3, n)), rng.normal(0, 2, (3, n)), rng.normal(0, 2, (3, n))
    moving = dict(vel_ned_m_s=(0.5, 0.1, 0.0), acc_ned_m_s2=(1.0, -2.0, 0.3), jerk_ned_m_s3=(0.3, 0.2, 0.1),
                  snap_ned_m_s4=(0.1, 0.5, -0.2))
    for ref in (Reference((1.0, 2.0, -10.0)), Reference((1.0, 2.0, -10.0), **moving),
                Reference((1.0, 2.0, -10.0), heading_ned=(1.0, 0.0), yaw_rate_rad_s=2.0, **moving)):
        batch = reactive_ff_control(tuple(pos), tuple(vel), tuple(qs), tuple(om), ref, CASE1, M, G, ARRAY)
        for i in range(n):
            one = reactive_ff_control(tuple(pos[:, i]), tuple(vel[:, i]), tuple(qs[:, i]), tuple(om[:, i]), ref,
                                      CASE1, M, G)
            assert np.allclose([float(b[i]) for b in batch], one, rtol=1e-13, atol=1e-13)
