"""mavreact.launcher: which vehicle pairs may hold the real-time policy."""
from __future__ import annotations

import pytest

from mavreact.launcher import realtime_pacing


@pytest.mark.parametrize("speed, paced", [("1", True), ("0.5", True), ("0.01", True), ("1.5", False),
                                          ("10", False), ("max", False)])
def test_only_a_pair_at_real_time_or_slower_is_paced(speed, paced):
    """Faster than real time a pair may never sleep, at max it never does: no SCHED_FIFO then."""
    assert realtime_pacing(speed) is paced
