"""CONDITION_DELAY (112) and CONDITION_DISTANCE (114): gates that hold the DO items after them
while the vehicle flies on. Pure.

PX4 does not fly either (its mission feasibility check refuses both), so they follow
ArduPilot's meaning (``AP_Mission``: a condition command delays the DO commands that follow
it, the navigation goes on) in this vehicle's order of items, where the DO items between two
waypoints run when the first is reached:

- ``CONDITION_DELAY`` param1 s: the DO items right after it run param1 s after the mission
  reaches the condition (counted from when the gate before it, if any, has opened);
- ``CONDITION_DISTANCE`` param1 m: they run once the vehicle is within param1 m (horizontal,
  as ArduCopter's ``wp_distance``) of the next waypoint, and at the latest when that waypoint
  is reached.

The held items are the DO items that take no flight time and change no sequence (camera,
gimbal, ROI, servo, relay, speed, home, ...: ``deferrable``), up to the next navigation,
condition or sequencing item; the mission flies on from there at once. Gates open in order;
what is still held when the mission ends (or hands over to Return mode at a return item) runs
then; moving the mission on (a new current item) drops them, as ArduPilot drops the DO
commands of the leg it leaves.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from .items import MissionItem


@dataclass
class Gate:
    """The DO ``items`` held by the condition item ``seq``: until ``delay_s`` after it became
    the first gate waiting (``since_s``), or until within ``distance_m`` of ``target_ne_m``
    (the waypoint ``target_seq``, which also opens it when reached)."""

    seq: int
    items: tuple[MissionItem, ...]
    delay_s: float | None = None
    distance_m: float | None = None
    target_ne_m: tuple[float, float] | None = None
    target_seq: int | None = None
    since_s: float | None = None
    target_reached: bool = field(default=False)

    def is_open(self, t_s: float, pos_ned_m) -> bool:
        if self.since_s is None:
            self.since_s = t_s
        if self.delay_s is not None:
            return t_s - self.since_s >= self.delay_s
        if self.target_reached or self.target_ne_m is None:
            return True
        return math.hypot(pos_ned_m[0] - self.target_ne_m[0], pos_ned_m[1] - self.target_ne_m[1]) <= self.distance_m


class Gates:
    """The gates waiting, first in first out."""

    def __init__(self) -> None:
        self.waiting: list[Gate] = []

    def add(self, gate: Gate) -> None:
        self.waiting.append(gate)

    def reached(self, seq: int) -> None:
        """Waypoint ``seq`` is reached: the distance gates measured against it open."""
        for gate in self.waiting:
            if gate.target_seq == seq:
                gate.target_reached = True

    def take_open(self, t_s: float, pos_ned_m) -> list[Gate]:
        """The gates that open now, in order (a gate waits for the ones before it)."""
        out = []
        while self.waiting and self.waiting[0].is_open(t_s, pos_ned_m):
            out.append(self.waiting.pop(0))
        return out

    def take_all(self) -> list[Gate]:
        out, self.waiting = self.waiting, []
        return out

    def clear(self) -> None:
        self.waiting = []
