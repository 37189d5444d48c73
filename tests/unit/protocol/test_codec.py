"""The MAVLink integer scalings: exact round trips within resolution, clamping, wrapping."""
from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st

from mavreact.protocol import codec


@given(st.floats(-90.0, 90.0))
def test_that_degE7_round_trips_within_half_a_unit(deg):
    assert abs(codec.e7_to_deg(codec.deg_to_e7(deg)) - deg) <= 0.5e-7 + 1e-15


@given(st.floats(-2000.0, 2000.0))
def test_that_mm_and_cm_s_round_trip_within_resolution(x):
    assert abs(codec.mm_to_m(codec.m_to_mm(x)) - x) <= 0.5e-3 + 1e-12
    assert abs(codec.cm_s_to_m_s(codec.m_s_to_cm_s(x / 10)) - x / 10) <= 0.5e-2 + 1e-12


def test_that_out_of_range_values_clamp_to_the_field_instead_of_raising():
    assert codec.m_s_to_cm_s(1e9) == 32767 and codec.m_s_to_cm_s(-1e9) == -32768
    assert codec.m_to_mm(math.inf) == 2**31 - 1
    assert codec.m_to_mm(math.nan) == 0
    assert codec.deg_to_e7(1e12) == 2**31 - 1


def test_that_headings_wrap_into_0_to_36000_centidegrees():
    assert codec.heading_cdeg(0.0) == 0
    assert codec.heading_cdeg(-math.pi / 2) == 27000
    assert codec.heading_cdeg(2 * math.pi + math.radians(1.5)) == 150
    assert codec.heading_cdeg(math.nan) == 65535
    assert codec.heading_deg(-math.radians(10)) == 350


def test_that_motor_commands_map_to_pwm_and_clip():
    assert codec.motor_to_pwm_us(0.0) == 1000
    assert codec.motor_to_pwm_us(0.5) == 1500
    assert codec.motor_to_pwm_us(2.0) == 2000
    assert codec.motor_to_pwm_us(math.nan) == 1000


def test_that_time_fields_wrap_to_uint32():
    assert codec.usec_to_ms_u32(5_000_000) == 5000
    assert codec.usec_to_u32(2**32 + 7) == 7
