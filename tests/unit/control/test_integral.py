"""The reactive laws' bounded integral term (mavreact/control/integral.py): off by default and
then the paper's law bit for bit; on, a 12 m/s wind step is flown out within the torque bound."""
from __future__ import annotations

import math

import pytest

from mavreact.compare.wind import offset_run
from mavreact.control.controllers import controller_bounds
from mavreact.control.gains import CASE1
from mavreact.control.integral import IntegralGains, PositionIntegral
from mavreact.control.law import Reference, reactive_control

# measured (analyze wind --integral): the offset falls below 0.1 m 30.2 s (reactive) and 40.7 s
# (reactive-ff, whose stiffer position loop leaves the default k_i relatively slower) after a
# 12 m/s wind step; the test allows 40 s and 50 s
SETTLE_WITHIN_S = {"reactive": 40.0, "reactive-ff": 50.0}


def test_that_the_integral_is_clamped_to_its_bound_and_pushes_towards_the_set_point():
    i = PositionIntegral(IntegralGains(k_i=2.0, i_max_n=10.0))
    for _ in range(1000):  # 10 s, 5 m west of the set-point... pushed east
        f = i.update((0.0, -5.0, -10.0), (0.0, 0.0, -10.0), 0.01)
    assert math.isclose(math.hypot(*f), 10.0) and f[1] == pytest.approx(10.0)
    ref = Reference(pos_ned_m=(0.0, 0.0, -10.0))
    plain = reactive_control((0.0, 0.0, -10.0), (0.0,) * 3, (1.0, 0.0, 0.0, 0.0), (0.0,) * 3, ref, CASE1, 4.34)
    with_i = reactive_control((0.0, 0.0, -10.0), (0.0,) * 3, (1.0, 0.0, 0.0, 0.0), (0.0,) * 3, i.applied(ref),
                              CASE1, 4.34)
    assert plain.tau_x_nm == 0.0 and with_i.tau_x_nm != 0.0  # the term tilts the vehicle (towards +E, the flights show)
    with pytest.raises(ValueError, match="k_i"):
        IntegralGains(k_i=0.0)


def test_that_a_reference_without_the_term_is_the_papers_law_bit_for_bit():
    ref = Reference(pos_ned_m=(5.0, 5.0, -10.0))
    args = ((0.1, -0.2, -3.0), (0.3, 0.1, -0.5), (0.99, 0.1, -0.05, 0.02), (0.1, -0.2, 0.05))
    assert reactive_control(*args, ref, CASE1, 4.34) == reactive_control(
        *args, ref._replace(integral_force_ned_n=None), CASE1, 4.34)


@pytest.mark.parametrize("controller", ["reactive", "reactive-ff"])
def test_that_a_12_m_s_wind_step_with_the_integral_keeps_the_torque_bound_and_settles(controller):
    off = offset_run(controller, 12.0, 60.0)
    on = offset_run(controller, 12.0, 60.0, IntegralGains())
    assert off["offset_m"] > 1.0  # without it, the drag holds the vehicle off (or away)
    assert on["offset_m"] < 0.05
    assert on["settle_s"] is not None and on["settle_s"] < SETTLE_WITHIN_S[controller], on
    assert on["tau_max_nm"] <= controller_bounds(controller)["torque_bound_nm"]
