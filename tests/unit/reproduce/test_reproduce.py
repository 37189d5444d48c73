"""The paper reproduced: case 1 against the paper's claims and an independent integration,
case 2 (circle, yaw, noise), the run options, and the ``mavreact reproduce`` command."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mavreact.cli import main
from mavreact.reproduce import figures as figures_module
from mavreact.reproduce.cases import CASE2_CIRCLE, get_case, heading
from mavreact.reproduce.output import CSV_HEADER, write_outputs
from mavreact.reproduce.run import run_case
from sitl.airframe import load_airframe

M, G = 4.34, 9.81
KP, KD, KW, ALPHA, DELTA, KF = 2.0, 1.0, 3.0, 5.0, 0.1, 0.5
J_PAPER = np.diag([0.082, 0.0845, 0.1377])
PD = np.array([5.0, 5.0, -10.0])
E3 = np.array([0.0, 0.0, 1.0])


# --- an independent statement of the case 1 closed loop --------------------------------------
def rotation(q):
    w, x, y, z = q
    return np.array([
        [w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z],
    ])


def closed_loop(_t, s):
    """Eqs. (5)-(8) with (16), (19), (21) (τ = +e3 × f̃_b − k_ω ω) and (32), written afresh."""
    p, q, v, w = s[0:3], s[3:7], s[7:10], s[10:13]
    R = rotation(q)
    f_u = M * G * E3 - (1 + KP * KD) * (PD - p) + (M * KP + KD) * v
    n = np.linalg.norm(f_u)
    f_sat = ALPHA * (1 - np.exp(-KF * n)) * f_u / np.sqrt(n * n + DELTA * DELTA)
    tau = np.cross(E3, R.T @ f_sat) - KW * w
    thrust = n
    qw, qv = q[0], q[1:]
    q_dot = np.concatenate([[-0.5 * qv @ w], 0.5 * (qw * w + np.cross(qv, w))])
    v_dot = G * E3 - thrust / M * (R @ E3)
    w_dot = np.linalg.solve(J_PAPER, tau - np.cross(w, J_PAPER @ w))
    return np.concatenate([v, q_dot, v_dot, w_dot])


@pytest.fixture(scope="module")
def case1():
    return run_case("case1")


def test_that_case_one_starts_with_the_hand_computed_torque(case1):
    f_u = np.array([-(1 + KP * KD) * 5.0, -(1 + KP * KD) * 5.0, M * G + (1 + KP * KD) * 10.0])
    n = np.linalg.norm(f_u)
    tau0 = np.cross(E3, ALPHA * (1 - math.exp(-KF * n)) * f_u / math.sqrt(n * n + DELTA ** 2))
    assert np.allclose(case1.tau0_nm, tau0, rtol=1e-12)
    assert np.allclose(case1.tau0_nm, (0.99, -0.99, 0.0), atol=0.01)  # the paper: [1, -1, 0]
    assert np.allclose(case1.command[0, 1:4], tau0, rtol=1e-12)


def test_that_case_one_stays_inside_the_theorem_two_bounds(case1):
    assert case1.omega_max_rad_s < ALPHA / KW
    assert case1.tau_max_nm < 2 * ALPHA
    # the logged samples agree with the per-step maxima
    assert np.linalg.norm(case1.state[:, 10:13], axis=1).max() <= case1.omega_max_rad_s
    assert np.linalg.norm(case1.command[:, 1:4], axis=1).max() <= case1.tau_max_nm


def test_that_case_one_converges_below_a_millimetre_by_forty_seconds(case1):
    s = case1.summary()
    assert case1.t_s[-1] == pytest.approx(40.0)
    assert s["err_final"] < 1e-3
    errs = [s["err_at"][k] for k in ("5", "10", "20", "30")]
    assert errs == sorted(errs, reverse=True) and errs[0] < np.linalg.norm(PD)


def test_that_case_one_agrees_with_an_independent_high_accuracy_integration(case1):
    s0 = np.array([0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0], dtype=float)
    sol = solve_ivp(closed_loop, (0.0, 40.0), s0, method="DOP853", rtol=1e-9, atol=1e-10,
                    t_eval=case1.t_s)
    assert sol.success
    ref = sol.y.T
    assert np.max(np.linalg.norm(case1.state[:, 0:3] - ref[:, 0:3], axis=1)) < 1e-3
    assert np.max(np.abs(case1.state[:, 3:7] - ref[:, 3:7])) < 1e-4
    assert np.max(np.abs(case1.state[:, 10:13] - ref[:, 10:13])) < 1e-4


@pytest.mark.parametrize("inertia", [tuple(2 * np.diag(J_PAPER)), (0.05, 0.12, 0.2)])
def test_that_the_same_controller_flies_a_plant_with_another_inertia(inertia):
    plant = load_airframe().replace(jxx_kg_m2=inertia[0], jyy_kg_m2=inertia[1], jzz_kg_m2=inertia[2])
    run = run_case("case1", airframe=plant)
    assert run.summary()["err_final"] < 1e-3
    assert run.omega_max_rad_s < ALPHA / KW


def test_that_case_one_converges_with_motors_a_mixer_and_a_discrete_controller():
    run = run_case("case1", actuators="motors")
    s = run.summary()
    assert s["actuators"] == "motors" and s["control_rate_hz"] == 250.0
    assert s["err_final"] < 1e-3
    assert run.tau0_nm == pytest.approx(run_case("case1", duration_s=0.01).tau0_nm)
    # rotor speeds start at zero: the first metres take longer than with ideal actuators
    assert s["err_at"]["5"] > 0.0


def test_that_the_law_runs_in_every_rk4_stage_with_ideal_actuators():
    calls = []
    run_case("case1", duration_s=0.1, observe=lambda x: calls.append(x) or x)
    assert len(calls) == 100 * 4 + 11  # 4 stages per 1 ms step, plus one per 100 Hz log sample


@pytest.mark.parametrize("rate,calls_per_s", [(250.0, 250), (100.0, 100)])
def test_that_with_motors_the_law_runs_at_the_control_rate(rate, calls_per_s):
    calls = []
    run_case("case1", actuators="motors", duration_s=1.0, control_rate_hz=rate,
             observe=lambda x: calls.append(x) or x)
    assert len(calls) == calls_per_s + 1
    assert all(len(x) == 13 for x in calls)


def test_that_an_observer_that_quantises_like_mavlink_still_converges():
    def mavlink_like(x):  # positions to mm, velocities to cm/s (LOCAL_POSITION_NED keeps floats; be harsh)
        return tuple(round(v, 3) for v in x[0:3]) + tuple(x[3:7]) + tuple(round(v, 2) for v in x[7:10]) + tuple(x[10:13])
    run = run_case("case1", actuators="motors", duration_s=20.0, observe=mavlink_like)
    assert run.summary()["err_final"] < 0.05


def test_that_a_control_rate_that_does_not_divide_the_physics_rate_is_refused():
    with pytest.raises(ValueError, match="control rate"):
        run_case("case1", actuators="motors", duration_s=0.1, control_rate_hz=300.0)


# --- case 2 ---------------------------------------------------------------------------------
def test_that_the_circle_and_heading_are_the_papers():
    c = CASE2_CIRCLE
    for t in (0.0, 3.0, 17.5):
        assert np.allclose(c.position(t), (10 * math.sin(0.15 * t), 10 * math.cos(0.15 * t), -10.0))
        h = 1e-5
        fd_v = (np.array(c.position(t + h)) - c.position(t - h)) / (2 * h)
        fd_a = (np.array(c.velocity(t + h)) - c.velocity(t - h)) / (2 * h)
        assert np.allclose(c.velocity(t), fd_v, atol=1e-7)
        assert np.allclose(c.acceleration(t), fd_a, atol=1e-7)
        b = np.array(heading(t, 2.0) + (0.0,))
        b_dot = (np.array(heading(t + h, 2.0) + (0.0,)) - np.array(heading(t - h, 2.0) + (0.0,))) / (2 * h)
        assert np.allclose(b_dot, 2.0 * np.cross(E3, b), atol=1e-7)
    case = get_case("case2")
    assert case.duration_s == 60.0 and case.noise_psd == 5e-6
    ref = case.reference(1.0)
    assert ref.yaw_rate_rad_s == 2.0 and ref.heading_ned == heading(1.0, 2.0)


@pytest.fixture(scope="module")
def case2_clean():
    return run_case("case2", duration_s=40.0, noise_psd=0.0)


def test_that_case_two_without_noise_tracks_the_circle_and_the_heading(case2_clean):
    r = case2_clean
    assert r.steady_error_m() < 0.05
    yaw = np.array([math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)) for w, x, y, z in r.state[-500:, 3:7]])
    yaw_d = 2.0 * r.t_s[-500:]
    err = np.angle(np.exp(1j * (yaw_d - yaw)))
    assert np.max(np.abs(err)) < 0.05
    assert np.mean(r.state[-500:, 12]) == pytest.approx(2.0, abs=0.01)


def test_that_case_two_noise_disturbs_the_law_and_is_reported(case2_clean):
    noisy = run_case("case2", duration_s=40.0)
    s = noisy.summary()
    assert s["noise_psd"] == 5e-6 and s["noise_sample_time_s"] == 1e-3
    assert noisy.tau0_nm != case2_clean.tau0_nm  # the law saw the noise from the first sample
    assert case2_clean.steady_error_m() < s["steady_error_mean_last20s_m"] < 0.3
    assert s["paper_steady_error_m"] == 0.2


def test_that_the_noise_is_reproducible_by_seed():
    a, b, c = (run_case("case2", duration_s=1.0, seed=s) for s in (7, 7, 8))
    assert np.array_equal(a.state, b.state)
    assert not np.array_equal(a.state, c.state)


# --- output and command -------------------------------------------------------------------
def test_that_the_command_writes_csv_json_and_figures(tmp_path, capsys):
    assert main(["reproduce", "case2", "--out", str(tmp_path), "--duration", "3"]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["case2.csv", "case2.json", "case2_path3d.png", "case2_rotation.png", "case2_torque.png",
                     "case2_translation.png"]
    lines = (tmp_path / "case2.csv").read_text().splitlines()
    assert lines[0] == CSV_HEADER
    rows = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    assert rows.shape == (301, 21)
    assert np.allclose(np.diff(rows[:, 0]), 0.01)
    assert np.allclose(rows[:, 18:21], [CASE2_CIRCLE.position(t) for t in rows[:, 0]], atol=1e-8)
    data = json.loads((tmp_path / "case2.json").read_text())
    assert len(data["tau0"]) == 3 and set(data["err_at"]) == {"5", "10", "20", "30"}
    assert data["err_at"]["5"] is None  # past the end of a 3 s run
    for key in ("omega_max", "tau_max", "err_final", "steady_error_mean_last20s_m"):
        assert isinstance(data[key], float)
    for png in tmp_path.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    assert "steady error" in capsys.readouterr().out


def test_that_a_failed_write_leaves_the_output_directory_as_it_was(tmp_path, monkeypatch):
    run = run_case("case1", duration_s=0.5)
    (tmp_path / "case1.csv").write_text("old\n")

    def broken(*_a, **_k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(figures_module, "write_figures", broken)
    with pytest.raises(OSError, match="No space left"):
        write_outputs(run, tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["case1.csv"]
    assert (tmp_path / "case1.csv").read_text() == "old\n"


@pytest.mark.parametrize("argv,pattern", [
    (["reproduce", "case3"], "unknown case 'case3'"),
    (["reproduce", "case1", "--actuators", "servo"], "invalid choice: 'servo'"),
    (["reproduce", "case1", "--thrust-law", "cube"], "invalid choice: 'cube'"),
    (["reproduce", "case1", "--duration", "-5"], "argument --duration: '-5' is out of range"),
    (["reproduce", "case1", "--duration", "soon"], "argument --duration: 'soon' is not a number"),
    (["reproduce", "case2", "--noise-psd", "-1"], "argument --noise-psd: '-1' is out of range"),
    (["reproduce", "case1", "--actuators", "motors", "--control-rate", "300"], "control rate"),
])
def test_that_bad_input_is_one_line_and_a_non_zero_exit(argv, pattern, tmp_path, capsys):
    try:
        code = main(argv + ["--out", str(tmp_path / "out")])
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and pattern in err, err
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_that_an_unwritable_output_directory_is_one_line_and_writes_nothing(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["reproduce", "case1", "--out", str(blocker / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--out" in err and "cannot create the directory" in err
    assert main(["reproduce", "case1", "--out", str(blocker)]) == 2
    assert "not a directory" in capsys.readouterr().err
    assert blocker.read_text() == "x"
