"""Monte Carlo region of attraction: the sampler, the convergence rule, the summary, the CLI."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import stats

from mavreact.analysis.batch import stack_states
from mavreact.analysis.roa import (
    RoaConfig,
    make_setup,
    run_roa,
    sample_initial_states,
    simulate_chunk,
    summary,
    tilt_rad,
    uniform_ball,
    uniform_quaternions,
)
from mavreact.cli import main
from sitl.quaternion import rotate
from sitl.simulator import Simulator

FAST = 250.0  # Hz: physics rate for the closed-loop runs of these tests (RK4 is accurate there)


def test_that_sampled_quaternions_are_unit_and_uniform_on_so3():
    q = uniform_quaternions(200_000, np.random.default_rng(3))
    np.testing.assert_allclose(np.linalg.norm(q, axis=0), 1.0, atol=1e-12)
    # uniform on S^3: w has density (2/pi) sqrt(1 - w^2), so E|w| = 4 / (3 pi)
    assert abs(np.abs(q[0]).mean() - 4.0 / (3.0 * math.pi)) < 3e-3
    # the body z axis of a uniform rotation is uniform on S^2: cos(tilt) ~ U(-1, 1)
    cos_tilt = np.cos(tilt_rad(q))
    assert stats.kstest(cos_tilt, stats.uniform(loc=-1.0, scale=2.0).cdf).pvalue > 1e-3
    # ... and so the tilt histogram follows (cos a - cos b) / 2 per bin
    edges = np.radians(np.arange(0, 181, 15))
    counts, _ = np.histogram(tilt_rad(q), bins=edges)
    expected = (np.cos(edges[:-1]) - np.cos(edges[1:])) / 2.0 * q.shape[1]
    assert stats.chisquare(counts, expected).pvalue > 1e-3
    # inverted attitudes are included
    assert (np.degrees(tilt_rad(q)) > 170).mean() == pytest.approx((1 - math.cos(math.radians(10))) / 2, abs=2e-3)


def test_that_a_sampled_rotation_sends_a_vector_to_a_uniform_direction():
    q = uniform_quaternions(50_000, np.random.default_rng(4))
    v = np.array(rotate(tuple(q), (1.0, 0.0, 0.0)))
    np.testing.assert_allclose(v.mean(axis=1), 0.0, atol=0.02)          # isotropic
    np.testing.assert_allclose((v * v).mean(axis=1), 1.0 / 3.0, atol=0.01)


def test_that_sampled_rates_are_uniform_in_the_ball():
    w = uniform_ball(100_000, 2.0, np.random.default_rng(5))
    r = np.linalg.norm(w, axis=0)
    assert r.max() <= 2.0
    assert (r < 1.0).mean() == pytest.approx(1.0 / 8.0, abs=5e-3)   # volume fraction (1/2)^3


def test_that_tilt_is_zero_level_and_pi_inverted():
    s = math.sqrt(0.5)
    q = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [s, 0.0, s, 0.0], [s, 0.0, 0.0, s]]).T
    np.testing.assert_allclose(tilt_rad(q), [0.0, math.pi, math.pi / 2, 0.0], atol=1e-7)


def test_that_sampling_is_seeded_and_starts_at_the_origin_at_rest():
    setup = make_setup(actuators="motors")
    config = RoaConfig(samples=50, seed=9, max_rate_rad_s=1.5)
    x1, t1 = sample_initial_states(config, setup)
    x2, _ = sample_initial_states(config, setup)
    np.testing.assert_array_equal(x1, x2)
    assert x1.shape == (17, 50)
    assert np.all(x1[0:3] == 0.0) and np.all(x1[7:10] == 0.0)
    assert np.linalg.norm(x1[10:13], axis=0).max() <= 1.5
    np.testing.assert_allclose(x1[13:], setup.airframe.hover_rotor_speed_rad_s)


def _settle_time_by_hand(setup, x0, config) -> float:
    """The convergence rule applied to a single-vehicle simulation, checked every check_every steps."""
    sim = Simulator(airframe=setup.airframe, actuators="ideal", ground=False, physics_rate_hz=FAST, state=x0)
    a, pd = setup.airframe, setup.reference.pos_ned_m
    from mavreact.control.law import control_from_state
    last_bad, ok = 0.0, False
    n_checks = round(config.duration_s * FAST / config.check_every)
    for k in range(1, n_checks + 1):
        for _ in range(config.check_every):
            sim.step(control_from_state(sim.x, setup.reference, setup.gains, a.mass_kg, a.gravity_m_s2))
        x = sim.x
        ok = (math.dist(x[0:3], pd) < config.pos_tol_m and math.hypot(*x[7:10]) < config.vel_tol_m_s
              and math.hypot(*x[10:13]) < config.rate_tol_rad_s)
        if not ok:
            last_bad = k * config.check_every / FAST
    return last_bad if ok else math.nan


def test_that_level_starts_converge_and_their_settle_time_follows_the_rule():
    setup = make_setup().replace(physics_rate_hz=FAST)
    config = RoaConfig(samples=3, duration_s=20.0)
    s = math.sin(math.radians(10))
    c = math.cos(math.radians(10))
    quat = np.array([[1.0, 0.0, 0.0, 0.0], [c, s, 0.0, 0.0], [c, 0.0, -s, 0.0]]).T  # level, 20 deg tilts
    rates = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.0, 0.0, -0.5]]).T
    x0 = stack_states(np.zeros((3, 3)), quat, np.zeros((3, 3)), rates, setup)
    settle, err = simulate_chunk(setup, x0, config)
    assert np.all(np.isfinite(settle)) and np.all(err < config.pos_tol_m)
    # case 1 from rest reaches 5 cm and rest in about 15 s (error ~ exp(-t) after the climb)
    assert np.all((settle > 5.0) & (settle < 20.0))
    assert settle[0] == pytest.approx(_settle_time_by_hand(setup, x0[:, 0], config), abs=1e-9)


def test_that_an_inverted_start_diverges_under_the_norm_law_and_recovers_under_proj():
    """The answer to the paper's open question, for the worst start (upside down, at rest)."""
    x0 = stack_states(np.zeros((3, 1)), np.array([[0.0], [1.0], [0.0], [0.0]]), np.zeros((3, 1)),
                      np.zeros((3, 1)), make_setup())
    norm_settle, norm_err = simulate_chunk(make_setup("norm").replace(physics_rate_hz=FAST), x0,
                                           RoaConfig(samples=1, duration_s=8.0))
    assert math.isnan(norm_settle[0]) and norm_err[0] > 1e3  # already a kilometre off after 8 s
    config = RoaConfig(samples=1, duration_s=25.0)
    proj_settle, proj_err = simulate_chunk(make_setup("proj").replace(physics_rate_hz=FAST), x0, config)
    assert 10.0 < proj_settle[0] < 25.0 and proj_err[0] < config.pos_tol_m  # flips, falls, climbs back


def test_that_the_summary_has_the_contract_keys_and_consistent_bins():
    setup = make_setup().replace(physics_rate_hz=FAST)
    result = run_roa(setup, RoaConfig(samples=40, duration_s=0.5, seed=2), workers=1)
    report = summary(result)
    for key in ("samples", "converged_fraction", "median_settle_s", "tilt_bins", "diverged_fraction"):
        assert key in report
    assert report["samples"] == 40
    assert sum(b["samples"] for b in report["tilt_bins"]) == 40
    assert report["tilt_bins"][0]["tilt_from_deg"] == 0 and report["tilt_bins"][-1]["tilt_to_deg"] == 180
    assert report["converged_fraction"] == 0.0 and report["median_settle_s"] is None  # 0.5 s is too short
    assert report["settings"]["ground_contact"] is False
    json.dumps(report)


def test_that_the_result_does_not_depend_on_the_number_of_workers():
    setup = make_setup().replace(physics_rate_hz=FAST)
    config = RoaConfig(samples=130, duration_s=0.4, seed=11)
    one = run_roa(setup, config, workers=1)
    two = run_roa(setup, config, workers=2)
    np.testing.assert_array_equal(one.final_error_m, two.final_error_m)
    np.testing.assert_array_equal(one.tilt_rad, two.tilt_rad)


def test_that_the_cli_writes_json_and_a_png(tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["analyze", "roa", "--samples", "6", "--duration", "0.3", "--workers", "1", "--json",
               "--out", str(out), "--actuators", "motors", "--max-thrust-ratio", "1.8"])
    assert rc == 0
    report = json.loads(capsys.readouterr().out)
    assert report["samples"] == 6 and 0.0 <= report["converged_fraction"] <= 1.0
    assert report["settings"]["thrust_to_weight"] == pytest.approx(1.8)
    assert json.loads((out / "roa.json").read_text())["samples"] == 6
    assert (out / "roa.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in out.iterdir()) == ["roa.json", "roa.png"]  # no temporary files left


@pytest.mark.parametrize("argv, needle", [
    (["--samples", "0"], "--samples"),
    (["--samples", "ten"], "--samples"),
    (["--thrust-law", "cube"], "--thrust-law"),
    (["--saturation", "soft"], "--saturation"),
    (["--actuators", "jets"], "--actuators"),
    (["--max-thrust-ratio", "1"], "--max-thrust-ratio"),
    (["--max-thrust-ratio", "inf"], "--max-thrust-ratio"),
    (["--duration", "-1"], "--duration"),
    (["--max-rate", "-0.1"], "--max-rate"),
    (["--seed", "-1"], "--seed"),
    (["--workers", "0"], "--workers"),
])
def test_that_bad_input_gets_one_line_naming_the_option(argv, needle, tmp_path, capsys):
    out = tmp_path / "never"
    rc = main(["analyze", "roa", *argv, "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and needle in err
    assert not out.exists()  # nothing written


def test_that_an_out_path_that_is_a_file_is_refused(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["analyze", "roa", "--out", str(f)]) == 2
    assert "--out" in capsys.readouterr().err
    assert f.read_text() == "x"
