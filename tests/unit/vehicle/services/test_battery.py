"""The simulated pack against an independent computation of its physics, and PX4's
low-battery failsafe levels and actions."""
from __future__ import annotations

import math

import pytest

from mavreact.protocol.modes import FlightMode
from mavreact.vehicle.services import battery as bat
from mavreact.vehicle.services.params import ParamTable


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
    b2.step(bat.STEP_US, (1.0,) * 4, False)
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
    for k, remaining in enumerate((0.5, 0.14, 0.06, 0.04)):
        b.discharged_mah = (1 - remaining) * p["BAT1_CAPACITY"]
        b.on_state(_State(k * bat.STEP_US), v)
    assert ap.calls == calls
    assert [t.split("!")[0] for _, t in texts] == ["Low battery level", "Critical battery level", "Emergency battery level"]
    assert b.arming_refusal() is not None


def test_that_the_airframe_battery_table_sets_the_pack_and_params_files_still_win(tmp_path):
    from mavreact.errors import UserError
    from mavreact.vehicle.services.params import SPECS
    specs = {s.name: s for s in SPECS}
    af = tmp_path / "quad.toml"
    af.write_text('name = "q"\n[battery]\ncells = 4\ncapacity_mah = 5000\ninternal_resistance_ohm = 0.05\n')
    defaults = bat.airframe_defaults(af, specs)
    assert defaults == {"BAT1_N_CELLS": 4, "BAT1_CAPACITY": 5000.0, "BAT1_R_INTERNAL": 0.05}
    params_file = tmp_path / "v.params"
    params_file.write_text("BAT1_CAPACITY 2200\n")
    t = ParamTable(path=params_file, defaults=defaults)
    assert t["BAT1_N_CELLS"] == 4 and t["BAT1_CAPACITY"] == 2200.0
    af.write_text('[battery]\nvolts = 3\n')
    with pytest.raises(UserError, match="unknown key"):
        bat.airframe_defaults(af, specs)
    from sitl.airframe import DEFAULT_AIRFRAME, load_airframe
    assert load_airframe(DEFAULT_AIRFRAME).name == "paper_quad"  # the plant reads the same file
    assert bat.airframe_defaults(DEFAULT_AIRFRAME, specs)["BAT1_CAPACITY"] == 10000.0
