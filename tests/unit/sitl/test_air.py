"""The air (sitl/air.py): Dryden turbulence against the MIL-F-8785C spectra, the exact
discretisation, seeding, gusts, and the aerodynamic forces of the air-relative velocity."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import curve_fit
from scipy.signal import welch

from sitl.aero import AeroSpec, aero_acceleration
from sitl.air import (
    FT_M,
    KT_M_S,
    W20_KT,
    Air,
    Dryden,
    Gust,
    Weather,
    _second_order_step,
    dryden_psd,
    low_altitude_turbulence,
    motors_steps_in_air,
)
from sitl.airframe import load_airframe
from sitl.fastpath import motors_steps
from sitl.model import PlantParams, hover_state

# The PSD fit: a 12,000 s sample at 50 Hz (the discretisation is exact for any step, tested below),
# Welch with 328 s segments, least squares on the log spectrum from 3 bins up to 10 Hz. Over seeds
# 1..3 the fitted intensities land within 4 % and the scale lengths within 11 % of the standard's
# (the sample std within 3 %): the tolerances below leave room for that scatter.
SIGMA_TOLERANCE = 0.10
SCALE_TOLERANCE = 0.20
STD_TOLERANCE = 0.06
HEIGHT_M, SPEED_M_S, DT_S, SAMPLES = 30.0, 20.0, 0.02, 600_000


def _sample(level: str, seed: int) -> np.ndarray:
    d = Dryden(level, np.random.default_rng(seed))
    return np.array([d.step(DT_S, HEIGHT_M, SPEED_M_S) for _ in range(SAMPLES)])


@pytest.mark.parametrize("seed, level", [(1, "light"), (2, "moderate"), (3, "severe")])
def test_that_a_long_turbulence_sample_fits_the_dryden_spectrum_at_each_level(seed, level):
    out = _sample(level, seed)
    expected = low_altitude_turbulence(HEIGHT_M, W20_KT[level] * KT_M_S)
    for i, comp in enumerate("uvw"):
        f, psd = welch(out[:, i], fs=1.0 / DT_S, nperseg=16384, detrend=False)
        keep = (f >= 3 * f[1]) & (f < 10.0)

        def model(f_hz, sigma, scale, comp=comp):
            # one-sided in Hz: 2 pi Phi(2 pi f)
            return np.log(2.0 * math.pi * dryden_psd(2.0 * math.pi * f_hz, sigma, scale, SPEED_M_S, comp))

        (sigma, scale), _ = curve_fit(model, f[keep], np.log(psd[keep]), p0=(expected[3 + i], expected[i]))
        assert abs(sigma / expected[3 + i] - 1.0) < SIGMA_TOLERANCE, (level, comp, sigma, expected[3 + i])
        assert abs(scale / expected[i] - 1.0) < SCALE_TOLERANCE, (level, comp, scale, expected[i])
        assert abs(out[:, i].std() / expected[3 + i] - 1.0) < STD_TOLERANCE, (level, comp)


def test_that_the_standards_low_altitude_numbers_hold():
    # at 20 ft the vertical scale is 20 ft and sigma_w is a tenth of W20
    l_u, l_v, l_w, s_u, s_v, s_w = low_altitude_turbulence(20 * FT_M, 30 * KT_M_S)
    assert math.isclose(l_w, 20 * FT_M)
    assert math.isclose(s_w, 3 * KT_M_S)
    d = 0.177 + 0.000823 * 20
    assert math.isclose(l_u, 20 / d ** 1.2 * FT_M) and l_u == l_v
    assert math.isclose(s_u, s_w / d ** 0.4) and s_u == s_v
    # held to 10..1000 ft
    assert low_altitude_turbulence(0.0, 1.0) == low_altitude_turbulence(10 * FT_M, 1.0)
    assert low_altitude_turbulence(5000.0, 1.0) == low_altitude_turbulence(1000 * FT_M, 1.0)


def test_that_the_discrete_step_is_exact_two_half_steps_make_one_step():
    h = 0.3
    e, eh, l11, l21, l22 = _second_order_step(h)
    phi = np.array([[e, eh], [0.0, e]])
    q = np.array([[l11, 0.0], [l21, l22]]) @ np.array([[l11, 0.0], [l21, l22]]).T
    e2, eh2, m11, m21, m22 = _second_order_step(h / 2)
    phi2 = np.array([[e2, eh2], [0.0, e2]])
    q2 = np.array([[m11, 0.0], [m21, m22]]) @ np.array([[m11, 0.0], [m21, m22]]).T
    assert np.allclose(phi2 @ phi2, phi, rtol=1e-13, atol=0)
    assert np.allclose(phi2 @ q2 @ phi2.T + q2, q, rtol=1e-12, atol=0)
    # the stationary covariance [[1/4, 1/4], [1/4, 1/2]] is a fixed point
    p = np.array([[0.25, 0.25], [0.25, 0.5]])
    assert np.allclose(phi @ p @ phi.T + q, p, rtol=1e-12)


def test_that_the_same_seed_gives_the_same_air_and_another_seed_other_air():
    x = hover_state(-10.0, motors=True, p=PlantParams.from_airframe(load_airframe()))
    w = Weather(wind_ned_m_s=(3.0, 1.0, 0.0), turbulence="moderate")

    def run(seed):
        air = Air(w, seed=seed)
        return [air.advance(i * 0.004, x, 0.004) for i in range(500)]

    assert run(7) == run(7)
    assert run(7) != run(8)


def test_that_a_one_cosine_gust_rises_and_falls_over_its_duration():
    g = Gust((4.0, 0.0, -2.0), start_s=10.0, duration_s=2.0)
    assert g.at(9.99) == (0.0, 0.0, 0.0) and g.at(12.01) == (0.0, 0.0, 0.0)
    assert g.at(11.0) == pytest.approx((4.0, 0.0, -2.0))
    assert g.at(10.5) == pytest.approx((2.0, 0.0, -1.0))


def test_that_still_air_with_drag_off_is_not_active_and_wind_turns_drag_on():
    assert not Air(Weather()).active
    assert Air(Weather(wind_ned_m_s=(1.0, 0.0, 0.0))).active
    assert Air(Weather(turbulence="light")).active
    assert Air(Weather(drag=True)).active
    assert not Air(Weather(wind_ned_m_s=(1.0, 0.0, 0.0), drag=False)).active


def test_that_rotor_drag_is_linear_and_perpendicular_to_the_rotor_axis():
    spec = AeroSpec(rotor_drag_coefficient_kg_per_rad=1e-3)
    level = (0.0, 0.0, -5.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    # air moving north at 10 m/s past a level vehicle at rest pushes it north
    a = aero_acceleration(level, (10.0, 0.0, 0.0), 2000.0, spec, 4.0)
    assert a == pytest.approx((1e-3 * 2000.0 * 10.0 / 4.0, 0.0, 0.0))
    # twice the air speed, twice the force; vertical air along the rotor axis: no rotor drag
    assert aero_acceleration(level, (20.0, 0.0, 0.0), 2000.0, spec, 4.0)[0] == pytest.approx(2 * a[0])
    assert aero_acceleration(level, (0.0, 0.0, 5.0), 2000.0, spec, 4.0) == pytest.approx((0.0, 0.0, 0.0))


def test_that_body_drag_is_quadratic():
    spec = AeroSpec(body_drag_xy_kg_per_m=0.02, body_drag_z_kg_per_m=0.04)
    level = (0.0, 0.0, -5.0, 1.0, 0.0, 0.0, 0.0, 3.0, 0.0, 4.0, 0.0, 0.0, 0.0)
    a = aero_acceleration(level, (0.0, 0.0, 0.0), 0.0, spec, 2.0)
    assert a == pytest.approx((-0.02 * 5.0 * 3.0 / 2.0, 0.0, -0.04 * 5.0 * 4.0 / 2.0))


def test_that_the_air_path_in_calm_air_without_drag_flies_as_the_fast_path():
    p = PlantParams.from_airframe(load_airframe())
    x = hover_state(-10.0, motors=True, p=p)
    u = (0.72, 0.7, 0.71, 0.69)
    a = motors_steps(x, *u, p, 0.001, 400)
    b = motors_steps_in_air(x, *u, p, 0.001, 400, (0.0, 0.0, 0.0), AeroSpec())
    assert np.allclose(a, b, rtol=0, atol=1e-9)


def test_that_a_steady_wind_with_drag_pushes_a_hovering_vehicle_downwind():
    airframe = load_airframe()
    p = PlantParams.from_airframe(airframe)
    x = hover_state(-10.0, motors=True, p=p)
    s = airframe.hover_rotor_speed_rad_s / airframe.rotor_speed_max_rad_s
    x = motors_steps_in_air(x, s, s, s, s, p, 0.001, 1000, (0.0, 5.0, 0.0), airframe.aero)
    assert x[8] > 0.5 and x[1] > 0.2  # moving east, with the wind
    assert abs(x[7]) < 1e-9


def test_that_the_sim_wind_parameters_set_the_weather_as_ardupilot_names_them():
    w = Weather().with_sim_param("SIM_WIND_SPD", 5.0, from_deg=270.0)  # from the west...
    assert w.wind_ned_m_s == pytest.approx((0.0, 5.0, 0.0), abs=1e-12)  # ... blowing east
    assert w.wind_speed_m_s == pytest.approx(5.0) and w.wind_from_deg == pytest.approx(270.0)
    w = w.with_sim_param("SIM_WIND_DIR", 0.0)  # from the north: blowing south
    assert w.wind_ned_m_s == pytest.approx((-5.0, 0.0, 0.0), abs=1e-12)
    assert w.with_sim_param("SIM_WIND_TURB", 3).turbulence == "severe"
    for name, value in (("SIM_WIND_SPD", -1.0), ("SIM_WIND_TURB", 1.5), ("SIM_WIND_TURB", 4), ("SIM_WIND_X", 1.0),
                        ("SIM_WIND_DIR", math.nan)):
        with pytest.raises(ValueError, match=name):
            w.with_sim_param(name, value)


def test_that_the_sim_links_param_set_is_pymavlinks():
    from pymavlink.dialects.v20 import common as mavlink

    from sitl.wire import ControlsReader, Encoder, ParamSet, encode_param_set
    frame = encode_param_set(Encoder(1, 1), "SIM_WIND_SPD", 7.5)
    m = mavlink.MAVLink(None).parse_buffer(frame)[0]
    assert (m.get_type(), m.param_id, m.param_value, m.param_type) == ("PARAM_SET", "SIM_WIND_SPD", 7.5, 9)
    assert ControlsReader().feed(frame) == [ParamSet("SIM_WIND_SPD", 7.5)]


def test_that_the_fast_air_path_flies_as_the_generic_one():
    from sitl.air import motors_steps_in_air_fast
    airframe = load_airframe()
    p = PlantParams.from_airframe(airframe)
    x = hover_state(-10.0, motors=True, p=p)
    a = b = x[:7] + (0.3, -0.5, 0.1, 0.2, -0.1, 0.05) + x[13:]
    u, wind = (0.75, 0.6, 0.8, 0.65), (1.0, 6.0, -0.5)
    for _ in range(500):
        a = motors_steps_in_air(a, *u, p, 0.001, 1, wind, airframe.aero)
        b = motors_steps_in_air_fast(b, *u, p, 0.001, 1, wind, airframe.aero)
        assert max(abs(s - t) for s, t in zip(a, b)) < 1e-12
    ground = hover_state(0.0, motors=True, p=p)  # and the ground holds it the same way
    assert motors_steps_in_air_fast(ground, 0.0, 0.0, 0.0, 0.0, p, 0.001, 50, wind, airframe.aero) == pytest.approx(
        motors_steps_in_air(ground, 0.0, 0.0, 0.0, 0.0, p, 0.001, 50, wind, airframe.aero), rel=1e-12, abs=1e-15)
