"""Gains: the paper's case 1 defaults, validation naming the gain, and the Theorem 2 bounds."""
from __future__ import annotations

import dataclasses
import math

import pytest

from mavreact.control.gains import CASE1, Gains, GainsError, Saturation, ThrustLaw

GAIN_NAMES = ("k_p", "k_d", "k_omega", "alpha", "delta", "k_f", "k_e")


def test_that_the_defaults_are_the_papers_case_one():
    g = Gains()
    assert (g.k_p, g.k_d, g.k_omega, g.alpha, g.delta, g.k_f) == (2.0, 1.0, 3.0, 5.0, 0.1, 0.5)
    assert g.thrust_law is ThrustLaw.NORM and g.saturation is Saturation.EXP
    assert CASE1 == g


def test_that_the_theorem_two_bounds_follow_from_the_gains():
    g = Gains()
    assert g.omega_bound_rad_s == pytest.approx(5.0 / 3.0)
    assert g.torque_bound_nm == pytest.approx(10.0)
    g2 = g.replace(alpha=3.0, k_omega=2.0)
    assert (g2.omega_bound_rad_s, g2.torque_bound_nm) == (1.5, 6.0)


@pytest.mark.parametrize("name", GAIN_NAMES)
@pytest.mark.parametrize("value", [-1.0, 0.0, math.nan, math.inf, "2", True])
def test_that_a_bad_gain_is_refused_by_name(name, value):
    with pytest.raises(GainsError, match=name) as err:
        Gains(**{name: value})
    assert "\n" not in str(err.value)


def test_that_enums_accept_their_names_and_refuse_others():
    g = Gains(thrust_law="proj", saturation="hard")
    assert g.thrust_law is ThrustLaw.PROJ and g.saturation is Saturation.HARD
    with pytest.raises(GainsError, match="thrust_law"):
        Gains(thrust_law="cubic")
    with pytest.raises(GainsError, match="saturation"):
        Gains(saturation="soft")


def test_that_gains_are_frozen_and_take_no_inertia():
    g = Gains()
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.k_p = 3.0  # type: ignore[misc]
    names = {f.name for f in dataclasses.fields(Gains)}
    assert not any(n.lower().startswith("j") or "inertia" in n.lower() for n in names)
