"""Bounded busy-polling of a socket: it returns what arrived, gives up after its budget, and
is allowed only when the process may run on more than one CPU."""
from __future__ import annotations

import os
import socket
import threading
import time

import pytest

from sitl.busypoll import BusyPoll, may_spin


@pytest.fixture
def pair():
    a, b = socket.socketpair()
    yield a, b
    a.close()
    b.close()


def test_that_data_already_there_is_returned_at_once(pair):
    a, b = pair
    b.sendall(b"state")
    poll = BusyPoll(budget_s=0.05)
    assert poll.recv(a) == b"state"
    assert (poll.hits, poll.misses) == (1, 0)


def test_that_data_arriving_during_the_spin_is_caught(pair):
    a, b = pair
    timer = threading.Timer(0.005, b.sendall, args=(b"late",))
    timer.start()
    try:
        assert BusyPoll(budget_s=2.0).recv(a) == b"late"
    finally:
        timer.join()


def test_that_it_gives_up_after_its_budget_and_leaves_the_socket_blocking(pair):
    a, _ = pair
    poll = BusyPoll(budget_s=0.02)
    t0 = time.perf_counter()
    assert poll.recv(a) is None
    waited = time.perf_counter() - t0
    assert 0.02 <= waited < 1.0
    assert poll.misses == 1
    assert a.gettimeout() is None  # MSG_DONTWAIT per call: the socket's own mode is untouched


def test_that_a_closed_peer_reads_as_end_of_file(pair):
    a, b = pair
    b.close()
    assert BusyPoll(budget_s=0.05).recv(a) == b""


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="needs two CPUs")
def test_that_spinning_is_refused_once_the_process_is_pinned_to_one_cpu():
    before = os.sched_getaffinity(0)
    poll = BusyPoll(clock=iter([0.0, 0.5, 2.0, 2.1]).__next__)  # construction, then two checks
    try:
        assert may_spin() and poll.allowed
        os.sched_setaffinity(0, {min(before)})
        assert not may_spin()
        assert not poll.allowed  # re-read after AFFINITY_CHECK_S: a launcher may pin us late
    finally:
        os.sched_setaffinity(0, before)


def test_that_settle_gc_freezes_start_up_objects_and_raises_only_the_young_threshold():
    import gc

    from sitl.busypoll import GC_YOUNG_THRESHOLD, settle_gc
    before = gc.get_threshold()
    try:
        settle_gc()
        assert gc.get_freeze_count() > 0
        assert gc.get_threshold() == (GC_YOUNG_THRESHOLD, before[1], before[2])
        assert gc.isenabled()  # cycles are still collected, only less often
    finally:
        gc.unfreeze()
        gc.set_threshold(*before)
