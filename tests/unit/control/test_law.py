"""The reactive law (mavreact.control.law) against hand computations from the paper."""
from __future__ import annotations

import inspect
import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from mavreact.control import law
from mavreact.control.gains import Gains
from sitl import quaternion as Q
from sitl.mathops import ARRAY

M, G = 4.34, 9.81
CASE1 = law.Reference(pos_ned_m=(5.0, 5.0, -10.0))
AT_REST = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
comp = st.floats(-100.0, 100.0)
vec = st.tuples(comp, comp, comp)
quat = st.tuples(*[st.floats(-1.0, 1.0)] * 4).filter(lambda q: sum(c * c for c in q) > 1e-2).map(Q.normalize)


def hand_case1_torque():
    """Sec. V-A by hand: f_u = m g e3 − (1 + k_p k_d) p̃ (v = 0), eq. (19), τ = e3 × f̃ (q = 1)."""
    kp, kd, alpha, delta, kf = 2.0, 1.0, 5.0, 0.1, 0.5
    fu = np.array([-(1 + kp * kd) * 5.0, -(1 + kp * kd) * 5.0, M * G + (1 + kp * kd) * 10.0])
    n = np.linalg.norm(fu)
    ft = alpha * (1 - math.exp(-kf * n)) * fu / math.sqrt(n * n + delta * delta)
    return np.cross([0.0, 0.0, 1.0], ft), n


def test_that_the_case_one_initial_torque_is_the_hand_computation():
    tau_hand, thrust_hand = hand_case1_torque()
    out = law.control_from_state(AT_REST, CASE1, Gains(), M)
    assert np.allclose(out[1:4], tau_hand, rtol=1e-12, atol=1e-15)
    assert out.thrust_n == pytest.approx(thrust_hand, rel=1e-12)
    # the paper's figure 4: about [1, -1, 0]; the printed -e3 x sign would give [-1, 1, 0]
    assert np.allclose(out[1:4], (0.99, -0.99, 0.0), atol=0.01)


@given(vec, st.sampled_from(["exp", "hard"]))
def test_that_the_injected_force_is_bounded_by_alpha(f, sat):
    g = Gains(saturation=sat)
    assert np.linalg.norm(law.saturate(f, g)) <= g.alpha * (1 + 1e-12)


@given(vec)
def test_that_saturation_keeps_the_direction_and_follows_eq_19(f):
    g = Gains()
    n = np.linalg.norm(f)
    expected = g.alpha * (1 - math.exp(-g.k_f * n)) * np.array(f) / math.sqrt(n * n + g.delta ** 2)
    assert np.allclose(law.saturate(f, g), expected, rtol=1e-12, atol=1e-15)


def test_that_hard_saturation_is_linear_below_alpha_and_capped_above():
    g = Gains(saturation="hard")
    small = (1.0, 2.0, 2.0)  # k_f |f| = 1.5 < alpha
    assert np.allclose(law.saturate(small, g), np.array(small) * g.k_f)
    big = (0.0, 0.0, 100.0)
    assert np.linalg.norm(law.saturate(big, g)) == pytest.approx(g.alpha * 100 / math.sqrt(100 ** 2 + 0.01))


@given(vec, vec, vec, vec, vec)
def test_that_the_tracking_form_34_reduces_to_16_for_a_constant_set_point(p, v, pd, vd, ad):
    g = Gains()
    c1, c2 = 1 + g.k_p * g.k_d, M * g.k_p + g.k_d
    f16 = np.array([0, 0, M * G]) - c1 * (np.array(pd) - p) + c2 * np.array(v)
    assert np.allclose(law.force_vector(p, v, law.Reference(pd), g, M), f16, rtol=1e-12, atol=1e-9)
    f34 = np.array([0, 0, M * G]) - M * np.array(ad) - c1 * (np.array(pd) - p) - c2 * (np.array(vd) - v)
    assert np.allclose(law.force_vector(p, v, law.Reference(pd, vd, ad), g, M), f34, rtol=1e-12, atol=1e-9)


@given(vec, quat)
def test_that_the_thrust_laws_are_the_norm_and_the_clipped_projection(f, q):
    assert law.thrust(f, q, Gains()) == pytest.approx(np.linalg.norm(f), rel=1e-12, abs=1e-12)
    body_z_ned = Q.rotate(q, (0.0, 0.0, 1.0))
    proj = max(0.0, float(np.dot(body_z_ned, f)))
    assert law.thrust(f, q, Gains(thrust_law="proj")) == pytest.approx(proj, rel=1e-9, abs=1e-9)


@given(quat, vec)
def test_that_the_torque_turns_body_z_towards_the_injected_force(q, f):
    """τ = e3 × f̃_b: a small rotation along J⁻¹τ raises the alignment e3 · f̃_b."""
    assume(np.linalg.norm(f) > 1.0)
    g = Gains()
    ft = law.saturate(f, g)
    fb = law.to_body(q, ft)
    tau = np.array(law.torque(fb, (0.0, 0.0, 0.0), g))
    assume(np.linalg.norm(tau) > 1e-3)
    assert np.allclose(fb, Q.rotate_inverse(q, ft), atol=1e-12)
    J = np.diag([0.082, 0.0845, 0.1377])
    w = np.linalg.solve(J, tau)
    h = 1e-6 / np.linalg.norm(w)
    q2 = Q.product(q, Q.from_axis_angle(w, np.linalg.norm(w) * h))
    before = Q.rotate_inverse(q, ft)[2]
    after = Q.rotate_inverse(q2, ft)[2]
    assert after > before


def test_that_the_torque_damps_body_rates_with_k_omega():
    g = Gains()
    out = law.torque((0.0, 0.0, 0.0), (0.1, -0.2, 0.3), g)
    assert np.allclose(out, (-0.3, 0.6, -0.9))


@given(st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi), st.floats(-3.0, 3.0))
def test_that_the_yaw_law_is_k_e_sin_of_the_heading_error_plus_rate_damping(psi, psi_d, wz):
    g = Gains()
    q = Q.from_euler(0.0, 0.0, psi)
    ref = law.Reference(heading_ned=(math.cos(psi_d), math.sin(psi_d)), yaw_rate_rad_s=2.0)
    tz = law.yaw_torque(q, wz, ref.heading_ned, ref.yaw_rate_rad_s, g)
    assert tz == pytest.approx(g.k_e * math.sin(psi_d - psi) + g.k_omega * (2.0 - wz), abs=1e-9)
    x = (0.0, 0.0, -10.0) + q + (0.0, 0.0, 0.0, 0.0, 0.0, wz)
    assert law.control_from_state(x, ref, g, M).tau_z_nm == pytest.approx(tz)


def test_that_the_controller_api_takes_the_mass_and_never_the_inertia():
    for fn in (law.reactive_control, law.control_from_state, law.force_vector):
        params = inspect.signature(fn).parameters
        assert "mass_kg" in params
        assert not any("inertia" in p.lower() or p.lower().startswith("j") for p in params)


def test_that_the_law_runs_the_same_on_numpy_rows():
    rng = np.random.default_rng(7)
    n = 50
    pos, vel, w = (rng.normal(size=(3, n)) * s for s in (5.0, 2.0, 1.0))
    q = rng.normal(size=(4, n))
    q /= np.linalg.norm(q, axis=0)
    for thrust_law in ("norm", "proj"):
        for sat in ("exp", "hard"):
            g = Gains(thrust_law=thrust_law, saturation=sat)
            rows = law.reactive_control(tuple(pos), tuple(vel), tuple(q), tuple(w), CASE1, g, M, xp=ARRAY)
            for i in range(n):
                one = law.reactive_control(pos[:, i], vel[:, i], q[:, i], w[:, i], CASE1, g, M)
                assert np.allclose([r[i] for r in rows], one, rtol=1e-12, atol=1e-12)
