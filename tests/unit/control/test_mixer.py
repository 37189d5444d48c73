"""The mixer: the exact inverse of eq. (13) inside the limits; at the limits the torque is
kept and the collective thrust gives way; outputs always in [0, 1]."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mavreact.control.mixer import PAPER_QUAD_GEOMETRY as GEO
from mavreact.control.mixer import mix
from sitl.airframe import load_airframe
from sitl.mathops import ARRAY

CT, CQ, ARM, SMIN, SMAX = GEO
T_MAX = 4 * CT * SMAX ** 2
speeds = st.tuples(*[st.floats(SMIN, SMAX)] * 4)


def wrench(sq):
    """Eq. (13) written out: (T, τx, τy, τz) of squared rotor speeds (1 front, 2 left, 3 back, 4 right)."""
    s1, s2, s3, s4 = sq
    return np.array([CT * (s1 + s2 + s3 + s4), ARM * CT * (s2 - s4), ARM * CT * (s1 - s3), CQ * (s1 - s2 + s3 - s4)])


def mixed_wrench(T, tx, ty, tz):
    u = np.array(mix(T, tx, ty, tz, GEO))
    return wrench((u * SMAX) ** 2), u


def test_that_the_geometry_is_the_airframes():
    a = load_airframe()
    assert GEO == (a.thrust_coefficient_n_per_rad_s2, a.torque_coefficient_nm_per_rad_s2, a.arm_length_m,
                   a.rotor_speed_min_rad_s, a.rotor_speed_max_rad_s)


@given(speeds)
def test_that_inside_the_limits_the_mixer_is_the_exact_inverse_of_eq_13(s):
    sq = np.array(s) ** 2
    u = np.array(mix(*wrench(sq), GEO))
    assert np.allclose((u * SMAX) ** 2, sq, rtol=1e-9, atol=1e-4)


@given(st.floats(-200.0, 400.0), *[st.floats(-50.0, 50.0)] * 3)
def test_that_outputs_are_always_in_zero_one(T, tx, ty, tz):
    u = mix(T, tx, ty, tz, GEO)
    assert all(0.0 <= v <= 1.0 for v in u)


@given(speeds, st.floats(-20.0, 2.0 * T_MAX))
def test_that_a_feasible_roll_pitch_torque_is_kept_and_the_thrust_gives_way(s, T):
    sq = np.array(s) ** 2
    tau = wrench(sq)[1:]
    tau[2] = 0.0
    # the roll/pitch rotor pattern: ±by on motors 1,3 and ±bx on 2,4
    bx, by = tau[0] / (2 * ARM * CT), tau[1] / (2 * ARM * CT)
    half = max(abs(bx), abs(by))
    t_lo = 4 * CT * (SMIN ** 2 + half)
    t_hi = 4 * CT * (SMAX ** 2 - half)
    got, u = mixed_wrench(T, *tau)
    assert np.allclose(got[1:], tau, rtol=1e-9, atol=1e-9)
    assert got[0] == pytest.approx(min(max(T, t_lo), t_hi), rel=1e-9, abs=1e-6)


def brute_force_collective_and_yaw(T, tx, ty, tz, n=4001):
    """Independently: over a grid of yaw shares c in [0, cz], the collective interval that
    keeps every motor in range; pick the collective nearest the demand, then the most yaw."""
    a, bx, by, cz = T / (4 * CT), tx / (2 * ARM * CT), ty / (2 * ARM * CT), tz / (4 * CQ)
    c = np.linspace(0.0, cz, n)
    t = np.stack([by + c, bx - c, -by + c, -bx - c])
    lo_a = SMIN ** 2 - t.min(axis=0)
    hi_a = SMAX ** 2 - t.max(axis=0)
    ok = lo_a <= hi_a
    a_best = np.clip(a, lo_a[ok], hi_a[ok])
    a_star = a_best[np.argmin(np.abs(a_best - a))]
    feasible = ok & (lo_a <= a_star + 1e-6) & (a_star - 1e-6 <= hi_a)
    c_star = c[feasible][np.argmax(np.abs(c[feasible]))]
    return 4 * CT * a_star, 4 * CQ * c_star


@settings(max_examples=60, deadline=None)
@given(speeds, st.floats(-1.0, 1.0))
def test_that_thrust_yields_the_least_and_yaw_the_most_as_an_independent_search_finds(s, tz):
    sq = np.array(s) ** 2
    T, tx, ty, _ = wrench(sq)
    got, u = mixed_wrench(T, tx, ty, tz)
    assert np.allclose(got[1:3], (tx, ty), rtol=1e-9, atol=1e-9)
    n = 4001
    T_ref, tz_ref = brute_force_collective_and_yaw(T, tx, ty, tz, n)
    step = abs(tz) / (4 * CQ) / (n - 1)  # the search's resolution in squared rotor speed
    assert got[0] == pytest.approx(T_ref, abs=2 * 4 * CT * step + 1e-9)
    assert got[3] == pytest.approx(tz_ref, abs=2 * 4 * CQ * step + 1e-9)


def test_that_a_yaw_demand_beyond_the_airframe_keeps_the_vehicle_in_the_air():
    weight = 4.34 * 9.81
    got, u = mixed_wrench(weight, 0.0, 0.0, 6.0)  # case 2 asks about 6 N m at the start
    assert got[0] == pytest.approx(weight, rel=1e-9)
    assert 0.6 < got[3] < 0.7  # the most yaw the paper quad's motors give at hover


def test_that_at_full_thrust_a_roll_torque_is_kept_and_thrust_given_up():
    got, u = mixed_wrench(1.2 * T_MAX, 1.0, 0.0, 0.0)
    assert np.allclose(got[1:], (1.0, 0.0, 0.0), atol=1e-9)
    assert got[0] < T_MAX
    assert max(u) == pytest.approx(1.0)


def test_that_at_zero_thrust_a_pitch_torque_is_kept_by_raising_the_collective():
    got, u = mixed_wrench(0.0, 0.0, 0.5, 0.0)
    assert np.allclose(got[1:], (0.0, 0.5, 0.0), atol=1e-9)
    assert min(u) == pytest.approx(0.0, abs=1e-12)
    assert got[0] == pytest.approx(2 * 0.5 / ARM)  # the least thrust that makes 0.5 N m


def test_that_an_infeasible_roll_pitch_torque_is_scaled_down_keeping_its_direction():
    tau_max = ARM * CT * SMAX ** 2  # one side at full speed, the other stopped
    got, u = mixed_wrench(0.5 * T_MAX, 3 * tau_max, 1.5 * tau_max, 0.0)
    assert got[1] / got[2] == pytest.approx(2.0)
    assert got[1] == pytest.approx(tau_max)
    assert max(u) == pytest.approx(1.0) and min(u) == pytest.approx(0.0, abs=1e-12)


def test_that_yaw_yields_before_roll_and_pitch():
    tau_x = 0.9 * ARM * CT * SMAX ** 2
    got, _ = mixed_wrench(0.5 * T_MAX, tau_x, 0.0, 0.5)
    assert got[1] == pytest.approx(tau_x, rel=1e-9)
    assert 0.0 < got[3] < 0.5


def test_that_the_mixer_runs_the_same_on_numpy_rows():
    rng = np.random.default_rng(3)
    cmd = rng.uniform([-10, -8, -8, -1], [120, 8, 8, 1], size=(200, 4)).T
    rows = np.array(mix(*cmd, GEO, xp=ARRAY))
    for i in range(cmd.shape[1]):
        assert np.allclose(rows[:, i], mix(*cmd[:, i], GEO), rtol=1e-12, atol=1e-12)


@given(speeds)
def test_that_the_scalar_shortcut_inside_the_limits_agrees_with_the_full_desaturation(s):
    # the scalar path returns early when the exact inverse is feasible; the array path always
    # runs every desaturation step, which must then be the identity (up to the last bits of a
    # rotor at exactly its limit, where the full path's clamps may move it by an ulp)
    cmd = wrench(np.array(s) ** 2)
    full = np.array(mix(*(np.array([c]) for c in cmd), GEO, xp=ARRAY))[:, 0]
    assert np.allclose((np.array(mix(*cmd, GEO)) * SMAX) ** 2, (full * SMAX) ** 2, rtol=1e-12, atol=1e-6)


def test_that_the_flat_scalar_desaturation_is_bit_identical_to_the_generic_path():
    """One vehicle's saturated commands go through ``_desaturate_scalar``; the generic path
    (the same namespace of scalar functions, taken as a batch would) must give the same bits."""
    import random
    from types import SimpleNamespace

    from mavreact.control.mixer import PAPER_QUAD_GEOMETRY, mix
    from sitl.mathops import SCALAR
    generic = SimpleNamespace(**vars(SCALAR))
    rng = random.Random(9)
    geos = (PAPER_QUAD_GEOMETRY, PAPER_QUAD_GEOMETRY._replace(rotor_speed_min_rad_s=150.0))
    saturated = 0
    for _ in range(5000):
        geo = rng.choice(geos)
        cmd = (rng.uniform(-20, 120), rng.uniform(-15, 15), rng.uniform(-15, 15), rng.uniform(-3, 3))
        a, b = mix(*cmd, geo), mix(*cmd, geo, generic)
        assert a == b
        saturated += any(v in (0.0, 1.0) or v == geo.rotor_speed_min_rad_s / geo.rotor_speed_max_rad_s for v in a)
    assert saturated > 1000
