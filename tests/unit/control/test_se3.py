"""Lee, Leok and McClamroch's SE(3) controller: checked against an independent numpy/scipy
implementation of the paper's equations (rotation matrices, numerical R_d derivatives), and
in closed loop on case 1 and on circles."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mavreact.control.controllers import ControllerConfig
from mavreact.control.law import Reference
from mavreact.control.se3 import LEE2010, SE3Gains, se3_control
from mavreact.reproduce.cases import circle_case
from mavreact.reproduce.run import run_case

M, G = 4.34, 9.81
J = np.diag([0.082, 0.0845, 0.1377])
E3 = np.array([0.0, 0.0, 1.0])


def quat_to_R(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def hat(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def vee(m):
    return np.array([m[2, 1], m[0, 2], m[1, 0]])


def circle_ref(r, w):
    def ref(t):
        s, c = math.sin(w * t), math.cos(w * t)
        return (np.array([r * s, r * c, -10.0]), np.array([r * w * c, -r * w * s, 0.0]),
                np.array([-r * w * w * s, -r * w * w * c, 0.0]))
    return ref


def lee_Rd(x, v, ref, t, b1d):
    """Lee's desired attitude, from the feedback force, with the state propagated along the
    model (the independent path: derivatives of R_d by finite differences in time)."""
    xd, vd, ad = ref(t)
    kx, kv = 16.0 * M, 5.6 * M
    a = -kx * (x - xd) - kv * (v - vd) - M * G * E3 + M * ad
    b3 = -a / np.linalg.norm(a)
    b2 = np.cross(b3, b1d)
    b2 /= np.linalg.norm(b2)
    return np.column_stack([np.cross(b2, b3), b2, b3]), a


def expm_so3(w, t):
    """exp(ŵ t) by Rodrigues."""
    th = np.linalg.norm(w) * t
    if abs(th) < 1e-15:
        return np.eye(3)
    k = hat(w / np.linalg.norm(w))
    return np.eye(3) + math.sin(th) * k + (1 - math.cos(th)) * k @ k


def lee_reference_control(x, v, R, W, ref, t, b1d, h=1e-4, substeps=20):
    """M and f of Lee's eqs. (15)-(16), with Ω_d and Ω̇_d from central differences of R_d
    along the closed loop's own motion: R(τ) = R exp(Ω̂ τ), and x, v integrated with the
    model v̇ = g e3 − f R e3 / m, f = −A · R e3 re-evaluated along the way (fine RK4)."""
    Rd, a = lee_Rd(x, v, ref, t, b1d)
    f = -a @ (R @ E3)

    def accel(tau, xt, vt):
        Rt = R @ expm_so3(W, tau)
        _, at = lee_Rd(xt, vt, ref, t + tau, b1d)
        return G * E3 - (-at @ (Rt @ E3)) / M * (Rt @ E3)

    def state_at(dt, n=substeps):
        xt, vt, tau, step = x.copy(), v.copy(), 0.0, dt / n
        for _ in range(n):
            k1x, k1v = vt, accel(tau, xt, vt)
            k2x, k2v = vt + 0.5 * step * k1v, accel(tau + 0.5 * step, xt + 0.5 * step * k1x, vt + 0.5 * step * k1v)
            k3x, k3v = vt + 0.5 * step * k2v, accel(tau + 0.5 * step, xt + 0.5 * step * k2x, vt + 0.5 * step * k2v)
            k4x, k4v = vt + step * k3v, accel(tau + step, xt + step * k3x, vt + step * k3v)
            xt = xt + step / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
            vt = vt + step / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
            tau += step
        return xt, vt, None
    Rds = []
    for k in (-2, -1, 0, 1, 2):
        xt, vt, Rt = state_at(k * h)
        Rds.append(lee_Rd(xt, vt, ref, t + k * h, b1d)[0])
    dRd = (Rds[3] - Rds[1]) / (2 * h)
    ddRd = (Rds[3] - 2 * Rds[2] + Rds[1]) / (h * h)
    Wd = vee(Rd.T @ dRd)
    dWd = vee(Rd.T @ ddRd - hat(Wd) @ hat(Wd))
    eR = 0.5 * vee(Rd.T @ R - R.T @ Rd)
    eW = W - R.T @ Rd @ Wd
    Mt = -8.81 * eR - 2.54 * eW + np.cross(W, J @ W) - J @ (hat(W) @ R.T @ Rd @ Wd - R.T @ Rd @ dWd)
    return f, Mt, Wd


def test_that_the_desired_rates_match_numerical_derivatives_of_R_d():
    """At hover-like states off the circle, our analytic Ω_d/Ω̇_d feed the same M as Lee's
    equations with R_d differentiated numerically (to the finite-difference error)."""
    rng = np.random.default_rng(3)
    ref_np = circle_ref(10.0, 0.5)
    b1d = np.array([1.0, 0.0, 0.0])
    for _ in range(5):
        x = ref_np(1.0)[0] + rng.normal(0, 0.3, 3)
        v = ref_np(1.0)[1] + rng.normal(0, 0.3, 3)
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        ang = 0.2
        q = (math.cos(ang / 2), *(math.sin(ang / 2) * axis))
        W = rng.normal(0, 0.3, 3)
        R = quat_to_R(q)
        xd, vd, ad = ref_np(1.0)
        s, c = math.sin(0.5), math.cos(0.5)
        jd = (-10 * 0.125 * c, 10 * 0.125 * s, 0.0)
        sd = (10 * 0.0625 * s, 10 * 0.0625 * c, 0.0)
        ref = Reference(tuple(xd), tuple(vd), tuple(ad), (1.0, 0.0), 0.0, jd, sd)
        out = se3_control(tuple(x), tuple(v), q, tuple(W), ref, LEE2010, M, G)
        f, Mt, _ = lee_reference_control(x, v, R, W, ref_np, 1.0, b1d)
        assert out.thrust_n == pytest.approx(f, rel=1e-9)
        assert np.allclose(out[1:4], Mt, atol=1e-4), (out[1:4], Mt)


def _closed_loop_rhs(ref_of_t):
    """Rigid-body dynamics written here with rotation matrices (R as nine states), closed by
    the pure controller ``se3_control``."""
    def rhs(t, s):
        x, v, R, W = s[0:3], s[3:6], s[6:15].reshape(3, 3), s[15:18]
        u, _ = np.linalg.qr(R)  # the nearest rotation, for the quaternion the controller takes
        Rn = u * np.sign(np.diag(u))
        w = math.sqrt(max(1.0 + np.trace(Rn), 1e-12)) / 2
        q = (w, (Rn[2, 1] - Rn[1, 2]) / (4 * w), (Rn[0, 2] - Rn[2, 0]) / (4 * w), (Rn[1, 0] - Rn[0, 1]) / (4 * w))
        out = se3_control(tuple(x), tuple(v), q, tuple(W), ref_of_t(t), LEE2010, M, G)
        dv = G * E3 - out.thrust_n / M * (R @ E3)
        dR = R @ hat(W)
        dW = np.linalg.solve(J, np.array(out[1:4]) - np.cross(W, J @ W))
        return np.concatenate([v, dv, dR.ravel(), dW])
    return rhs


def test_that_an_independent_scipy_integration_agrees_on_a_5_m_s_circle():
    """solve_ivp (rotation-matrix dynamics written in this test) and our RK4 quaternion closed
    loop fly the controller on the same 5 m/s circle to within 1 mm."""
    t_end = 3.0
    case = circle_case(10.0, 5.0, t_end)
    p0 = case.reference(0.0)
    x0 = (*p0.pos_ned_m, 1.0, 0.0, 0.0, 0.0, *p0.vel_ned_m_s, 0.0, 0.0, 0.0)
    ours = run_case(dataclasses.replace(case, initial_state=x0), controller=ControllerConfig("se3"))
    s0 = np.concatenate([x0[0:3], x0[7:10], np.eye(3).ravel(), np.zeros(3)])
    sol = solve_ivp(_closed_loop_rhs(case.reference), (0.0, t_end), s0, rtol=1e-9, atol=1e-11,
                    t_eval=ours.t_s[::20], method="DOP853")
    assert sol.success
    gap = np.linalg.norm(sol.y[0:3].T - ours.state[::20, 0:3], axis=1)
    assert gap.max() < 1e-3, gap.max()
    assert ours.error_m[-1] < 0.05  # and it is tracking


def test_that_se3_converges_on_case1():
    result = run_case("case1", controller=ControllerConfig("se3"), duration_s=15.0, physics_rate_hz=500.0)
    assert result.error_m[-1] < 1e-4
    assert np.all(np.isfinite(result.state))


@pytest.mark.parametrize("speed", [1.5, 3.0, 5.0])
def test_that_se3_converges_on_circles(speed):
    """From the rest start of the paper's case 2 (14 m off the circle), it converges."""
    result = run_case(circle_case(10.0, speed, 15.0), controller=ControllerConfig("se3"), physics_rate_hz=200.0)
    assert result.error_m[-1] < 1e-3


def test_that_the_rate_feedforward_helps_on_the_5_m_s_circle():
    """Started on the circle, SE(3) with Ω_d, Ω̇_d tracks far under the issue's no-feed-forward
    figure (145 mm), which our run without them reproduces."""
    case = circle_case(10.0, 5.0, 22.0)
    p0 = case.reference(0.0)
    case = dataclasses.replace(case, initial_state=(*p0.pos_ned_m, 1.0, 0.0, 0.0, 0.0, *p0.vel_ned_m_s, 0.0, 0.0, 0.0))
    with_ff = run_case(case, controller=ControllerConfig("se3"), physics_rate_hz=200.0)
    without = run_case(case, controller=ControllerConfig("se3", se3=SE3Gains(feedforward=False)), physics_rate_hz=200.0)
    sel = with_ff.t_s >= 20.0
    rms_ff = float(np.sqrt(np.mean(with_ff.error_m[sel] ** 2)))
    rms_no = float(np.sqrt(np.mean(without.error_m[sel] ** 2)))
    assert rms_ff < 1e-3
    assert 0.06 < rms_no < 0.2


def test_that_the_flat_scalar_path_is_bit_identical_to_the_generic_one():
    """``se3_control`` on floats runs ``_se3_scalar``; it must equal the helper-built path."""
    from mavreact.control.se3 import se3_control_generic
    rng = np.random.default_rng(3)
    for i in range(1500):
        q = rng.normal(size=4)
        q = tuple(q / np.linalg.norm(q))
        head = None if i % 3 == 0 else tuple(rng.normal(size=2))
        ref = Reference(tuple(rng.normal(0, 10, 3)), tuple(rng.normal(0, 5, 3)), tuple(rng.normal(0, 5, 3)), head,
                        float(rng.normal()), tuple(rng.normal(0, 20, 3)), tuple(rng.normal(0, 50, 3)))
        for gains in (LEE2010, SE3Gains(feedforward=False)):
            args = (tuple(rng.normal(0, 10, 3)), tuple(rng.normal(0, 5, 3)), q, tuple(rng.normal(0, 2, 3)), ref, gains,
                    M, G)
            assert se3_control(*args) == se3_control_generic(*args)
