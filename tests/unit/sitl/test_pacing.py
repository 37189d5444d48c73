"""sitl.pacing: --speed X keeps sim time <= X * wall time, sleeps only when ahead."""
from __future__ import annotations

import pytest

from sitl.pacing import MAX_LAG_S, Pacer, format_speed, parse_speed


def test_that_speed_parses_max_and_positive_factors():
    assert parse_speed("max") is None
    assert parse_speed("MAX") is None
    assert parse_speed("2.5") == 2.5
    assert format_speed(None) == "max" and format_speed(1.0) == "1" and format_speed(2.5) == "2.5"


@pytest.mark.parametrize("text", ["0", "-1", "nan", "inf", "fast", ""])
def test_that_bad_speeds_are_refused_naming_the_option(text):
    with pytest.raises(ValueError, match="--speed"):
        parse_speed(text)


def test_that_max_never_waits():
    p = Pacer(None)
    p.anchor(0.0, 100.0)
    assert p.delay_s(1e6, 100.0) == 0.0


@pytest.mark.parametrize("speed", [0.5, 1.0, 4.0, 50.0])
def test_that_a_state_ahead_of_the_scaled_wall_clock_waits_exactly_until_due(speed):
    p = Pacer(speed)
    p.anchor(10.0, 1000.0)  # sim 10 s at wall 1000 s
    # sim 12 s is due at wall 1000 + 2/speed
    assert p.delay_s(12.0, 1000.0) == pytest.approx(2.0 / speed)
    assert p.delay_s(12.0, 1000.0 + 1.0 / speed) == pytest.approx(1.0 / speed)
    assert p.delay_s(12.0, 1000.0 + 2.0 / speed) == 0.0


def test_that_sim_time_never_runs_ahead_of_speed_times_wall_when_the_loop_obeys():
    """Simulate the loop: an instant controller, the sim sleeping as told."""
    speed, period = 2.0, 0.004
    p = Pacer(speed)
    wall = 5.0
    p.anchor(0.0, wall)
    for k in range(1, 2000):
        sim = k * period
        wall += p.delay_s(sim, wall)
        assert sim <= speed * (wall - 5.0) + 1e-9
    assert sim == pytest.approx(speed * (wall - 5.0))


def test_that_being_behind_never_sleeps_and_a_long_stall_reanchors():
    p = Pacer(1.0)
    p.anchor(0.0, 0.0)
    assert p.delay_s(0.1, 0.15) == 0.0  # 50 ms behind: no sleep, debt kept
    assert p.delay_s(0.104, 0.15) == 0.0
    # a stall longer than MAX_LAG_S: no burst to catch up, pacing restarts from here
    assert p.delay_s(0.108, 0.108 + MAX_LAG_S + 1.0) == 0.0
    assert p.delay_s(0.112, 0.108 + MAX_LAG_S + 1.0) == pytest.approx(0.004)


def run_at(pacer: Pacer, achieved: float, wall_from_s: float, wall_to_s: float, sim_from_s: float,
           step_s: float = 0.004) -> tuple[list[tuple[float, str]], float]:
    """States presented every ``step_s`` of wall time, the sim clock going at ``achieved`` times
    it: the watch's lines (wall s, text) and the sim time reached."""
    lines = []
    wall, sim = wall_from_s, sim_from_s
    while wall < wall_to_s:
        pacer.delay_s(sim, wall)  # what the loop calls first (it re-anchors on a long lag)
        word = pacer.keeping_up(sim, wall)
        if word is not None:
            lines.append((round(wall, 3), word))
        wall += step_s
        sim += achieved * step_s
    return lines, sim


def test_that_a_loop_slower_than_its_speed_is_said_then_repeated_then_said_back():
    from sitl.pacing import SLOW_REPEAT_S, SLOW_WINDOW_S
    p = Pacer(1.0)
    p.anchor(0.0, 0.0)
    lines, sim = run_at(p, 0.5, 0.0, 2 * SLOW_REPEAT_S, 0.0)  # half real time for two minutes
    assert [t for t, _ in lines] == pytest.approx([SLOW_WINDOW_S, SLOW_WINDOW_S + SLOW_REPEAT_S], abs=0.1)
    assert all(text == "sim at 0.50x real time, asked 1x" for _, text in lines) and p.behind
    assert all(len(text) <= 50 for _, text in lines)  # one STATUSTEXT
    back, _ = run_at(p, 1.0, 2 * SLOW_REPEAT_S, 2 * SLOW_REPEAT_S + 2 * SLOW_WINDOW_S, sim)
    assert [text for _, text in back] == ["sim back to 1x real time"] and not p.behind


def test_that_keeping_up_within_the_share_is_never_said_and_max_never_is():
    p = Pacer(4.0)
    p.anchor(0.0, 0.0)
    assert run_at(p, 3.8, 0.0, 60.0, 0.0)[0] == []  # 95 % of the asked 4x
    m = Pacer(None)
    m.anchor(0.0, 0.0)
    assert run_at(m, 0.01, 0.0, 60.0, 0.0)[0] == []


def test_that_a_hold_or_a_new_controller_starts_the_window_again():
    """No state for 10 s (held, or no controller) and an anchor after it: not slowness."""
    p = Pacer(1.0)
    p.anchor(0.0, 0.0)
    assert run_at(p, 1.0, 0.0, 3.0, 0.0)[0] == []
    p.anchor(3.0, 13.0)  # held from wall 3 s to 13 s
    assert run_at(p, 1.0, 13.0, 30.0, 3.0)[0] == []
