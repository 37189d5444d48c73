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
from sitl.units import deg_to_e7

from .checks import build_item, check_items, check_jumps, field_label, format_deg_e7, format_real, formatted_values
from .problems import Problems

HEADER = "QGC WPL 110"
COLUMNS = ("seq", "current", "frame", "command", "param1", "param2", "param3", "param4", "x", "y", "z", "autocontinue")
MAX_ITEMS = 65_535  # MISSION_COUNT's count is a uint16
INT_COLUMNS = frozenset({"seq", "current", "frame", "command", "autocontinue"})


def read_waypoints(text: str, source: str) -> tuple[list[MissionItem], Home | None]:
    """Parse a QGC WPL 110 text; returns (mission items without home, home or None).

    Raises :class:`MissionFileError` listing every problem found, with line numbers.
    """
    problems = Problems(source)
    lines = text.splitlines()
    if not lines or lines[0].strip() != HEADER:
        found = lines[0].strip()[:40] if lines else "an empty file"
        problems.add("line 1", f"expected the header {HEADER!r}, found {found!r}")
        problems.raise_if_any()
    rows: list[tuple[int, dict]] = []
    for number, line in enumerate(lines[1:], start=2):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        rows.append((number, _parse_row(stripped, number, problems)))
    if len(rows) - 1 > MAX_ITEMS:
        problems.add(f"line {rows[MAX_ITEMS + 1][0]}", f"{len(rows) - 1} mission items: more than MAVLink's "
                     f"{MAX_ITEMS} (a mission count is 16 bits)")
        problems.raise_if_any()
    home = None
    items: list[MissionItem] = []
    item_line: dict[int, int] = {}
    expected = 0
    for index, (number, row) in enumerate(rows):
        if "seq" in row:
            if row["seq"] != expected:
                problems.add(f"line {number}", f"sequence number {row['seq']} where {expected} was expected "
                             "(items must be numbered 0, 1, 2, ... in order; 0 is home)")
            expected = row["seq"] + 1
        else:
            expected += 1
        if row.get("bad"):
            continue
        if index == 0:
            home = _read_home(row, number, problems)
            continue
        seq = index - 1
        item_line[seq] = number
        item = _row_item(seq, row, number, problems)
        if item is not None:
            items.append(item)
    wheres = {it.seq: _where(item_line[it.seq], it.frame) for it in items}
    if not problems:
        bad = check_jumps(items, lambda s: f"line {item_line[s]}", problems, shown_seq=lambda t: t + 1)
        check_items(items, wheres, problems, bad)
    else:  # every problem at once: the items that were read are checked too (jump targets need them all)
        check_items(items, wheres, problems, {it.seq for it in items if it.command == mi.DO_JUMP})
    problems.raise_if_any()
    return items, home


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


def _row_item(seq: int, row: dict, number: int, problems: Problems) -> MissionItem | None:
    values = {k: row[k] for k in ("param1", "param2", "param3", "param4", "x", "y", "z")}
    if row["command"] == mi.DO_JUMP and math.isfinite(values["param1"]):
        values["param1"] -= 1.0  # file numbering (home = 0) -> mission numbering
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


def format_waypoints(items: list[MissionItem], home: Home | None) -> str:
    """The QGC WPL 110 text of a mission: home as line 0, items as lines 1..N, exact values."""
    out = [HEADER]
    if home is None:
        home_cols = ["0", "0", "0"]
    else:
        home_cols = [format_deg_e7(deg_to_e7(home.lat_deg)), format_deg_e7(deg_to_e7(home.lon_deg)),
                     format_real(home.alt_m)]
    out.append("\t".join(["0", "1", str(mi.FRAME_GLOBAL), str(mi.NAV_WAYPOINT), "0", "0", "0", "0", *home_cols, "1"]))
    for seq, item in enumerate(items, start=1):
        if item.command == mi.DO_JUMP:
            item = item.replace(param1=item.param1 + 1.0)
        cols = [str(seq), str(int(item.current)), str(int(item.frame)), str(int(item.command)),
                *formatted_values(item), str(int(item.autocontinue))]
        out.append("\t".join(cols))
    return "\n".join(out) + "\n"
