"""How many items the vehicle keeps: ``fly`` and ``mission upload`` refuse a larger mission
before anything starts, rather than have the vehicle answer NO_SPACE after the stack is up.

The protocol's own limit (``MISSION_COUNT.count`` is 16 bits: 65,535 items) is the file
readers' check (``mavreact.mission.files``: such a file is refused with its other problems).
The vehicle keeps at most ``DEFAULT_LIMIT_ITEMS`` (its store's capacity, as PX4's dataman sizes
``DM_KEY_WAYPOINTS_OFFBOARD``).
"""
from __future__ import annotations

from mavreact.errors import UserError

from .store import DEFAULT_LIMIT_ITEMS


def check_capacity(count: int, where: str, limit: int = DEFAULT_LIMIT_ITEMS) -> None:
    """``UserError`` when ``count`` items do not fit in the vehicle's mission store."""
    if count > limit:
        raise UserError(f"{where}: {count:,} items, more than the vehicle keeps ({limit:,} items); "
                        "split the mission")
