"""Instances reserved machine-wide (``mavreact.instances``): another process's lock or a port in
use keeps an instance out of a reservation; a closed reservation frees it."""
from __future__ import annotations

import socket
import subprocess
import sys

from conftest import REPO

from mavreact.contract import gcs_port
from mavreact.instances import reserve, reserve_cpu, try_lock


def hold_in_another_process(instance: int) -> subprocess.Popen:
    p = subprocess.Popen([sys.executable, "-c", f"from mavreact.instances import try_lock\nf = try_lock({instance})\n"
                          "print('held' if f else 'taken', flush=True)\nimport sys; sys.stdin.read()"],
                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=REPO)
    assert p.stdout.readline().strip() == "held"
    return p


def test_that_another_process_lock_keeps_the_instance_out():
    with reserve(1, 3000, 3200) as mine:
        i = mine.first
    holder = hold_in_another_process(i)
    try:
        assert try_lock(i) is None
        with reserve(1, i - 1, i + 1, tries=50) as r:
            assert r.first == i - 1
    finally:
        holder.stdin.close()
        holder.wait(timeout=10)
    again = try_lock(i)  # the holder's exit dropped its lock
    assert again is not None
    again.close()


def test_that_a_port_in_use_keeps_the_instance_out():
    with reserve(1, 3200, 3400) as r:
        i = r.first
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("0.0.0.0", gcs_port(i)))
    try:
        with reserve(1, i, i + 2, tries=50) as r:
            assert r.first == i + 1
    finally:
        s.close()


def test_that_a_block_is_reserved_whole_and_released():
    with reserve(3, 3400, 3600, ok=lambda i: i % 10 < 5) as r:
        block = range(r.first, r.first + 3)
        assert all(i % 10 < 5 for i in block)
        assert all(try_lock(i) is None for i in block)  # held, even against another open in this process
    for i in block:
        f = try_lock(i)
        assert f is not None
        f.close()


def test_that_a_cpu_is_taken_by_one_flight_at_a_time():
    import os

    taken = reserve_cpu()
    if taken is None:  # every CPU is held by flights running on this machine now
        assert all(try_lock(f"cpu-{c}") is None for c in os.sched_getaffinity(0))
        return
    cpu, lock = taken
    try:
        assert cpu in os.sched_getaffinity(0)
        assert try_lock(f"cpu-{cpu}") is None
        other = reserve_cpu()
        assert other is None or other[0] != cpu
        if other is not None:
            other[1].close()
    finally:
        lock.close()
