"""fly's end of the simulator's sim-time gate (``sitl.gate``): at ``--speed max`` what changes
the flight happens while the simulator holds at a fixed sim time, so it takes effect at that
sim time whatever the machine's load (docs/campaigns.md, "Same spec, same results").

The schedule (``Flight`` in ``orchestrator``): the simulator starts with a hold at
``FIRST_HOLD_S`` (``sitl --hold-at``); there fly waits for the vehicle (heartbeat and position),
sets the ``--param``s, uploads the mission, starts it and arms. While the pre-arm checks refuse
(the EKF aligning, its GPS checks), the simulator runs on to the next multiple of ``QUANTUM_S``
and the arm is asked again there: the answer is the vehicle's ACK, which depends only on the
state at that hold. Each ``--fault`` is injected at a hold at its exact sim time (the arm's hold
plus its AT_S). Then the simulator runs free. Every decision taken at a hold rests on a
synchronous answer (COMMAND_ACK, PARAM_VALUE, the mission protocol), never on which telemetry
happened to arrive.
"""
from __future__ import annotations

import math
import socket

from sitl.gate import parse_held

FIRST_HOLD_S = 2.0  # the first hold (sim s): the EKF has aligned and given a position by then
QUANTUM_S = 0.5  # holds after the first: multiples of this (sim s)


def next_quantum(t_s: float) -> float:
    """The first multiple of ``QUANTUM_S`` after ``t_s`` (by more than a microsecond)."""
    return (math.floor(t_s / QUANTUM_S + 1e-6) + 1) * QUANTUM_S


class GateClient:
    """A UDP socket to one simulator's gate; requests go out, answers are polled (``reply``)."""

    def __init__(self, host: str, port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.connect((host, port))
        self.sock.setblocking(False)
        self.held_s: float | None = None  # the sim time it holds at, from its last answer
        self.pending = False  # a hold asked for, not yet answered

    def send(self, text: str) -> None:
        self.sock.send(text.encode())

    def run_to(self, t_s: float) -> None:
        """Let it go on to a hold at ``t_s`` (its answer: ``poll``)."""
        self.held_s, self.pending = None, True
        self.send(f"gate run {t_s:.6f}")

    def go(self) -> None:
        self.held_s, self.pending = None, False
        self.send("gate go")

    def poll(self) -> float | None:
        """The sim time it now holds at when a ``held`` answer has come, else None."""
        while True:
            try:
                data = self.sock.recv(512)
            except (BlockingIOError, InterruptedError):
                return self.held_s
            except OSError:  # the simulator's port closed (it exited): the process check says so
                return self.held_s
            t = parse_held(data.decode("utf-8", "replace"))
            if t is not None:
                self.held_s, self.pending = t, False

    def close(self) -> None:
        self.sock.close()
