"""The vehicle's checks at their rates: the position failsafe at PX4's commander rate (100 Hz
of sim time, ``COMMANDER_PERIOD_S``) on 250 Hz control steps, and at once again when sim time
goes back (a new simulation); the input counters every ``INPUT_REPORT_PERIOD_S`` of wall time
while the telemetry timer ticks at 50 Hz. A vehicle on the EKF, fed by an in-process simulator."""
from __future__ import annotations

import pytest

from mavreact.vehicle import vehicle as vehicle_module
from mavreact.vehicle.build import build
from mavreact.vehicle.config import VehicleConfig
from sitl.exchange import Exchange, SitlConfig
from sitl.wire import Controls, StateReader


@pytest.fixture
def flight():
    v = build(VehicleConfig(instance=9, sim=("127.0.0.1", 1), estimator="ekf"))
    ex = Exchange(SitlConfig(sensors="ideal", seed=1, speed=None))
    v.sim.parser = StateReader()
    out: list = []
    v.sim.send_controls = lambda t, motors, armed, aux=None: out.append(
        Controls(t, tuple(motors) + (0.0,) * 12, 129 if armed else 0, 1))
    v.sim.__class__ = type("InProcess", (type(v.sim),), {"connected": property(lambda s: True, lambda s, x: None)})

    def step(n: int) -> None:
        for _ in range(n):
            v._on_sim_readable(ex.frames)
            ex.answer(out.pop())

    for _ in range(60):  # until the EKF has aligned and gives states (at most 60 s of sim time)
        step(250)
        if v._ever_state:
            break
    assert v._ever_state
    yield v, step
    v.close()


def test_that_the_position_failsafe_runs_at_the_commanders_rate(flight):
    v, step = flight
    calls: list[float] = []
    real = v.position_failsafe.step
    v.position_failsafe.step = lambda t_s, health: (calls.append(t_s), real(t_s, health))
    step(250)  # one second of sim time at 250 Hz
    assert len(calls) == pytest.approx(1.0 / vehicle_module.COMMANDER_PERIOD_S, abs=2)
    gaps = [b - a for a, b in zip(calls, calls[1:])]
    assert min(gaps) >= 0.0079 and max(gaps) <= 0.0121  # 8 or 12 ms: the 4 ms steps around each 10 ms


def test_that_a_new_simulation_is_checked_at_once(flight):
    v, step = flight
    step(50)
    calls: list[float] = []
    v.position_failsafe.step = lambda t_s, health: calls.append(t_s)
    v._next_commander_s = 1e9  # as if sim time had gone back from far ahead
    step(1)
    assert calls, "sim time went back: the failsafe must not wait for the old clock"


def test_that_the_input_counters_are_read_every_tenth_of_a_second(flight, monkeypatch):
    v, step = flight
    step(25)
    reads: list[float] = []
    monkeypatch.setattr(v, "_report_bad_input", lambda now: reads.append(now))
    now = 1000.0
    for _ in range(100):  # two seconds of 50 Hz ticks
        v._timers(now)
        now += 0.02
    assert len(reads) == pytest.approx(2.0 / vehicle_module.INPUT_REPORT_PERIOD_S, abs=1)
