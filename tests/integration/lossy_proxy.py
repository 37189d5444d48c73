"""A lossy UDP proxy on loopback for tests: drops, duplicates and reorders datagrams, seeded.

``LossyProxy(vehicle_port, drop=0.2, duplicate=0.1, reorder=0.05, seed=1)`` listens on
``proxy.port``; the first sender it hears is the ground side, the vehicle is ``vehicle_port``.
Each datagram, either way, is dropped with probability ``drop``, else sent, sent twice with
``duplicate``, or held back and sent after the next one with ``reorder``. A thread forwards
until ``close()``; real sockets, real loss, reproducible by the seed.
"""
from __future__ import annotations

import random
import select
import socket
import threading


class LossyProxy:
    def __init__(self, vehicle_port: int, drop: float = 0.2, duplicate: float = 0.1, reorder: float = 0.05,
                 seed: int = 1) -> None:
        self.vehicle = ("127.0.0.1", vehicle_port)
        self.drop, self.duplicate, self.reorder = drop, duplicate, reorder
        self.rng = random.Random(seed)
        self.ground_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # the ground tools talk to this
        self.ground_sock.bind(("127.0.0.1", 0))
        self.vehicle_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # this talks to the vehicle
        self.vehicle_sock.bind(("127.0.0.1", 0))
        self.port = self.ground_sock.getsockname()[1]
        self.ground = None
        self.counts = {"passed": 0, "dropped": 0, "duplicated": 0, "reordered": 0}
        self._held = {}
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _forward(self, sock, data: bytes, dest, way: str) -> None:
        r = self.rng.random()
        if r < self.drop:
            self.counts["dropped"] += 1
            return
        held = self._held.pop(way, None)
        if r < self.drop + self.reorder and held is None:
            self._held[way] = data  # goes after the next datagram of this direction
            self.counts["reordered"] += 1
            return
        copies = 2 if self.rng.random() < self.duplicate else 1
        self.counts["duplicated"] += copies - 1
        for _ in range(copies):
            sock.sendto(data, dest)
        if held is not None:
            sock.sendto(held, dest)
        self.counts["passed"] += 1

    def _run(self) -> None:
        while not self._stop:
            try:
                ready, _, _ = select.select([self.ground_sock, self.vehicle_sock], [], [], 0.05)
            except (OSError, ValueError):
                return
            for sock in ready:
                try:
                    data, addr = sock.recvfrom(65535)
                except OSError:
                    continue
                if sock is self.ground_sock:
                    self.ground = addr
                    self._forward(self.vehicle_sock, data, self.vehicle, "up")
                elif self.ground is not None:
                    self._forward(self.ground_sock, data, self.ground, "down")

    def close(self) -> None:
        self._stop = True
        self._thread.join(2)
        self.ground_sock.close()
        self.vehicle_sock.close()
