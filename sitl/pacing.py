"""Real-time pacing of the lockstep loop: ``--speed X`` (X times the wall clock) or ``max``.

Lockstep decides *whether* sim time may advance (controls arrived); pacing only decides
*when* the next state is sent. With speed X the simulator keeps
``sim - sim_anchor <= X * (wall - wall_anchor)``: it sleeps when ahead and never sleeps when
behind. A long stall (the controller was slow for more than ``max_lag_s`` of wall time)
re-anchors the clock instead of running a burst faster than X to catch up. ``max`` never
sleeps. Physics never reads the wall clock, so pacing cannot change a trajectory.

Lockstep means a machine that cannot keep up slows the simulation down rather than dropping
steps (as PX4's lockstep SITL does). That is said, not silent (``Pacer.keeping_up``): when the
sim clock ran at less than ``SLOW_SHARE`` of the asked speed over ``SLOW_WINDOW_S`` of wall time,
the loop gets a line to print and to send as a STATUSTEXT, again every ``SLOW_REPEAT_S`` while
it stays behind, and once when it is back.

A simulator that falls behind while it holds a real-time policy (the launchers give a paced
vehicle pair ``SCHED_FIFO``, ``mavreact.launcher.realtime``) gives it up (``leave_realtime``): a
process of that policy that never sleeps would keep its CPU from every ordinary process but for
the kernel's throttling, and behind real time it no longer sleeps.
"""
from __future__ import annotations

import math
import os

MAX_LAG_S = 0.25
MIN_SPEED, MAX_SPEED = 0.01, 1000.0  # --speed X: a hundredth of real time to a thousand times it (or max)
SLOW_WINDOW_S = 5.0  # wall seconds over which the achieved speed is judged
SLOW_SHARE = 0.9  # below this share of the asked speed the machine is not keeping up
SLOW_REPEAT_S = 60.0  # wall seconds between two reports while it stays behind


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


def leave_realtime() -> bool:
    """Put this thread back to the ordinary policy if it holds a real-time one; True if it did."""
    try:
        if os.sched_getscheduler(0) & ~os.SCHED_RESET_ON_FORK not in (os.SCHED_FIFO, os.SCHED_RR):
            return False
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except (AttributeError, OSError):
        return False
    return True


def format_speed(speed: float | None) -> str:
    return "max" if speed is None else f"{speed:g}"


class Pacer:
    """Tells the loop how long to wait before presenting sim time ``sim_s`` (both clocks in s)."""

    def __init__(self, speed: float | None, max_lag_s: float = MAX_LAG_S) -> None:
        self.speed = speed
        self.max_lag_s = max_lag_s
        self.sim0_s = 0.0
        self.wall0_s = 0.0
        # the keeping-up watch: its window's start (not moved by a lag re-anchor), and whether
        # (and when) it last said the loop was behind
        self._window = (0.0, 0.0)
        self.behind = False
        self._said_wall_s = -math.inf

    def anchor(self, sim_s: float, wall_s: float) -> None:
        """Start pacing from here (on start, on every new controller connection, after a hold)."""
        self.sim0_s, self.wall0_s = sim_s, wall_s
        self._window = (sim_s, wall_s)

    def keeping_up(self, sim_s: float, wall_s: float) -> str | None:
        """Called with each state's sim time and the wall time it is presented at: a line when
        the loop fell behind its speed over the last window (again every ``SLOW_REPEAT_S``), and
        when it is back; None otherwise (and always at ``max``)."""
        speed = self.speed
        sim_w, wall_w = self._window
        elapsed = wall_s - wall_w
        if speed is None or elapsed < SLOW_WINDOW_S:
            return None
        self._window = (sim_s, wall_s)
        achieved = (sim_s - sim_w) / elapsed
        if achieved < SLOW_SHARE * speed:
            if self.behind and wall_s - self._said_wall_s < SLOW_REPEAT_S:
                return None
            self.behind, self._said_wall_s = True, wall_s
            return f"sim at {achieved:.2f}x real time, asked {speed:g}x"  # a STATUSTEXT: <= 50 characters
        if self.behind:
            self.behind = False
            return f"sim back to {speed:g}x real time"
        return None

    def delay_s(self, sim_s: float, wall_s: float) -> float:
        """Seconds to sleep before presenting ``sim_s`` at wall time ``wall_s`` (0 if behind)."""
        if self.speed is None:
            return 0.0
        due_s = self.wall0_s + (sim_s - self.sim0_s) / self.speed
        delay = due_s - wall_s
        if delay < -self.max_lag_s:  # re-anchored; the keeping-up window goes on
            self.sim0_s, self.wall0_s = sim_s, wall_s
            return 0.0
        return delay if delay > 0.0 else 0.0
