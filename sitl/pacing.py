"""Real-time pacing of the lockstep loop: ``--speed X`` (X times the wall clock) or ``max``.

Lockstep decides *whether* sim time may advance (controls arrived); pacing only decides
*when* the next state is sent. With speed X the simulator keeps
``sim - sim_anchor <= X * (wall - wall_anchor)``: it sleeps when ahead and never sleeps when
behind. A long stall (the controller was slow for more than ``max_lag_s`` of wall time)
re-anchors the clock instead of running a burst faster than X to catch up. ``max`` never
sleeps. Physics never reads the wall clock, so pacing cannot change a trajectory.
"""
from __future__ import annotations

import math

MAX_LAG_S = 0.25
MIN_SPEED, MAX_SPEED = 0.01, 1000.0  # --speed X: a hundredth of real time to a thousand times it (or max)


def parse_speed(text: str) -> float | None:
    """``"max"`` -> ``None`` (as fast as possible); otherwise a factor in [MIN_SPEED, MAX_SPEED]."""
    if text.strip().lower() == "max":
        return None
    expected = f"--speed: expected a number in [{MIN_SPEED:g}, {MAX_SPEED:g}] or 'max', got {text!r}"
    try:
        value = float(text)
    except ValueError:
        raise ValueError(expected) from None
    if not (math.isfinite(value) and MIN_SPEED <= value <= MAX_SPEED):
        raise ValueError(expected)
    return value


def format_speed(speed: float | None) -> str:
    return "max" if speed is None else f"{speed:g}"


class Pacer:
    """Tells the loop how long to wait before presenting sim time ``sim_s`` (both clocks in s)."""

    def __init__(self, speed: float | None, max_lag_s: float = MAX_LAG_S) -> None:
        self.speed = speed
        self.max_lag_s = max_lag_s
        self.sim0_s = 0.0
        self.wall0_s = 0.0

    def anchor(self, sim_s: float, wall_s: float) -> None:
        """Start pacing from here (on start and on every new controller connection)."""
        self.sim0_s, self.wall0_s = sim_s, wall_s

    def delay_s(self, sim_s: float, wall_s: float) -> float:
        """Seconds to sleep before presenting ``sim_s`` at wall time ``wall_s`` (0 if behind)."""
        if self.speed is None:
            return 0.0
        due_s = self.wall0_s + (sim_s - self.sim0_s) / self.speed
        delay = due_s - wall_s
        if delay < -self.max_lag_s:
            self.anchor(sim_s, wall_s)
            return 0.0
        return delay if delay > 0.0 else 0.0
