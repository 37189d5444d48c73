"""Airframe loading: Table I values, the chosen rotor data, and named errors for bad files."""
from __future__ import annotations

import math

import pytest

from sitl.airframe import DEFAULT_AIRFRAME, FIELD_NAMES, AirframeError, load_airframe


@pytest.fixture(scope="module")
def toml_text() -> str:
    return DEFAULT_AIRFRAME.read_text(encoding="utf-8")


def _write(tmp_path, text: str):
    path = tmp_path / "quad.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_that_the_default_airframe_is_the_papers_table_one():
    a = load_airframe()
    assert (a.mass_kg, a.jxx_kg_m2, a.jyy_kg_m2, a.jzz_kg_m2) == (4.34, 0.082, 0.0845, 0.1377)
    assert a.gravity_m_s2 == 9.81


def test_that_the_chosen_rotor_data_gives_a_thrust_to_weight_near_two():
    a = load_airframe()
    full = 4 * a.thrust_coefficient_n_per_rad_s2 * a.rotor_speed_max_rad_s ** 2
    assert math.isclose(a.max_thrust_n, full)
    assert 1.8 <= full / (a.mass_kg * a.gravity_m_s2) <= 2.2
    # hover needs about half of the top rotor speed squared
    assert a.hover_rotor_speed_rad_s < a.rotor_speed_max_rad_s


def test_that_every_key_of_the_file_carries_a_comment(toml_text):
    lines = toml_text.splitlines()
    for i, line in enumerate(lines):
        key = line.split("=")[0].strip()
        if key in FIELD_NAMES:
            assert lines[i - 1].startswith("#"), f"{key} has no reason above it"


def test_that_an_unknown_key_is_named(tmp_path, toml_text):
    path = _write(tmp_path, "rotor_colour = 3\n" + toml_text)  # a top-level key (the file ends with [battery])
    with pytest.raises(AirframeError, match="unknown key.*rotor_colour") as err:
        load_airframe(path)
    assert str(path) in str(err.value)


def test_that_a_missing_key_is_named(tmp_path, toml_text):
    text = "\n".join(ln for ln in toml_text.splitlines() if not ln.startswith("arm_length_m"))
    with pytest.raises(AirframeError, match="missing key.*arm_length_m"):
        load_airframe(_write(tmp_path, text))


@pytest.mark.parametrize("key,value,pattern", [
    ("mass_kg", "-4.34", "mass_kg must be > 0"),
    ("jxx_kg_m2", "0.0", "jxx_kg_m2 must be > 0"),
    ("motor_time_constant_s", '"fast"', "motor_time_constant_s must be a number"),
    ("rotor_speed_max_rad_s", "true", "rotor_speed_max_rad_s must be a number"),
    ("arm_length_m", "nan", "arm_length_m must be finite"),
])
def test_that_a_bad_value_is_named(tmp_path, toml_text, key, value, pattern):
    lines = [f"{key} = {value}" if ln.startswith(key + " ") else ln for ln in toml_text.splitlines()]
    with pytest.raises(AirframeError, match=pattern):
        load_airframe(_write(tmp_path, "\n".join(lines)))


def test_that_rotor_speed_limits_must_be_ordered(tmp_path, toml_text):
    lines = ["rotor_speed_min_rad_s = 900.0" if ln.startswith("rotor_speed_min_rad_s") else ln
             for ln in toml_text.splitlines()]
    with pytest.raises(AirframeError, match="rotor_speed_min_rad_s must be below"):
        load_airframe(_write(tmp_path, "\n".join(lines)))


def test_that_malformed_toml_and_a_missing_file_are_one_line_errors(tmp_path):
    with pytest.raises(AirframeError, match="not valid TOML") as err:
        load_airframe(_write(tmp_path, "mass_kg = = 4\n"))
    assert "\n" not in str(err.value)
    with pytest.raises(AirframeError, match="cannot read airframe file"):
        load_airframe(tmp_path / "nope.toml")
