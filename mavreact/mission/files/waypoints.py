"""QGC WPL 110 (``.waypoints``): the text format of QGroundControl, Mission Planner and
MAVProxy's ``wp save``.

First line ``QGC WPL 110``; then one line per item, 12 tab-separated columns::

    seq current frame command param1 param2 param3 param4 x(lat) y(lon) z(alt) autocontinue

**Line 0 is home.** QGroundControl and Mission Planner always write the (planned) home
position as item 0 and QGroundControl always reads item 0 of a WPL 110 file as home; when it
uploads to PX4 it leaves home out and shifts ``DO_JUMP`` targets down by one. mavreact does
the same: the mission is the file's items 1..N, renumbered 0..N-1, with each DO_JUMP's
param1 decreased by one; the writer puts home back as line 0 and adds one to DO_JUMP
targets. (MAVProxy's ``wp load`` sends every line, home included, as ArduPilot expects.)

Blank lines and lines starting with ``#`` (MAVProxy's comments) are skipped; columns may be
separated by any whitespace (as MAVProxy reads them).
"""
from __future__ import annotations

import math

from mavreact.mission import items as mi
from mavreact.mission.items import MissionItem
from sitl.geodesy import Home

from .checks import (
    build_item,
    check_items,
    check_jumps,
    command_name,
    field_label,
    formatted_values,
)
from .problems import Problems

HEADER = "QGC WPL 110"
HEADERS = (HEADER, "QGC WPL 120")  # 120: QGroundControl's older files, without a home line
COLUMNS = ("seq", "current", "frame", "command", "param1", "param2", "param3", "param4", "x", "y", "z", "autocontinue")
MAX_ITEMS = 65_535  # MISSION_COUNT's count is a uint16
INT_COLUMNS = frozenset({"seq", "current", "frame", "command", "autocontinue"})


def read_waypoints(text: str, source: str) -> tuple[list[MissionItem], Home | None]:
    """Parse a QGC WPL 110 text; returns (mission items without home, home or None).

    Raises :class:`MissionFileError` listing every problem found, with line numbers.
    """
    items, home, _ = read_waypoints_file(text, source)
    return items, home


def read_waypoints_file(text: str, source: str) -> tuple[list[MissionItem], Home | None, list]:
    """``read_waypoints`` plus the warnings (``Problem``) a user should see with the mission.

    The rules (QGroundControl's ``MissionController::_loadTextMissionFile``, pymavlink's
    ``MAVWPLoader._read_waypoints_v110``): ``QGC WPL 110`` has home as its first line,
    ``QGC WPL 120`` (QGroundControl's older files) has none; items are numbered by their
    position, whatever the seq column says (``mavwp.add`` sets ``seq = count()``), DO_JUMP
    targets as written; a home line of 0, 0 is no home (the vehicle's is used).
    """
    problems = Problems(source)
    lines = text.splitlines()
    header = lines[0].strip() if lines else ""
    if header not in HEADERS:
        problems.add("line 1", _header_problem(header, lines))
        problems.raise_if_any()
    has_home = header == HEADER
    rows: list[tuple[int, dict]] = []
    for number, line in enumerate(lines[1:], start=2):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        rows.append((number, _parse_row(stripped, number, problems)))
    first = 1 if has_home else 0
    if len(rows) - first > MAX_ITEMS:
        problems.add(f"line {rows[MAX_ITEMS + first][0]}", f"{len(rows) - first} mission items: more than MAVLink's "
                     f"{MAX_ITEMS} (a mission count is 16 bits)")
        problems.raise_if_any()
    home = None
    items: list[MissionItem] = []
    item_line: dict[int, int] = {}
    renumbered = None
    for index, (number, row) in enumerate(rows):
        if "seq" in row and row["seq"] != index and renumbered is None:
            renumbered = (number, row["seq"], index)
        if row.get("bad"):
            continue
        if has_home and index == 0:
            home = _read_home(row, number, problems)
            continue
        seq = index - first
        item_line[seq] = number
        item = _row_item(seq, row, number, problems, jump_offset=first)
        if item is not None:
            items.append(item)
    if renumbered is not None:
        number, found, position = renumbered
        problems.warn(f"line {number}", f"sequence number {found} where {position} was expected: items are numbered "
                      "by their order in the file, as MAVProxy (pymavlink's mavwp) and QGroundControl load them")
    _warn_home(rows, has_home, home, problems)
    wheres = {it.seq: _where(item_line[it.seq], it.frame) for it in items}
    if not problems:
        bad = check_jumps(items, lambda s: f"line {item_line[s]}", problems, shown_seq=lambda t: t + first)
        check_items(items, wheres, problems, bad)
    else:  # every problem at once: the items that were read are checked too (jump targets need them all)
        check_items(items, wheres, problems, {it.seq for it in items if it.command == mi.DO_JUMP})
    problems.raise_if_any()
    return items, home, list(problems.warned)


def _header_problem(header: str, lines: list[str]) -> str:
    """What the first line of a file that is no QGC WPL 110 says it is, and what would load."""
    if not lines or not "".join(lines).strip():
        return f"expected the header {HEADER!r}, found an empty file"
    words = header.split()
    if len(words) == 3 and words[:2] == ["QGC", "WPL"]:
        if words[2] in ("110", "120"):
            return (f"a QGC WPL {words[2]} file whose header is written {header!r} (tabs or several spaces): "
                    f"QGroundControl and MAVProxy read only {' '.join(words)!r} with single spaces; "
                    "write the first line so")
        return f"QGC WPL version {words[2]}: QGroundControl reads versions 110 and 120 (MAVProxy 110)"
    return f"expected the header {HEADER!r}, found {header[:40]!r}"


def _warn_home(rows, has_home: bool, home: Home | None, problems: Problems) -> None:
    """The home line: a vehicle replaces it with its own home (ArduPilot and MAVProxy write the
    vehicle's home there, QGroundControl uploads none to PX4); a first line that is no home
    row (another command, frame) is still read as home, as QGroundControl reads it."""
    if not has_home:
        problems.warn("line 1", "QGC WPL 120 has no home line: the mission flies from the vehicle's home")
        return
    if not rows or rows[0][1].get("bad"):
        return
    number, row = rows[0]
    if home is None:
        problems.warn(f"line {number}", "home is 0, 0 (the file's writer knew no home): the mission flies from "
                      "the vehicle's home; mission show counts no leg from home")
    elif row["command"] not in (0, mi.NAV_WAYPOINT) or row["frame"] != mi.FRAME_GLOBAL:
        problems.warn(f"line {number}", f"the first line ({command_name(row['command'])}, frame {row['frame']}) "
                      "is taken as home, as QGroundControl reads line 0 of a WPL 110 file; it is not flown")


def _parse_row(line: str, number: int, problems: Problems) -> dict:
    """The columns of one line by name; ``bad`` is set if any problem was recorded."""
    cols = line.split()
    if len(cols) != len(COLUMNS):
        problems.add(f"line {number}", f"{len(cols)} columns; a waypoint line has 12: " + " ".join(COLUMNS))
        try:
            return {"seq": int(cols[0]), "bad": True}
        except ValueError:
            return {"bad": True}
    row: dict = {}
    ok = True
    for i, (name, text) in enumerate(zip(COLUMNS, cols), start=1):
        where = f"line {number} column {i} ({field_label(name, row.get('frame'))})"
        if name in INT_COLUMNS:
            try:
                row[name] = int(text)
            except ValueError:
                problems.add(where, f"{text!r} is not a whole number")
                ok = False
                continue
            if name in ("current", "autocontinue") and row[name] not in (0, 1):
                problems.add(where, f"{text!r} must be 0 or 1")
                ok = False
        else:
            try:
                row[name] = float(text)
            except ValueError:
                problems.add(where, f"{text!r} is not a number")
                ok = False
    if not ok:
        row["bad"] = True
    return row


def _where(number: int, frame: int):
    def where(name: str) -> str:
        if not name:
            return f"line {number}"
        col = COLUMNS.index(name) + 1
        return f"line {number} column {col} ({field_label(name, frame)})"
    return where


def _row_item(seq: int, row: dict, number: int, problems: Problems, jump_offset: int = 1) -> MissionItem | None:
    values = {k: row[k] for k in ("param1", "param2", "param3", "param4", "x", "y", "z")}
    if row["command"] == mi.DO_JUMP and math.isfinite(values["param1"]):
        values["param1"] -= jump_offset  # file numbering (home = 0 in WPL 110) -> mission numbering
    return build_item(seq, row["frame"], row["command"], row["current"], row["autocontinue"],
                      values, _where(number, row["frame"]), problems)


def _read_home(row: dict, number: int, problems: Problems) -> Home | None:
    lat, lon, alt = row["x"], row["y"], row["z"]
    where = _where(number, mi.FRAME_GLOBAL)
    bad = False
    for name, v, limit in (("x", lat, 90.0), ("y", lon, 180.0), ("z", alt, math.inf)):
        if not math.isfinite(v):
            problems.add(where(name), f"home {field_label(name, mi.FRAME_GLOBAL)} is {v!r}, not a finite number")
            bad = True
        elif abs(v) > limit:
            problems.add(where(name), f"home {field_label(name, mi.FRAME_GLOBAL)} {v!r} is out of range "
                         f"[-{limit:g}, {limit:g}]")
            bad = True
    if bad or (lat == 0.0 and lon == 0.0):
        return None  # 0, 0: the writer knew no home
    return Home(lat, lon, alt)


def _exact(v: float) -> str:
    """The shortest text that reads back to exactly ``v`` (a double): ``47.397742``, ``488``."""
    if math.isfinite(v) and v == int(v) and abs(v) < 1e15:
        return str(int(v))
    return repr(float(v))


def format_waypoints(items: list[MissionItem], home: Home | None) -> str:
    """The QGC WPL 110 text of a mission: home as line 0, items as lines 1..N, exact values.
    Home is never sent as a mission item, so it keeps every digit it has (a double's shortest
    exact text), not the 1e-7 degrees of the wire: a file read and written again keeps it."""
    out = [HEADER]
    if home is None:
        home_cols = ["0", "0", "0"]
    else:
        home_cols = [_exact(home.lat_deg), _exact(home.lon_deg), _exact(home.alt_m)]
    out.append("\t".join(["0", "1", str(mi.FRAME_GLOBAL), str(mi.NAV_WAYPOINT), "0", "0", "0", "0", *home_cols, "1"]))
    for seq, item in enumerate(items, start=1):
        if item.command == mi.DO_JUMP:
            item = item.replace(param1=item.param1 + 1.0)
        cols = [str(seq), str(int(item.current)), str(int(item.frame)), str(int(item.command)),
                *formatted_values(item), str(int(item.autocontinue))]
        out.append("\t".join(cols))
    return "\n".join(out) + "\n"
