"""One registry for what the ground link handles: MAVLink message name -> handler, MAV_CMD -> handler.

Each module declares, beside its code, what it handles:

- ``MESSAGES = {"MESSAGE_NAME": handler}``, a handler being ``handler(ctx, inbound) -> None``,
- ``COMMANDS = {MAV_CMD_...: handler}``, a handler being ``handler(ctx, cmd, inbound) -> (MavResult, reason)``
  (``cmd`` a ``commands.Command``; ``inbound`` None for a mission's DO item, which has no one to
  answer); a handler that sent its own COMMAND_ACK returns ``ANSWERED``.

The modules in ``MODULES`` make the core (``core()``); a vehicle's on-board services (objects,
built per vehicle) declare ``messages`` / ``commands`` attributes of the same shape, added by
``Registry.declare``. A name declared twice raises ``DuplicateHandler`` (at import for the core,
when the service is added otherwise): nothing is silently replaced.

``ctx`` is the vehicle's ``mavreact.vehicle.context.VehicleContext`` (send, answer, status text,
the write gate, the reject counter and the vehicle facts a handler needs); ``inbound`` an
``Inbound``: the message, the link it came on, its sender's address and its signing verdict.
"""
from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from mavreact.protocol.signing import Verdict

# the modules that declare MESSAGES / COMMANDS, in the order of their declarations
MODULES = (
    "mavreact.vehicle.link.handlers",
    "mavreact.vehicle.link.commands",
    "mavreact.vehicle.navigator.offboard_setpoints",
    "mavreact.vehicle.navigator.follow",
    "mavreact.vehicle.navigator.manual",
    "mavreact.vehicle.navigator.orbit",
    "mavreact.vehicle.simlink.faults",
    "mavreact.vehicle.payload.gcs_handlers",
    "mavreact.vehicle.payload.commands",
)

ANSWERED = None  # a command handler's return: it sent its own COMMAND_ACK


@dataclass(frozen=True, slots=True)
class Inbound:
    """One message from the ground: the message, its link, its sender's address (UDP; None on
    links with one peer) and its signing verdict (None: signing is off)."""
    msg: Any
    link: Any
    address: tuple[str, int] | None = None
    verdict: Verdict | None = None

    @property
    def name(self) -> str:
        return self.msg.get_type()


class DuplicateHandler(ValueError):
    """A message or command declared by two owners."""


@dataclass(frozen=True, slots=True)
class Entry:
    owner: str  # the module or service that declared it
    handler: Callable


class Registry:
    """Message name -> ``Entry`` and MAV_CMD -> ``Entry``; see the module doc."""

    def __init__(self) -> None:
        self.messages: dict[str, Entry] = {}
        self.commands: dict[int, Entry] = {}

    def declare(self, owner: str, messages: Mapping[str, Callable] | None = None,
                commands: Mapping[int, Callable] | None = None) -> None:
        """Add ``owner``'s handlers, or none of them if one name is taken (``DuplicateHandler``)."""
        _refuse_taken(self.messages, messages, "message", owner)
        _refuse_taken(self.commands, commands, "command", owner)
        self.messages.update({name: Entry(owner, fn) for name, fn in (messages or {}).items()})
        self.commands.update({command: Entry(owner, fn) for command, fn in (commands or {}).items()})

    def declare_module(self, module) -> None:
        self.declare(module.__name__, getattr(module, "MESSAGES", None), getattr(module, "COMMANDS", None))

    def copy(self) -> Registry:
        out = Registry()
        out.messages, out.commands = dict(self.messages), dict(self.commands)
        return out

    def message(self, name: str) -> Callable | None:
        entry = self.messages.get(name)
        return entry.handler if entry is not None else None

    def command(self, command: int) -> Callable | None:
        entry = self.commands.get(command)
        return entry.handler if entry is not None else None


def _refuse_taken(table: dict, declared: Mapping | None, what: str, owner: str) -> None:
    for key in declared or {}:
        if key in table:
            raise DuplicateHandler(f"{what} {key} declared by {owner} is already handled by {table[key].owner}")


_CORE: Registry | None = None


def core() -> Registry:
    """The core's registry, built once from ``MODULES`` (each vehicle takes a copy and adds its services)."""
    global _CORE
    if _CORE is None:
        registry = Registry()
        for name in MODULES:
            registry.declare_module(importlib.import_module(name))
        _CORE = registry
    return _CORE
