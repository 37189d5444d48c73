"""Pure figures of the fleet benchmark (``mavreact bench bus``): late control steps, CPU shares.

A control step is *late* when the state it answers reaches the controller more than one
exchange period after the simulator's real-time schedule. The schedule is the one the
simulator's pacer keeps (``sitl.pacing``): ``anchor + k * period``, re-anchored after a stall
longer than ``MAX_LAG_S`` (it then does not race to catch up). So a stall counts the steps it
delayed or skipped, not every step after it. Steps that never happened in the window (the
sim ran slower than real time) count as late too.
"""
from __future__ import annotations

import math
import os
import statistics
from collections.abc import Sequence
from pathlib import Path

EXCHANGE_HZ = 250.0  # the fleet's sim exchange rate (sitl --rate default)
LATE_LIMIT = 0.01  # a fleet runs in real time while at most 1 % of its control steps come late

MAX_LAG_S = 0.25  # sitl.pacing.MAX_LAG_S: beyond this lag the simulator re-anchors its clock


def late_steps(arrivals_s: Sequence[float], period_s: float, max_lag_s: float = MAX_LAG_S) -> int:
    """How many of the consecutive steps arriving at ``arrivals_s`` (wall s, step k at index k)
    came more than ``period_s`` behind the real-time schedule (see the module doc)."""
    late = 0
    anchor = math.inf
    segment: list[float] = []  # offsets t_k - k * period since the last re-anchor

    def close(offsets: list[float], floor: float) -> int:
        return sum(1 for off in offsets if off - floor > period_s)

    for k, t in enumerate(arrivals_s):
        offset = t - k * period_s
        if segment and offset - anchor > max_lag_s:  # the simulator re-anchored here
            late += close(segment, anchor) + 1  # this step itself came a whole stall late
            segment, anchor = [], math.inf
            continue
        segment.append(offset)
        anchor = min(anchor, offset)
    return late + close(segment, anchor)


def late_fraction(arrivals_s: Sequence[float], start_s: float, end_s: float, exchange_hz: float,
                  max_lag_s: float = MAX_LAG_S) -> float:
    """Share of the control steps due in the wall window [``start_s``, ``end_s``] that were late
    or never happened (1.0 if none arrived)."""
    period = 1.0 / exchange_hz
    inside = [t for t in arrivals_s if start_s <= t <= end_s]
    expected = int((end_s - start_s) * exchange_hz)
    if not inside or expected <= 0:
        return 1.0
    missing = max(0, expected - len(inside))
    return min(1.0, (late_steps(inside, period, max_lag_s) + missing) / expected)


def cpu_s(pid: int) -> float:
    """User + system CPU seconds of process ``pid`` so far (Linux ``/proc``; 0 if unknown)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return 0.0


def machine_cpu_s() -> tuple[float, float]:
    """CPU seconds every process of the machine has used (its own, and that of its children it
    has reaped: so a process that ran and ended in between still counts, once), and the time
    the hypervisor ran something else on our virtual CPUs (steal: a stall no process here
    causes); 0 for what is unknown.

    The busy time is summed over ``/proc/PID/stat``, not read from ``/proc/stat``: this
    machine's ``/proc/stat`` at times counts more user ticks than its processes and the wall
    clock allow (a 1 s sample of 2 cores has shown 2.0 s busy beside 1.2 s idle, with 0.9 s
    used by all its processes)."""
    hz = os.sysconf("SC_CLK_TCK")
    ticks = 0
    for entry in os.scandir("/proc"):
        if entry.name.isdigit():
            try:
                fields = Path(entry.path, "stat").read_text().rsplit(")", 1)[1].split()
                ticks += int(fields[11]) + int(fields[12]) + int(fields[13]) + int(fields[14])
            except (OSError, IndexError, ValueError):
                continue
    try:
        steal = int(Path("/proc/stat").read_text().split("\n", 1)[0].split()[8])
    except (OSError, IndexError, ValueError):
        steal = 0
    return ticks / hz, steal / hz


def cpu_bound(cpus: int, per_vehicle_pct: float) -> int:
    """Vehicles whose CPU (``per_vehicle_pct`` % of one core each, their share of the router
    and dashboard included) fits in ``cpus`` cores: the most an otherwise idle machine could fly,
    before scheduling latency is counted."""
    if per_vehicle_pct <= 0:
        return 0
    return int(cpus * 100.0 // per_vehicle_pct)


def median(values: Sequence[float]) -> float:
    return statistics.median(values) if values else math.nan
