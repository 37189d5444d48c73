"""Mission files: QGC WPL 110 ``.waypoints`` (also ``.txt``, ``.mission``) and QGroundControl ``.plan``.

``load_mission(path)`` / ``save_mission(path, items)`` choose the format by extension.
Reading collects every problem and raises one :class:`MissionFileError`; writing is atomic
(a temporary file in the same directory, flushed, then renamed over the target), so an
error leaves nothing half-written. Values are kept exactly at MAVLink wire precision (see
``checks``): a file, its upload and its download hold identical items.
"""
from __future__ import annotations

import os
import re
from pathlib import Path
from typing import NamedTuple

from mavreact.atomic_file import write_atomic
from mavreact.errors import UserError
from mavreact.mission.items import MissionItem
from sitl.geodesy import Home

from .checks import same_items
from .plan import format_plan, read_plan_file
from .problems import MissionFileError, Problem
from .waypoints import format_waypoints, read_waypoints_file

__all__ = ["MissionFile", "MissionFileError", "Problem", "load_mission", "read_mission_file", "save_mission",
           "format_mission", "parse_mission", "same_items", "FORMATS", "holds_plan", "read_plan_areas_of"]

WAYPOINTS_EXTENSIONS = (".waypoints", ".txt", ".mission")
PLAN_EXTENSIONS = (".plan",)
FORMATS = {ext: "waypoints" for ext in WAYPOINTS_EXTENSIONS} | {ext: "plan" for ext in PLAN_EXTENSIONS}


class MissionFile(NamedTuple):
    """What a mission file holds: the items (numbered 0..N-1, without home), the home the file
    names (or None), the planned hover speed in m/s (``.plan`` only, else None), the
    ``.plan`` complex items (first item index, item count, JSON), written back by ``save_mission``,
    the warnings (``Problem``: what the file is loaded with that a user should know) and the
    format the text was read as (``"waypoints"`` or ``"plan"``)."""

    items: list[MissionItem]
    home: Home | None
    speed_m_s: float | None = None
    complex_items: tuple = ()
    warnings: tuple = ()
    read_as: str = "waypoints"


def file_format(path: str | os.PathLike) -> str:
    ext = Path(path).suffix.lower()
    try:
        return FORMATS[ext]
    except KeyError:
        raise UserError(f"{path}: unknown mission file extension {ext or '(none)'!r}; use "
                        + ", ".join(sorted(FORMATS))) from None


def parse_mission(text: str, fmt: str, source: str = "<text>") -> MissionFile:
    """Parse mission text of format ``"waypoints"`` or ``"plan"``; the text decides where the
    extension does not (a ``.mission`` or ``.txt`` file holding QGroundControl JSON is read as
    JSON, a ``.plan`` holding QGC WPL as WPL), as QGroundControl opens either by content."""
    if holds_plan(text, fmt):
        items, home, speed, complex_items, warnings = read_plan_file(text, source)
        return MissionFile(items, home, speed, tuple(complex_items), tuple(warnings), "plan")
    items, home, warnings = read_waypoints_file(text, source)
    if fmt == "plan":
        warnings = [Problem("line 1", "a QGC WPL file named .plan: read as QGC WPL, as QGroundControl opens "
                            "a file by its content")] + list(warnings)
    return MissionFile(items, home, None, (), tuple(warnings), "waypoints")


WPL_HEAD = re.compile(r"QGC\s+WPL\b")


def holds_plan(text: str, fmt: str) -> bool:
    """Whether mission text of extension format ``fmt`` is read as a QGroundControl plan (JSON)
    rather than QGC WPL: JSON text is, and a ``.plan`` unless it starts with the WPL header
    (however its words are separated: the WPL reader says what is wrong with that header)."""
    head = text.lstrip()[:24]
    return head.startswith("{") or (fmt == "plan" and not WPL_HEAD.match(head))


def read_plan_areas_of(path: str | os.PathLike) -> tuple[list[MissionItem], list[MissionItem]] | None:
    """The geofence and rally items of a mission file read as a plan (``holds_plan``), None for
    a WPL file whatever its extension: a ``.plan`` holding WPL has none, a ``.waypoints``
    holding a plan keeps its own. Raises UserError / MissionFileError as ``read_mission_file``."""
    from .plan_areas import read_plan_areas
    fmt = file_format(path)
    from mavreact import input_file
    try:
        text = input_file.read_bytes(path, "mission").decode("utf-8-sig")
    except UnicodeDecodeError:
        return None  # read_mission_file names the byte
    return read_plan_areas(text, str(path)) if holds_plan(text, fmt) else None


def read_mission_file(path: str | os.PathLike) -> MissionFile:
    """Read a mission file; raises UserError (unreadable) or MissionFileError (every problem)."""
    fmt = file_format(path)
    from mavreact import input_file
    data = input_file.read_bytes(path, "mission")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise MissionFileError(str(path), [Problem(f"byte {exc.start}", "not UTF-8 text: is this a mission file?")]) from None
    return parse_mission(text, fmt, str(path))


def load_mission(path: str | os.PathLike) -> list[MissionItem]:
    """The mission items of a file (home excluded), numbered from 0."""
    return read_mission_file(path).items


def format_mission(items: list[MissionItem], fmt: str, home: Home | None = None, complex_items=()) -> str:
    if fmt == "plan":
        return format_plan(items, home, complex_items=complex_items)
    return format_waypoints(items, home)


def save_mission(path: str | os.PathLike, items: list[MissionItem], home: Home | None = None,
                 complex_items=()) -> None:
    """Write ``items`` (and ``home`` as WPL line 0 / plannedHomePosition) atomically; a
    ``.plan`` keeps ``complex_items`` (``MissionFile.complex_items``) as they were read."""
    text = format_mission(list(items), file_format(path), home, complex_items)
    atomic_write_text(Path(path), text)


def atomic_write_text(path: Path, text: str) -> None:
    """Write a mission file whole or not at all (``mavreact.atomic_file``); a new file is 0644."""
    try:
        write_atomic(path, text, new_mode=0o644)
    except OSError as exc:
        raise UserError(f"{path}: cannot write the mission file: {exc.strerror}") from None
