"""Key expressions of the zenoh fleet plane (contract, docs/architecture.md "Zenoh bus").

- ``<fleet>/<sysid>/mav/out/<MSG_NAME>``: raw MAVLink 2 frames a vehicle sends.
- ``<fleet>/<sysid>/mav/out``: the same frames batched, one publication per send burst (a
  telemetry tick) holding its frames concatenated; what the project's own subscribers read.
- ``<fleet>/<sysid>/mav/in``: raw MAVLink 2 frames to the vehicle.
- ``<fleet>/@live/<sysid>``: liveliness token held while the vehicle runs.

``<fleet>`` defaults to ``mavreact``; ``<sysid>`` is the MAVLink system id (1..255).
Pure functions: build, validate and parse keys. No zenoh import here.
"""
from __future__ import annotations

import re

from mavreact.contract import DEFAULT_ZENOH_ENDPOINT

DEFAULT_FLEET = "mavreact"
DEFAULT_ENDPOINT = DEFAULT_ZENOH_ENDPOINT
FRAME_ENCODING = "application/octet-stream"

# A fleet name is one key chunk: no '/', no wildcard or DSL characters, not verbatim ('@').
_FLEET_RE = re.compile(r"^[A-Za-z0-9_.\-]+$")
# MAVLink message names as pymavlink reports them (``msg.get_type()``), e.g. ``GLOBAL_POSITION_INT``.
_MSG_RE = re.compile(r"^[A-Z][A-Z0-9_]*$")


def check_fleet(fleet: str) -> str:
    """Return ``fleet`` if it is a valid single key chunk, else raise ``ValueError``."""
    if not isinstance(fleet, str) or not _FLEET_RE.match(fleet):
        raise ValueError(f"fleet name {fleet!r} must be letters, digits, '_', '-' or '.' (one key chunk)")
    return fleet


def check_sysid(sysid: int) -> int:
    """Return ``sysid`` if it is a MAVLink system id a vehicle may use (1..255), else raise."""
    if isinstance(sysid, bool) or not isinstance(sysid, int) or not 1 <= sysid <= 255:
        raise ValueError(f"sysid {sysid!r} must be an integer in 1..255")
    return sysid


def check_msg_name(msg_name: str) -> str:
    """Return ``msg_name`` if it looks like a MAVLink message name (``HEARTBEAT``), else raise."""
    if not isinstance(msg_name, str) or not _MSG_RE.match(msg_name):
        raise ValueError(f"MAVLink message name {msg_name!r} must be upper-case letters, digits and '_'")
    return msg_name


def out_key(fleet: str, sysid: int, msg_name: str) -> str:
    """Key on which vehicle ``sysid`` publishes its frames of type ``msg_name``."""
    return f"{check_fleet(fleet)}/{check_sysid(sysid)}/mav/out/{check_msg_name(msg_name)}"


def batch_key(fleet: str, sysid: int) -> str:
    """Key on which vehicle ``sysid`` publishes its frames batched (concatenated MAVLink 2 frames)."""
    return f"{check_fleet(fleet)}/{check_sysid(sysid)}/mav/out"


def batch_selector(fleet: str, sysid: int | None = None) -> str:
    """Key expression matching the batched frames of one vehicle (or of all, ``sysid=None``)."""
    vid = "*" if sysid is None else str(check_sysid(sysid))
    return f"{check_fleet(fleet)}/{vid}/mav/out"


def parse_batch_key(key: str) -> tuple[str, int]:
    """``'mavreact/3/mav/out'`` -> ``('mavreact', 3)``; ``ValueError`` otherwise."""
    parts = str(key).split("/")
    if len(parts) != 4 or parts[2:4] != ["mav", "out"]:
        raise ValueError(f"{key!r} is not a <fleet>/<sysid>/mav/out key")
    return check_fleet(parts[0]), _parse_sysid(parts[1], key)


def out_selector(fleet: str, sysid: int | None = None) -> str:
    """Key expression matching every outgoing frame of one vehicle (or of all, ``sysid=None``)."""
    vid = "*" if sysid is None else str(check_sysid(sysid))
    return f"{check_fleet(fleet)}/{vid}/mav/out/*"


def in_key(fleet: str, sysid: int) -> str:
    """Key on which frames to vehicle ``sysid`` are published."""
    return f"{check_fleet(fleet)}/{check_sysid(sysid)}/mav/in"


def in_selector(fleet: str | None = None) -> str:
    """Key expression matching the ``mav/in`` key of every vehicle (of every fleet if ``None``).

    This is the expression access-control rules use to let only the ground station command.
    """
    prefix = "*" if fleet is None else check_fleet(fleet)
    return f"{prefix}/*/mav/in"


def live_key(fleet: str, sysid: int) -> str:
    """Liveliness token key of vehicle ``sysid``."""
    return f"{check_fleet(fleet)}/@live/{check_sysid(sysid)}"


def live_selector(fleet: str) -> str:
    """Key expression matching the liveliness tokens of every vehicle of ``fleet``."""
    return f"{check_fleet(fleet)}/@live/*"


def parse_live_key(key: str) -> tuple[str, int]:
    """``'mavreact/@live/3'`` -> ``('mavreact', 3)``; ``ValueError`` if it is not a liveliness key."""
    parts = str(key).split("/")
    if len(parts) != 3 or parts[1] != "@live":
        raise ValueError(f"{key!r} is not a <fleet>/@live/<sysid> key")
    return check_fleet(parts[0]), _parse_sysid(parts[2], key)


def parse_out_key(key: str) -> tuple[str, int, str]:
    """``'mavreact/3/mav/out/HEARTBEAT'`` -> ``('mavreact', 3, 'HEARTBEAT')``; ``ValueError`` otherwise."""
    parts = str(key).split("/")
    if len(parts) != 5 or parts[2:4] != ["mav", "out"]:
        raise ValueError(f"{key!r} is not a <fleet>/<sysid>/mav/out/<MSG_NAME> key")
    return check_fleet(parts[0]), _parse_sysid(parts[1], key), check_msg_name(parts[4])


def _parse_sysid(text: str, key: str) -> int:
    if not text.isdigit() or (len(text) > 1 and text[0] == "0"):
        raise ValueError(f"{key!r}: sysid {text!r} is not a decimal integer")
    return check_sysid(int(text))
