"""ArduPilot's and MAVProxy's geofence and rally point text files, as pymavlink's ``mavwp``
reads them:

- ``QGC WPL 110`` whose every item is a fence command (5000-5004) or a rally point (5100):
  what MAVProxy's ``fence save`` / ``rally save`` write. These have no home line: line 2 is
  item 0. Columns as in mission files (seq, current, frame, command, param1-4, lat, lon, alt,
  autocontinue).
- the old fence format: one ``lat lon`` pair a line; the first is the return point, the last
  closes the polygon (a repeat of the first vertex), the others are the vertices of one
  inclusion polygon (``MissionItemProtocol_Fence.load``'s reading);
- the old rally format: ``RALLY lat lon alt break_alt land_dir flags`` lines (alt in m above home).

``read_area_file`` returns the mission type and the items, or None for a text that is none of
these (a mission). Every problem is listed with its line; nothing loads from a broken file.
"""
from __future__ import annotations

import math
import re

from mavreact.mission import fence_items as fi
from mavreact.mission.items import (
    FRAME_GLOBAL,
    FRAME_GLOBAL_RELATIVE_ALT,
    MISSION_TYPE_FENCE,
    MISSION_TYPE_RALLY,
    MissionItem,
)
from sitl.units import deg_to_e7

from .problems import Problems

WPL_HEADER = "QGC WPL 110"
_PAIR = re.compile(r"^[-+0-9.eE]+\s+[-+0-9.eE]+$")


def _lines(text: str):
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if stripped and not stripped.startswith("#"):
            yield number, stripped


def _number(word: str, where: str, problems: Problems) -> float | None:
    try:
        v = float(word)
    except ValueError:
        problems.add(where, f"{word!r} is not a number")
        return None
    if not math.isfinite(v):
        problems.add(where, f"{word} is not a finite number")
        return None
    return v


def _e7(v: float) -> int:
    return deg_to_e7(v)


def _wpl(lines, problems: Problems):
    """A WPL file of fence or rally items, or None (a mission: its reader reports its problems)."""
    rows = []
    for number, line in lines:
        words = line.split()
        try:
            values = [float(w) for w in words]
        except ValueError:
            return None
        if len(words) != 12 or not all(math.isfinite(v) for v in values):
            return None
        rows.append((number, values))
    commands = {int(v[3]) for _, v in rows}
    if not rows or not commands <= fi.FENCE_COMMANDS | {fi.RALLY_POINT}:
        return None
    if fi.RALLY_POINT in commands and commands != {fi.RALLY_POINT}:
        problems.add("file", "mixes fence items with rally points: keep them in separate files")
        return None
    kind = MISSION_TYPE_RALLY if commands == {fi.RALLY_POINT} else MISSION_TYPE_FENCE
    items = []
    for k, (_, v) in enumerate(rows):  # numbered by position, as mavwp's MAVWPLoader.add numbers them
        current, frame, command = (int(x) for x in v[1:4])
        items.append(MissionItem(k, frame, command, current, int(v[11]), v[4], v[5], v[6], v[7], _e7(v[8]),
                                 _e7(v[9]), v[10], kind))
    return kind, items


def _old_fence(lines, problems: Problems):
    points = []
    for number, line in lines:
        words = line.split()
        if len(words) != 2:
            problems.add(f"line {number}", "a fence file line is 'latitude longitude'")
            continue
        lat, lon = (_number(w, f"line {number}", problems) for w in words)
        if lat is not None and lon is not None:
            points.append((lat, lon))
    if len(points) < 5:
        problems.add("file", f"{len(points)} points: a fence file has the return point, at least 3 vertices "
                     "and the closing point")
        return None
    ret, vertices = points[0], points[1:-1]
    items = [MissionItem(0, FRAME_GLOBAL, fi.FENCE_RETURN_POINT, autocontinue=0, x=_e7(ret[0]), y=_e7(ret[1]),
                         mission_type=MISSION_TYPE_FENCE)]
    items += [MissionItem(k + 1, FRAME_GLOBAL, fi.FENCE_POLYGON_INCLUSION, autocontinue=0,
                          param1=float(len(vertices)), x=_e7(lat), y=_e7(lon), mission_type=MISSION_TYPE_FENCE)
              for k, (lat, lon) in enumerate(vertices)]
    return MISSION_TYPE_FENCE, items


def _old_rally(lines, problems: Problems):
    items = []
    for number, line in lines:
        words = line.split()
        if len(words) != 7 or words[0].upper() != "RALLY":
            problems.add(f"line {number}", "a rally file line is 'RALLY lat lon alt break_alt land_dir flags'")
            continue
        lat, lon, alt = (_number(w, f"line {number}", problems) for w in words[1:4])
        if None not in (lat, lon, alt):
            items.append(MissionItem(len(items), FRAME_GLOBAL_RELATIVE_ALT, fi.RALLY_POINT, autocontinue=0,
                                     x=_e7(lat), y=_e7(lon), z=alt, mission_type=MISSION_TYPE_RALLY))
    return MISSION_TYPE_RALLY, items


def read_area_file(text: str, source: str) -> tuple[int, list[MissionItem]] | None:
    """(mission type, items) of a fence or rally file, or None when ``text`` is a mission."""
    lines = list(_lines(text))
    if not lines:
        return None
    problems = Problems(source)
    first = lines[0][1]
    if first == WPL_HEADER:
        found = _wpl(lines[1:], problems)
    elif _PAIR.match(first):
        found = _old_fence(lines, problems)
    elif first.split()[0].upper() == "RALLY":
        found = _old_rally(lines, problems)
    else:
        return None
    problems.raise_if_any()
    if found is None:
        return None
    kind, items = found
    check = fi.validate_fence if kind == MISSION_TYPE_FENCE else fi.validate_rally
    verdict = check(items)
    if not verdict.ok:
        problems.add("file", verdict.reason)
    problems.raise_if_any()
    return kind, items
