"""MAVLink's result enums as Python enums, made from pymavlink's tables (one source: common.xml).

Member names are pymavlink's without the prefix: ``MavResult.DENIED`` is
``mavlink.MAV_RESULT_DENIED``, ``MissionResult.INVALID_PARAM5_X`` is
``mavlink.MAV_MISSION_INVALID_PARAM5_X``. The ground tools' results add ``TIMEOUT`` (no answer
came), which is not a MAVLink value (:func:`with_timeout`).
"""
from __future__ import annotations

import enum
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as mavlink

# MAV_RESULT values of today's common.xml that the installed pymavlink's dialect may predate
NEWER_MAV_RESULTS = {"CANCELLED": 6, "UNSUPPORTED_MAV_FRAME": 9}


def members(enum_name: str, prefix: str) -> dict[str, int]:
    """``{name without prefix: value}`` of a pymavlink enum, in value order, without its ``_ENUM_END``."""
    entries = sorted(mavlink.enums[enum_name].items())
    return {e.name[len(prefix):]: value for value, e in entries
            if e.name.startswith(prefix) and not e.name.endswith("_ENUM_END")}


def _mav_result_members() -> dict[str, int]:
    out = members("MAV_RESULT", "MAV_RESULT_")
    for name, value in NEWER_MAV_RESULTS.items():
        if value not in out.values():
            out[name] = value
    return dict(sorted(out.items(), key=lambda kv: kv[1]))


if TYPE_CHECKING:
    class MavResult(enum.IntEnum):
        """What type checkers see of the ``MavResult`` made below from pymavlink's table (a test
        holds the two the same)."""

        ACCEPTED = 0
        TEMPORARILY_REJECTED = 1
        DENIED = 2
        UNSUPPORTED = 3
        FAILED = 4
        IN_PROGRESS = 5
        CANCELLED = 6
        COMMAND_LONG_ONLY = 7
        COMMAND_INT_ONLY = 8
        UNSUPPORTED_MAV_FRAME = 9

    class MissionResult(enum.IntEnum):
        """What type checkers see of the ``MissionResult`` made below (the same test holds it)."""

        ACCEPTED = 0
        ERROR = 1
        UNSUPPORTED_FRAME = 2
        UNSUPPORTED = 3
        NO_SPACE = 4
        INVALID = 5
        INVALID_PARAM1 = 6
        INVALID_PARAM2 = 7
        INVALID_PARAM3 = 8
        INVALID_PARAM4 = 9
        INVALID_PARAM5_X = 10
        INVALID_PARAM6_Y = 11
        INVALID_PARAM7 = 12
        INVALID_SEQUENCE = 13
        DENIED = 14
        OPERATION_CANCELLED = 15
else:
    MavResult = enum.IntEnum("MavResult", _mav_result_members(), module=__name__)
    MavResult.__doc__ = "``MAV_RESULT``: the answer in a COMMAND_ACK."
    MissionResult = enum.IntEnum("MissionResult", members("MAV_MISSION_RESULT", "MAV_MISSION_"), module=__name__)
    MissionResult.__doc__ = "``MAV_MISSION_RESULT``: the answer in a MISSION_ACK."

TIMEOUT = -1


def with_timeout(name: str, wire: type[enum.IntEnum], unknown: str, module: str) -> type[enum.IntEnum]:
    """An enum of ``wire``'s members plus ``TIMEOUT = -1`` (the vehicle did not answer), with
    ``from_wire(value)``: the member of a received value, ``unknown`` for a value MAVLink lacks."""
    cls = enum.IntEnum(name, {**{m.name: m.value for m in wire}, "TIMEOUT": TIMEOUT}, module=module)

    def from_wire(c, value: int):
        try:
            return c(value)
        except ValueError:
            return c[unknown]

    cls.from_wire = classmethod(from_wire)  # type: ignore[attr-defined]
    return cls
