"""The simulated pack against an independent computation of its physics, and PX4's
low-battery failsafe levels and actions."""
from __future__ import annotations

import math

import pytest

from mavreact.vehicle import battery as bat
from mavreact.vehicle.modes import FlightMode
from mavreact.vehicle.params import ParamTable


def test_that_the_terminal_voltage_and_current_deliver_the_power_through_the_resistance():
    v, i = bat.terminal(24.0, 0.05, 500.0)
    assert v * i == pytest.approx(500.0) and v == pytest.approx(24.0 - 0.05 * i)
    assert bat.terminal(24.0, 0.0, 480.0) == (24.0, 20.0)


def test_that_hover_drains_the_charge_as_power_over_voltage_says():
    p = ParamTable()
    b = bat.Battery(p)
    u = 0.7
    b.step(0, (u,) * 4, True)
    for k in range(1, 2501):  # 10 s at 250 Hz
        b.step(k * 4000, (u,) * 4, True)
    shaft = 4 * p["MIX_CQ"] * (u * p["MIX_SMAX"]) ** 3
    power = shaft / p["SIM_BAT_EFF"] + p["SIM_BAT_P_AUX"]
    v_oc = 6 * (3.5 + 0.55 * b.remaining)
    current = (v_oc - math.sqrt(v_oc ** 2 - 4 * 0.02 * power)) / (2 * 0.02)
    assert b.power_w == pytest.approx(power)
    assert b.current_a == pytest.approx(current, rel=1e-3)
    assert b.discharged_mah == pytest.approx(current * 10 / 3.6, rel=2e-3)
    assert b.voltage_v < v_oc  # the sag under load


def test_that_a_disarmed_vehicle_draws_only_the_avionics_and_the_floor_holds():
    p = ParamTable()
    p.set("SIM_BAT_MIN_PCT", 90.0)
    p.set("BAT1_CAPACITY", 1.0)
    b = bat.Battery(p)
    for k in range(0, 10000):
        b.step(k * 4000, (1.0,) * 4, True)
    assert b.remaining == pytest.approx(0.9)
    b2 = bat.Battery(ParamTable())
    b2.step(0, (1.0,) * 4, False)
    b2.step(4000, (1.0,) * 4, False)
    assert b2.power_w == pytest.approx(ParamTable()["SIM_BAT_P_AUX"])


@pytest.mark.parametrize("remaining, level", [(0.5, 0), (0.15, 1), (0.07, 2), (0.05, 3), (0.0, 3)])
def test_that_the_warning_levels_are_px4s_thresholds(remaining, level):
    assert bat.warning_level(remaining, 0.15, 0.07, 0.05) == level


class _Autopilot:
    def __init__(self):
        self.armed, self.in_air, self.mode, self.calls = True, True, FlightMode.MISSION, []

    def return_to_launch(self):
        self.calls.append("rtl")
        self.mode = FlightMode.RETURN

    def land(self):
        self.calls.append("land")
        self.mode = FlightMode.LAND


class _Vehicle:
    def __init__(self, ap):
        self.autopilot, self.motors = ap, (0.7,) * 4


class _State:
    def __init__(self, t_us):
        self.time_usec = t_us


@pytest.mark.parametrize("act, calls", [(3, ["rtl", "land"]), (2, ["land"]), (0, [])])
def test_that_com_low_bat_act_returns_at_critical_and_lands_at_emergency(act, calls):
    p = ParamTable()
    p.set("COM_LOW_BAT_ACT", act)
    texts = []
    ap = _Autopilot()
    b = bat.Battery(p, lambda text, severity=6: texts.append((severity, text)), ap)
    v = _Vehicle(ap)
    for remaining in (0.5, 0.14, 0.06, 0.04):
        b.discharged_mah = (1 - remaining) * p["BAT1_CAPACITY"]
        b.on_state(_State(0), v)
    assert ap.calls == calls
    assert [t.split("!")[0] for _, t in texts] == ["Low battery level", "Critical battery level", "Emergency battery level"]
    assert b.arming_refusal() is not None
