"""The dashboard's drawing stays within ``DRAW_CPU_SHARE`` of a core (``LiveDashboard.draw_period_s``):
a cheap draw runs at the refresh rate, an expensive one (a big screen, a slow terminal) is
drawn less often, never below ``MIN_REFRESH_HZ``. Real CPU time (the draw burns it), wall clock."""
from __future__ import annotations

import io
import time

import pytest

from mavreact.dashboard import live
from mavreact.dashboard.live import LiveDashboard


class Burning(LiveDashboard):
    def __init__(self, burn_s: float) -> None:
        super().__init__([], out=io.StringIO(), interactive=False)
        self.burn_s = burn_s
        self.draws = 0

    def draw(self, now: float) -> None:
        self.draws += 1
        end = time.process_time() + self.burn_s
        while time.process_time() < end:
            pass


def _run(d: LiveDashboard, seconds: float) -> tuple[int, float]:
    c0, end = time.process_time(), time.monotonic() + seconds
    while time.monotonic() < end:
        d.step(d.period_s)
    return d.draws, (time.process_time() - c0) / seconds


def test_that_a_cheap_draw_runs_at_the_refresh_rate():
    draws, _ = _run(Burning(0.0), 2.0)
    assert draws == pytest.approx(2.0 * live.REFRESH_HZ, abs=3)


def test_that_an_expensive_draw_is_held_to_its_share_of_a_core():
    d = Burning(0.012)  # 12 ms a draw: 12 % of a core at 10 Hz
    draws, share = _run(d, 3.0)
    assert share < live.DRAW_CPU_SHARE * 1.5, share
    assert draws == pytest.approx(3.0 * live.DRAW_CPU_SHARE / 0.012, rel=0.35)


def test_that_the_refresh_never_falls_below_its_floor():
    draws, _ = _run(Burning(0.08), 3.0)  # 80 ms a draw: 5 % would allow one every 1.6 s
    assert draws >= 3.0 * live.MIN_REFRESH_HZ - 1
