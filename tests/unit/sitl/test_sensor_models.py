"""sitl.sensor_models: the realistic sensors have the statistics their figures say."""
from __future__ import annotations

import math
import statistics

import pytest

from sitl.airframe import AirframeError, airframe_from_dict, load_airframe
from sitl.exchange import Exchange, SitlConfig
from sitl.sensor_models import RealisticSensors, SensorSpec
from sitl.sensors import GpsSample, ImuSample

DT = 0.004
REST = ImuSample((0.0, 0.0, -9.81), (0.0, 0.0, 0.0), (0.21, 0.018, 0.43), 955.0, 488.0, 15.0)
QUIET = dict(gyro_bias_random_walk_rad_s2_rt_hz=0.0, gyro_turn_on_bias_sigma_rad_s=0.0,
             accel_bias_random_walk_m_s3_rt_hz=0.0, accel_turn_on_bias_sigma_m_s2=0.0, baro_drift_pa_per_s=0.0)


def _readings(spec, n, seed=0):
    r = RealisticSensors(spec, DT, seed)
    return r, [r.imu(REST) for _ in range(n)]


def test_that_white_noise_has_the_density_times_root_rate():
    spec = SensorSpec(**QUIET)
    _, out = _readings(spec, 20000)
    gyro_x = [s.gyro_frd_rad_s[0] for s in out]
    acc_z = [s.acc_frd_m_s2[2] for s in out]
    assert statistics.pstdev(gyro_x) == pytest.approx(spec.gyro_noise_density_rad_s_rt_hz / math.sqrt(DT), rel=0.03)
    assert statistics.pstdev(acc_z) == pytest.approx(spec.accel_noise_density_m_s2_rt_hz / math.sqrt(DT), rel=0.03)
    assert statistics.fmean(acc_z) == pytest.approx(-9.81, abs=1e-3)
    pressure = [s.abs_pressure_hpa for s in out]
    assert statistics.pstdev(pressure) * 100.0 == pytest.approx(spec.baro_noise_pa, rel=0.03)


def test_that_the_bias_is_gauss_markov_with_the_random_walk_stationary_sigma():
    tau, walk = 0.5, 0.01
    spec = SensorSpec(**{**QUIET, "gyro_bias_random_walk_rad_s2_rt_hz": walk, "gyro_bias_correlation_time_s": tau,
                         "gyro_noise_density_rad_s_rt_hz": 0.0})
    r = RealisticSensors(spec, DT, 3)
    biases = []
    for _ in range(40000):  # 160 s, 320 correlation times
        r.imu(REST)
        biases.append(r.gyro_bias[1])
    assert statistics.pstdev(biases) == pytest.approx(walk * math.sqrt(tau / 2.0), rel=0.15)
    lag = round(tau / DT)
    m = statistics.fmean(biases)
    c0 = statistics.fmean((b - m) ** 2 for b in biases)
    c1 = statistics.fmean((a - m) * (b - m) for a, b in zip(biases, biases[lag:]))
    assert c1 / c0 == pytest.approx(math.exp(-1.0), abs=0.1)


def test_that_the_turn_on_bias_and_hard_iron_shift_the_mean_and_depend_on_the_seed():
    spec = SensorSpec(accel_bias_random_walk_m_s3_rt_hz=0.0, gyro_bias_random_walk_rad_s2_rt_hz=0.0)
    r, out = _readings(spec, 5000, seed=7)
    for i in range(3):
        assert statistics.fmean(s.gyro_frd_rad_s[i] for s in out) == pytest.approx(r.gyro_turn_on[i], abs=2e-4)
        assert statistics.fmean(s.mag_frd_gauss[i] for s in out) == pytest.approx(
            REST.mag_frd_gauss[i] + spec.mag_hard_iron_gauss[i], abs=2e-4)
    assert RealisticSensors(spec, DT, 8).gyro_turn_on != r.gyro_turn_on
    assert _readings(spec, 50, seed=7)[1] == out[:50]  # same seed, same readings, bit for bit


def test_that_the_baro_drifts_at_its_rate():
    spec = SensorSpec(**{**QUIET, "baro_drift_pa_per_s": 0.5, "baro_noise_pa": 0.0})
    _, out = _readings(spec, 25000)  # 100 s
    assert (out[-1].abs_pressure_hpa - REST.abs_pressure_hpa) * 100.0 == pytest.approx(50.0, rel=1e-6)
    assert out[-1].pressure_alt_m < out[0].pressure_alt_m  # higher pressure reads lower


def test_that_the_gps_wander_is_gauss_markov_around_the_truth():
    spec = SensorSpec(gps_correlation_time_s=2.0, gps_position_white_m=0.0)
    r = RealisticSensors(spec, DT, 1)
    truth = GpsSample(47.0, 8.0, 500.0, (1.0, 0.0, 0.0))
    north, vel = [], []
    for _ in range(20000):  # 2000 s at 10 Hz
        g = r.gps(truth, 111000.0, 76000.0)
        north.append((g.lat_deg - truth.lat_deg) * 111000.0)
        vel.append(g.vel_ned_m_s[0])
    assert statistics.pstdev(north) == pytest.approx(spec.gps_position_sigma_h_m, rel=0.15)
    assert abs(statistics.fmean(north)) < 0.3
    lag = round(spec.gps_correlation_time_s * spec.gps_rate_hz)
    m = statistics.fmean(north)
    c0 = statistics.fmean((a - m) ** 2 for a in north)
    c1 = statistics.fmean((a - m) * (b - m) for a, b in zip(north, north[lag:]))
    assert c1 / c0 == pytest.approx(math.exp(-1.0), abs=0.12)
    assert statistics.pstdev(vel) == pytest.approx(spec.gps_velocity_noise_h_m_s, rel=0.05)


def test_that_the_airframe_file_states_every_figure_and_bad_tables_are_named():
    spec = load_airframe().sensors
    assert spec == SensorSpec()  # the file's figures are the defaults
    text = (load_airframe.__globals__["DEFAULT_AIRFRAME"]).read_text()
    block = text.split("[sensors]", 1)[1].split("\n[", 1)[0].splitlines()  # up to the next table
    keys = [ln.split("=")[0].strip() for ln in block if "=" in ln and not ln.startswith("#")]
    assert sorted(keys) == sorted(f for f in SensorSpec.__dataclass_fields__)
    for i, ln in enumerate(block):  # every key has a comment (its source) above it or its group
        if "=" in ln and not ln.startswith("#"):
            assert any(b.startswith("#") for b in block[max(0, i - 3):i]), ln
    base = {k: getattr(load_airframe(), k) for k in ("name", "mass_kg", "jxx_kg_m2", "jyy_kg_m2", "jzz_kg_m2",
            "gravity_m_s2", "thrust_coefficient_n_per_rad_s2", "torque_coefficient_nm_per_rad_s2", "arm_length_m",
            "rotor_speed_min_rad_s", "rotor_speed_max_rad_s", "motor_time_constant_s")}
    with pytest.raises(AirframeError, match="sensors.gyro_noise"):
        airframe_from_dict({**base, "sensors": {"gyro_noise": 1.0}}, "x.toml")
    with pytest.raises(AirframeError, match="baro_noise_pa must be >= 0"):
        airframe_from_dict({**base, "sensors": {"baro_noise_pa": -1.0}}, "x.toml")


def test_that_realistic_frames_differ_from_ideal_and_the_ideal_ones_are_untouched():
    ideal = Exchange(SitlConfig())
    real = Exchange(SitlConfig(sensors="realistic", seed=4))
    assert ideal.frames != real.frames
    assert Exchange(SitlConfig(sensors="realistic", seed=4)).frames == real.frames
    with pytest.raises(ValueError, match="--sensors"):
        SitlConfig(sensors="noisy")
