"""Plug-in vehicle services: each a small object built from the ``VehicleContext``, with any of

- ``messages``: {MAVLink message type: fn(ctx, inbound)}, ground messages it handles,
- ``commands``: {MAV_CMD: fn(ctx, cmd, link) -> (MavResult, reason)}, commands it handles
  (both declared to the vehicle's registry, ``mavreact.vehicle.link.registry``, which refuses a
  message or command the core or another service already handles),
- ``on_state(state, vehicle)``: called after each control step (sim time; keep it cheap),
- ``tick(now_wall_s)``: called with the telemetry timers (wall time),
- ``close()``: at exit.

``Services`` collects them; a failing service is reported on stderr and never takes the
autopilot down.
"""
from __future__ import annotations

import logging

log = logging.getLogger(__name__)  # the CLI decides where it goes and how much (-v, -q)


class Services:
    def __init__(self, registry, services=()) -> None:
        self.registry = registry  # link.registry.Registry: where their messages and commands go
        self.items = []
        self._on_state = []
        self._tick = []
        for s in services:
            self.add(s)

    def add(self, service) -> None:
        self.registry.declare(type(service).__name__, getattr(service, "messages", None),
                              getattr(service, "commands", None))
        self.items.append(service)
        if hasattr(service, "on_state"):
            self._on_state.append(service.on_state)
        if hasattr(service, "tick"):
            self._tick.append(service.tick)

    def find(self, cls):
        """The first service of type ``cls``, or None."""
        return next((s for s in self.items if isinstance(s, cls)), None)

    def on_state(self, state, vehicle) -> None:
        for fn in self._on_state:
            try:
                fn(state, vehicle)
            except Exception as exc:  # a service bug must not stop the control loop
                self._failed(fn, exc)

    def tick(self, now: float) -> None:
        for fn in self._tick:
            try:
                fn(now)
            except Exception as exc:
                self._failed(fn, exc)

    def close(self) -> None:
        for s in self.items:
            close = getattr(s, "close", None)
            if close is not None:
                try:
                    close()
                except Exception as exc:
                    self._failed(close, exc)

    @staticmethod
    def _failed(fn, exc) -> None:
        owner = getattr(fn, "__self__", None)
        name = type(owner).__name__ if owner is not None else getattr(fn, "__name__", "service")
        log.warning("%s failed: %r", name, exc)
