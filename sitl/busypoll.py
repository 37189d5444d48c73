"""Busy-polling a socket for the lockstep peer's reply, when that pays.

In lockstep the two processes take turns: each sends, then waits for the other's answer. A
process that blocks in ``recv``/``select`` is put to sleep and must be woken when the answer
lands; on this kind of machine (a VM with two vCPUs) waking a process on an idle CPU costs
20-60 µs, more than either side's work. Spinning on a non-blocking ``recv`` for a bounded time
instead catches an answer that comes within that time without any wake-up (a bare loopback
round trip falls from about 67 µs to 10 µs here).

It only pays when the peer runs at the same time on another CPU and answers quickly, so the
callers spin only at ``--speed max`` (the simulator) or while answers have been coming quickly
(the controller), and only when this process may run on more than one CPU: two processes
pinned to one CPU must never spin (the spinner would hold the CPU its peer needs).

Part of sitl's client API (``sitl.CLIENT_API``): both ends of the sim link wait with it.
"""
from __future__ import annotations

import gc
import os
import socket
import time

SPIN_BUDGET_S = 200e-6  # the longest spin before falling back to a blocking wait
AFFINITY_CHECK_S = 1.0  # how often (wall) to re-read the CPU affinity (a launcher may pin us later)
GC_YOUNG_THRESHOLD = 20000  # allocations between young-generation collections (CPython's default: 700)


def settle_gc() -> None:
    """Before a lockstep loop: move what start-up made out of the collector's way
    (``gc.freeze``) and collect the young generation less often. The loop makes only
    short-lived tuples and floats, and every collection it triggers lands inside an exchange."""
    gc.collect()
    gc.freeze()
    _, mid, old = gc.get_threshold()
    gc.set_threshold(GC_YOUNG_THRESHOLD, mid, old)


def may_spin() -> bool:
    """True when this process may run on more than one CPU (so its peer can run beside it)."""
    try:
        return len(os.sched_getaffinity(0)) > 1
    except (AttributeError, OSError):  # pragma: no cover - platforms without affinity
        return (os.cpu_count() or 1) > 1


class BusyPoll:
    """Bounded spinning on ``recv(MSG_DONTWAIT)``; re-reads the CPU affinity now and then."""

    def __init__(self, budget_s: float = SPIN_BUDGET_S, clock=time.perf_counter) -> None:
        self.budget_s = budget_s
        self.clock = clock
        self._allowed = may_spin()
        self._next_check = clock() + AFFINITY_CHECK_S
        self.hits = 0  # spins that caught data
        self.misses = 0  # spins that gave up

    @property
    def allowed(self) -> bool:
        now = self.clock()
        if now >= self._next_check:
            self._next_check = now + AFFINITY_CHECK_S
            self._allowed = may_spin()
        return self._allowed

    def recv(self, sock: socket.socket, nbytes: int = 65536) -> bytes | None:
        """What ``sock`` received within the budget (b"" on EOF), or None if nothing came.

        Errors other than "nothing yet" propagate as they would from ``recv``."""
        recv, clock, flag = sock.recv, self.clock, socket.MSG_DONTWAIT
        deadline = clock() + self.budget_s
        while True:
            try:
                data = recv(nbytes, flag)
            except (BlockingIOError, InterruptedError):
                if clock() >= deadline:
                    self.misses += 1
                    return None
                continue
            self.hits += 1
            return data
