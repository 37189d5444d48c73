"""Vehicle instances reserved machine-wide: concurrent flights on one machine never share a port.

An instance ``i`` owns the contract ports of ARCHITECTURE.md (TCP 4560+i, UDP 18570+i,
14580+i and the API peer 14540+i). A port probe alone races: two processes can both find ``i``
free before either binds it. :func:`reserve` takes an exclusive ``flock`` on
``$TMPDIR/mavreact-instances/<i>.lock`` (held until :meth:`Reservation.release` or the process's
exit, whichever is first: the kernel drops the lock of a killed process), then checks that the
ports are free. Every process of mavreact that picks instances for itself (a campaign's runs,
the test suite's fixtures) reserves them here, so they exclude each other.
"""
from __future__ import annotations

import os
import random
import socket
import time
from dataclasses import dataclass, field
from pathlib import Path

from mavreact.contract import api_peer_port, api_port, gcs_port, sim_port

LOCK_DIR_NAME = "mavreact-instances"


def lock_dir() -> Path:
    return Path(os.environ.get("TMPDIR", "/tmp")) / LOCK_DIR_NAME


def port_free(port: int, kind: int) -> bool:
    """Nothing on this machine is bound to ``port`` (TCP with ``SO_REUSEADDR``: a closed
    connection's TIME_WAIT does not count)."""
    s = socket.socket(socket.AF_INET, kind)
    try:
        if kind == socket.SOCK_STREAM:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind(("127.0.0.1" if kind == socket.SOCK_STREAM else "0.0.0.0", port))
        return True
    except OSError:
        return False
    finally:
        s.close()


def ports_free(instance: int) -> bool:
    """The four contract ports of ``instance`` are free."""
    return (port_free(sim_port(instance), socket.SOCK_STREAM) and port_free(gcs_port(instance), socket.SOCK_DGRAM)
            and port_free(api_port(instance), socket.SOCK_DGRAM)
            and port_free(api_peer_port(instance), socket.SOCK_DGRAM))


@dataclass
class Reservation:
    """Instances ``first .. first + count - 1``, locked for this process until released."""

    first: int
    count: int
    _files: list = field(default_factory=list, repr=False)

    def release(self) -> None:
        files, self._files = self._files, []
        for f in files:
            f.close()  # closing the file drops its lock

    def __enter__(self) -> Reservation:
        return self

    def __exit__(self, *_exc) -> None:
        self.release()


def try_lock(instance: int | str):
    """The open, exclusively locked lock file of ``instance`` (or of another name), or None when
    another process holds it."""
    import fcntl

    d = lock_dir()
    d.mkdir(parents=True, exist_ok=True)
    f = open(d / f"{instance}.lock", "w")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        return None
    return f


def reserve(count: int = 1, low: int = 20, high: int = 250, tries: int = 500,
            ok=lambda i: True) -> Reservation:
    """A block of ``count`` instances in ``[low, high)``, each locked and with its ports free.

    ``ok(i)``: a further condition on each instance of the block (a caller's own range rule).
    :raises RuntimeError: no such block after ``tries`` random picks.
    """
    rng = random.Random(os.getpid() ^ time.monotonic_ns())
    for _ in range(tries):
        first = rng.randrange(low, high - count + 1)
        block = range(first, first + count)
        if not all(ok(i) for i in block):
            continue
        files = []
        for i in block:
            f = try_lock(i)
            if f is None or not ports_free(i):
                if f is not None:
                    f.close()
                break
            files.append(f)
        else:
            return Reservation(first, count, files)
        for f in files:
            f.close()
    raise RuntimeError(f"no free block of {count} vehicle instance(s) in [{low}, {high}) (ports or locks taken)")


def reserve_cpu():
    """(cpu, its locked file) for a CPU of this process's affinity no other flight of the machine
    has taken (``cpu-<n>.lock`` beside the instance locks), or None when all are taken. A
    campaign's run pins its lockstep pair there: the pair then blocks in turn on one CPU
    (``sitl.busypoll`` never spins on one CPU) instead of spinning against the other runs."""
    try:
        cpus = sorted(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return None
    for cpu in cpus:
        f = try_lock(f"cpu-{cpu}")
        if f is not None:
            return cpu, f
    return None
