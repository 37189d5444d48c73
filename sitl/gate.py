"""The sim-time gate: the simulator holds before a given sim time until it is told to go on, so
that a ground station can act on the vehicle at a sim time that does not depend on the wall
clock (``mavreact fly`` at ``--speed max``: its parameters, the arm and the mission start, its
injected faults; see docs/campaigns.md, "Same spec, same results").

Commands (text datagrams on the fixture's UDP port, ``sitl.rig``: 127.0.0.1:4560+I, the first
word ``gate``; the answer goes back to the sender):

- ``gate hold T``: hold before sending the first state whose sim time is >= T seconds. The
  answer comes when the simulator is held: ``held t=S`` (S: the sim time of the state it holds,
  in seconds, six decimals). A T already passed holds at the next state (S says where).
- ``gate run T``: while held, go on and hold again at T (one answer, ``held t=S``, at T).
- ``gate go``: go on for good (``ok free``); ``gate status``: ``held t=S``, ``running to T`` or
  ``free``.

``sitl --hold-at T`` sets the first hold from the start (so nothing can slip past it). The commands
are answered from the simulator's start, before any controller connects. While it
holds, the simulator sends no state, answers the controller's commands as ever (a motor failure
sent during a hold acts on the first state after it), and sends a HEARTBEAT on the sim link
every ``HELD_HEARTBEAT_S`` of wall time: the controller counts it as the simulator being alive,
so a held simulator is not taken for a lost one (``SIM_LOSS_S``), while a killed one still is.
"""
from __future__ import annotations

import math

HELD_HEARTBEAT_S = 0.15  # wall seconds between the heartbeats of a held simulator


class Gate:
    """Where the simulator holds next (``hold_us``, None: nowhere), whether it holds now, and
    who waits for the ``held`` answer."""

    def __init__(self, hold_at_s: float | None = None) -> None:
        self.hold_us: int | None = None if hold_at_s is None else to_usec(hold_at_s)
        self.held = False
        self.held_usec = 0
        self.waiter = None  # the address the next ``held`` answer goes to

    def due(self, time_usec: int) -> bool:
        """Must the state at ``time_usec`` wait (the loop then holds: ``hold``)?"""
        hold = self.hold_us
        return hold is not None and time_usec >= hold

    def hold(self, time_usec: int) -> str:
        """The simulator holds now, before the state at ``time_usec``; the ``held`` answer."""
        self.held, self.held_usec, self.hold_us = True, time_usec, None
        return held_text(time_usec)

    def command(self, words: list[str], time_usec: int, addr) -> str | None:
        """One ``gate ...`` command (``words`` after ``gate``); its answer now, or None when the
        answer comes at the next hold (to ``addr``)."""
        verb, args = (words[0].lower(), words[1:]) if words else ("", [])
        if verb in ("hold", "run") and len(args) == 1:
            try:
                t_s = float(args[0])
            except ValueError:
                t_s = math.nan
            if not (math.isfinite(t_s) and t_s >= 0.0):
                return f"error: gate {verb}: a sim time in seconds >= 0 expected, got {args[0]!r}"
            if verb == "run" and not self.held:
                return "error: gate run: not held (gate hold T first)"
            self.hold_us = to_usec(t_s)
            self.waiter = addr
            if self.held and self.hold_us <= self.held_usec:  # held there already: stay
                self.hold_us = None
                return held_text(self.held_usec)
            self.held = False
            return None
        if verb == "go" and not args:
            self.held, self.hold_us, self.waiter = False, None, None
            return "ok free"
        if verb == "status" and not args:
            if self.held:
                return held_text(self.held_usec)
            if self.hold_us is not None:
                return f"running to {self.hold_us / 1e6:.6f}"
            return "free"
        return f"error: unknown command {' '.join(['gate', *words])!r} (gate hold T | gate run T | gate go | gate status)"


def to_usec(t_s: float) -> int:
    return int(round(t_s * 1e6))


def held_text(time_usec: int) -> str:
    return f"held t={time_usec / 1e6:.6f}"


def parse_held(reply: str) -> float | None:
    """The sim time (s) of a ``held t=S`` answer, or None for any other answer."""
    if not reply.startswith("held t="):
        return None
    try:
        return float(reply[len("held t="):])
    except ValueError:
        return None
