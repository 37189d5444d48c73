"""Checks run at a fixed period of sim time (or wall time) on a faster loop, as PX4 runs its
modules each at its own rate: the phase is kept with the clock, so a 100 Hz check on 250 Hz
control steps runs at gaps of 8 and 12 ms, the same in a group of vehicles as alone."""
from __future__ import annotations


def periodic_due(next_s: float, now_s: float, period_s: float) -> bool:
    """Is a check of period ``period_s`` due at ``now_s``, its next time being ``next_s``? Also
    when the clock went back by more than a period (a new simulation): then at once."""
    return not 0.0 < next_s - now_s <= period_s


def next_tick(next_s: float, now_s: float, period_s: float) -> float:
    """The next time of a check run at ``now_s``: one period after the last, keeping its phase
    (100 Hz on 250 Hz steps is 8/12 ms gaps), or a period from now after a stall or a jump back
    (no burst to catch up)."""
    nxt = next_s + period_s
    return nxt if 0.0 < nxt - now_s <= period_s else now_s + period_s
