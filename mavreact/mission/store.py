"""The vehicle's stored mission and the atomic upload into it.

``MissionStore`` holds one validated mission as an immutable tuple. An upload collects
items in an ``Upload`` of its own; the store changes only in ``commit``, when every item has
arrived in order and the whole mission has been validated. Anything else (a timeout, a cancel,
an error, a new ``MISSION_COUNT``) just drops the ``Upload``: the old mission stays, and keeps
flying. Items are kept exactly as they arrived, so a download returns what was uploaded.

Pure logic: no IO, no clocks. The mission service (``mavreact.vehicle.mission_service``) drives
it from MAVLink messages.
"""
from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field

from sitl.geodesy import Home

from .items import MissionItem
from .validate import ACCEPT, MissionResult, Verdict, validate_item, validate_mission

DEFAULT_LIMIT_ITEMS = 2000


def mission_id(items: tuple[MissionItem, ...]) -> int:
    """CRC-32 of the items' MAVLink fields (the ``opaque_id`` / ``mission_id`` of MAVLink);
    0 only for an empty mission, as MAVLink reserves 0 for "no mission"."""
    if not items:
        return 0
    crc = 0
    for it in items:
        crc = zlib.crc32(struct.pack("<HBHBBddddddd", it.seq, it.frame, it.command, it.current, it.autocontinue,
                                     float(it.param1), float(it.param2), float(it.param3), float(it.param4), float(it.x), float(it.y),
                                     float(it.z)), crc)
    return crc or 1


@dataclass
class Upload:
    """One upload in progress: ``count`` items expected, in order from 0."""

    count: int
    home: Home | None = None
    received: list = field(default_factory=list)

    @property
    def next_seq(self) -> int:
        return len(self.received)

    @property
    def complete(self) -> bool:
        return len(self.received) == self.count

    def add(self, item: MissionItem) -> Verdict:
        """Take the next item. An item whose ``seq`` is not ``next_seq`` is refused with
        ``INVALID_SEQUENCE``; an invalid item with its ``INVALID_PARAMn`` / ``UNSUPPORTED*``."""
        if self.complete or item.seq != self.next_seq:
            return Verdict(MissionResult.INVALID_SEQUENCE,
                           f"got item {item.seq} while expecting item {self.next_seq} of {self.count}")
        verdict = validate_item(item, self.count, self.home)
        if verdict.ok:
            self.received.append(item)
        return verdict


class MissionStore:
    """The stored mission (``items``), changed only by ``commit`` and ``clear``."""

    def __init__(self, limit_items: int = DEFAULT_LIMIT_ITEMS) -> None:
        if limit_items < 1:
            raise ValueError(f"mission limit must be >= 1 item, got {limit_items}")
        self.limit_items = limit_items
        self._items: tuple[MissionItem, ...] = ()
        self._id = 0
        self.generation = 0  # bumped on every change, so users notice a new mission

    @property
    def items(self) -> tuple[MissionItem, ...]:
        return self._items

    @property
    def count(self) -> int:
        return len(self._items)

    @property
    def mission_id(self) -> int:
        return self._id

    def begin_upload(self, count: int, home: Home | None = None) -> Upload | Verdict:
        """An ``Upload`` for ``count`` items, or the ``Verdict`` refusing it (``NO_SPACE``)."""
        if count < 0:
            return Verdict(MissionResult.INVALID, f"item count {count} is negative")
        if count > self.limit_items:
            return Verdict(MissionResult.NO_SPACE,
                           f"mission of {count} items is over the limit of {self.limit_items} items")
        return Upload(count, home)

    def commit(self, upload: Upload) -> Verdict:
        """Replace the stored mission by a complete, valid upload; otherwise leave it as it is."""
        if not upload.complete:
            return Verdict(MissionResult.INVALID_SEQUENCE,
                           f"upload incomplete: {upload.next_seq} of {upload.count} items arrived")
        items = tuple(upload.received)
        verdict = validate_mission(items, upload.home)
        if not verdict.ok:
            return verdict
        self._set(items)
        return ACCEPT

    def clear(self) -> None:
        self._set(())

    def _set(self, items: tuple[MissionItem, ...]) -> None:
        self._items = items
        self._id = mission_id(items)
        self.generation += 1
