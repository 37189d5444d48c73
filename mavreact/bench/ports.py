"""Free vehicle instances for the benchmarks: every contract port of a block of instances
unused on loopback (docs/architecture.md: sim TCP 4560+i, GCS UDP 18570+i, API UDP 14580+i)."""
from __future__ import annotations

import os
import random
import socket
import time

from mavreact.contract import API_PORT_BASE, GCS_PORT_BASE, SIM_PORT_BASE

PORTS = ((SIM_PORT_BASE, socket.SOCK_STREAM), (GCS_PORT_BASE, socket.SOCK_DGRAM), (API_PORT_BASE, socket.SOCK_DGRAM))


def port_free(port: int, kind: int) -> bool:
    """Can ``port`` (TCP or UDP by ``kind``) be bound on 127.0.0.1 now?"""
    s = socket.socket(socket.AF_INET, kind)
    try:
        s.bind(("127.0.0.1", port))
        return True
    except OSError:
        return False
    finally:
        s.close()


def instance_free(i: int) -> bool:
    return all(port_free(base + i, kind) for base, kind in PORTS)


def free_instances(count: int = 1, lo: int = 2000, hi: int = 3000) -> int:
    """A random first instance in [lo, hi) with instances i..i+count-1 all free."""
    rng = random.Random(os.getpid() ^ time.monotonic_ns())
    for _ in range(500):
        i = rng.randrange(lo, hi - count)
        if all(instance_free(j) for j in range(i, i + count)):
            return i
    raise RuntimeError(f"no free block of {count} vehicle instance(s) in [{lo}, {hi})")
