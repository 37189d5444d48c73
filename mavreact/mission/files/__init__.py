"""Mission files: QGC WPL 110 ``.waypoints`` (also ``.txt``, ``.mission``) and QGroundControl ``.plan``.

``load_mission(path)`` / ``save_mission(path, items)`` choose the format by extension.
Reading collects every problem and raises one :class:`MissionFileError`; writing is atomic
(a temporary file in the same directory, flushed, then renamed over the target), so an
error leaves nothing half-written. Values are kept exactly at MAVLink wire precision (see
``checks``): a file, its upload and its download hold identical items.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import NamedTuple

from mavreact.errors import UserError
from mavreact.mission.items import MissionItem
from sitl.geodesy import Home

from .checks import same_items
from .plan import format_plan, read_plan
from .problems import MissionFileError, Problem
from .waypoints import format_waypoints, read_waypoints

__all__ = ["MissionFile", "MissionFileError", "Problem", "load_mission", "read_mission_file", "save_mission",
           "format_mission", "parse_mission", "same_items", "FORMATS"]

WAYPOINTS_EXTENSIONS = (".waypoints", ".txt", ".mission")
PLAN_EXTENSIONS = (".plan",)
FORMATS = {ext: "waypoints" for ext in WAYPOINTS_EXTENSIONS} | {ext: "plan" for ext in PLAN_EXTENSIONS}


class MissionFile(NamedTuple):
    """What a mission file holds: the items (numbered 0..N-1, without home), the home the file
    names (or None) and the planned hover speed in m/s (``.plan`` only, else None)."""

    items: list[MissionItem]
    home: Home | None
    speed_m_s: float | None = None


def file_format(path: str | os.PathLike) -> str:
    ext = Path(path).suffix.lower()
    try:
        return FORMATS[ext]
    except KeyError:
        raise UserError(f"{path}: unknown mission file extension {ext or '(none)'!r}; use "
                        + ", ".join(sorted(FORMATS))) from None


def parse_mission(text: str, fmt: str, source: str = "<text>") -> MissionFile:
    """Parse mission text of format ``"waypoints"`` or ``"plan"``."""
    if fmt == "plan":
        items, home, speed = read_plan(text, source)
        return MissionFile(items, home, speed)
    items, home = read_waypoints(text, source)
    return MissionFile(items, home, None)


def read_mission_file(path: str | os.PathLike) -> MissionFile:
    """Read a mission file; raises UserError (unreadable) or MissionFileError (every problem)."""
    fmt = file_format(path)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise UserError(f"{path}: cannot read the mission file: {exc.strerror}") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise MissionFileError(str(path), [Problem(f"byte {exc.start}", "not UTF-8 text: is this a mission file?")]) from None
    return parse_mission(text, fmt, str(path))


def load_mission(path: str | os.PathLike) -> list[MissionItem]:
    """The mission items of a file (home excluded), numbered from 0."""
    return read_mission_file(path).items


def format_mission(items: list[MissionItem], fmt: str, home: Home | None = None) -> str:
    if fmt == "plan":
        return format_plan(items, home)
    return format_waypoints(items, home)


def save_mission(path: str | os.PathLike, items: list[MissionItem], home: Home | None = None) -> None:
    """Write ``items`` (and ``home`` as WPL line 0 / plannedHomePosition) atomically."""
    text = format_mission(list(items), file_format(path), home)
    atomic_write_text(Path(path), text)


def atomic_write_text(path: Path, text: str) -> None:
    """Write via a temporary file in the same directory and rename it into place."""
    directory = path.parent if str(path.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)
    except OSError as exc:
        raise UserError(f"{path}: cannot write here: {exc.strerror}") from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, path.stat().st_mode & 0o7777 if path.exists() else 0o644)
        os.replace(tmp, path)
    except OSError as exc:
        _remove_quietly(tmp)
        raise UserError(f"{path}: cannot write the mission file: {exc.strerror}") from None
    except BaseException:
        _remove_quietly(tmp)
        raise


def _remove_quietly(name: str) -> None:
    try:
        os.unlink(name)
    except OSError:
        pass
