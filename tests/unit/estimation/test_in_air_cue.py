"""A controller on the EKF started with no storage under a vehicle that flies: its first baro
reading puts the vehicle in the air (``in_air.flying_by_baro``), so the filter starts there and
the vehicle is taken over holding, as on the truth, instead of a ground alignment with the
motors off (the vehicle fell). On the ground nothing changes: motors off, aligned at rest."""
from __future__ import annotations

from _ekf_vehicle import ekf_vehicle, flying_ekf_vehicle

from mavreact.estimation.in_air import IN_AIR_BARO_HEIGHT_M, flying_by_baro
from sitl.exchange import Exchange, SitlConfig


def test_a_controller_started_under_a_hovering_vehicle_takes_it_over():
    _, ex, _, _ = flying_ekf_vehicle()  # 5 m up on the EKF
    height_m = -ex.x[2]
    v, run, texts = ekf_vehicle(ex)  # the controller restarted by hand: no storage
    lowest = height_m
    for _ in range(40):  # 10 s
        run(0.25)
        lowest = min(lowest, -ex.x[2])
    assert v.estimator.started_in_air
    assert "took over a vehicle in flight: holding" in texts
    assert v.autopilot.armed
    assert lowest > height_m - 0.5, f"the vehicle sank from {height_m:.2f} m to {lowest:.2f} m"
    assert abs(-ex.x[2] - height_m) < 0.5


def test_a_controller_started_on_the_ground_aligns_there_with_the_motors_off():
    ex = Exchange(SitlConfig(sensors="realistic", seed=7, speed=None))
    v, run, texts = ekf_vehicle(ex)
    run(3.0)
    assert v.estimator.ekf is not None and not v.estimator.started_in_air
    assert not v.autopilot.armed and not [t for t in texts if "took over" in t]
    assert -ex.x[2] < 0.05


def test_the_baro_cue_is_a_height_above_the_origin():
    assert not flying_by_baro(100.0 + IN_AIR_BARO_HEIGHT_M, 100.0)
    assert flying_by_baro(100.0 + IN_AIR_BARO_HEIGHT_M + 0.01, 100.0)
    assert not flying_by_baro(95.0, 100.0)
