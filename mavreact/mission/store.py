"""The vehicle's stored mission and the atomic upload into it.

``MissionStore`` holds one validated mission as an immutable tuple. An upload collects
items in an ``Upload`` of its own; the store changes only in ``commit``, when every item has
arrived in order and the whole mission has been validated. Anything else (a timeout, a cancel,
an error, a new ``MISSION_COUNT``) just drops the ``Upload``: the old mission stays, and keeps
flying. Items are kept exactly as they arrived, so a download returns what was uploaded.

Pure logic: no IO, no clocks. The mission service (``mavreact.vehicle.link.mission_protocol``) drives
it from MAVLink messages.
"""
from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field

from sitl.geodesy import Home

from .items import (
    MISSION_TYPE_FENCE,
    MISSION_TYPE_MISSION,
    MISSION_TYPE_NAMES,
    MISSION_TYPE_RALLY,
    MissionItem,
)
from .validate import ACCEPT, MissionResult, Verdict, validate_item

DEFAULT_LIMIT_ITEMS = 2000
DEFAULT_LIMIT_FENCE_ITEMS = 500  # fence vertices and circles (PX4's DM_KEY_FENCE_POINTS_MAX is 64 on boards)
DEFAULT_LIMIT_RALLY_ITEMS = 100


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
    check_item: object = validate_item  # (item, count, home) -> Verdict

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
        verdict = self.check_item(item, self.count, self.home)
        if verdict.ok:
            self.received.append(item)
        return verdict


class MissionStore:
    """The stored items of one mission type (``items``), changed only by ``commit`` and ``clear``.

    ``mission_type`` picks the checks (``mavreact.mission.fence_items.VALIDATORS``): mission
    items, fence items or rally points.
    """

    def __init__(self, limit_items: int = DEFAULT_LIMIT_ITEMS, mission_type: int = MISSION_TYPE_MISSION) -> None:
        if limit_items < 1:
            raise ValueError(f"mission limit must be >= 1 item, got {limit_items}")
        from .fence_items import VALIDATORS
        self.mission_type = mission_type
        self.check_item, self.check_all = VALIDATORS[mission_type]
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
            what = MISSION_TYPE_NAMES[self.mission_type]
            return Verdict(MissionResult.NO_SPACE,
                           f"{what} of {count} items is over the limit of {self.limit_items} items")
        return Upload(count, home, check_item=self.check_item)

    def commit(self, upload: Upload) -> Verdict:
        """Replace the stored mission by a complete, valid upload; otherwise leave it as it is."""
        if not upload.complete:
            return Verdict(MissionResult.INVALID_SEQUENCE,
                           f"upload incomplete: {upload.next_seq} of {upload.count} items arrived")
        items = tuple(upload.received)
        verdict = self.check_all(items, upload.home)
        if not verdict.ok:
            return verdict
        self._set(items)
        return ACCEPT

    def load(self, items, home: Home | None = None) -> Verdict:
        """Replace the stored items by ``items`` (numbered 0..n-1) if they pass this type's
        checks (restoring a saved store); otherwise leave it as it is."""
        items = tuple(items)
        if len(items) > self.limit_items:
            return Verdict(MissionResult.NO_SPACE, f"{len(items)} items is over the limit of {self.limit_items}")
        verdict = self.check_all(items, home)
        if verdict.ok:
            self._set(items)
        return verdict

    def clear(self) -> None:
        self._set(())

    def _set(self, items: tuple[MissionItem, ...]) -> None:
        self._items = items
        self._id = mission_id(items)
        self.generation += 1


class MissionStores:
    """The vehicle's three stores, one per mission type (``MAV_MISSION_TYPE``): ``mission``,
    ``fence`` and ``rally``. ``by_type[t]`` is the store of type ``t``; each holds a plain
    tuple of ``MissionItem`` (``items``), so the whole is serialised as three item lists."""

    def __init__(self, limit_items: int = DEFAULT_LIMIT_ITEMS, limit_fence_items: int = DEFAULT_LIMIT_FENCE_ITEMS,
                 limit_rally_items: int = DEFAULT_LIMIT_RALLY_ITEMS) -> None:
        self.mission = MissionStore(limit_items, MISSION_TYPE_MISSION)
        self.fence = MissionStore(limit_fence_items, MISSION_TYPE_FENCE)
        self.rally = MissionStore(limit_rally_items, MISSION_TYPE_RALLY)
        self.by_type = {MISSION_TYPE_MISSION: self.mission, MISSION_TYPE_FENCE: self.fence,
                        MISSION_TYPE_RALLY: self.rally}

    def get(self, mission_type: int) -> MissionStore | None:
        """The store of ``mission_type``, or None for a type the vehicle does not keep."""
        return self.by_type.get(mission_type)

    def items_by_type(self) -> dict[int, tuple[MissionItem, ...]]:
        """Every stored item, by mission type (what persistent storage writes)."""
        return {t: store.items for t, store in self.by_type.items()}
