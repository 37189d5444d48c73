"""``mavreact mission show --json``: the parsed mission as one JSON object, for other tools.

The schema (``"schema": "mavreact.mission-show/1"``) is documented in
``docs/mission-file-rules.md``. NaN is written as ``null``; latitudes and longitudes are the
exact degE7 values the wire carries, as decimal degrees; ``x``/``y``/``z`` are the raw
MISSION_ITEM_INT fields (degE7 integers for global frames, metres for local ones).
"""
from __future__ import annotations

import math

from mavreact.mission import commands
from mavreact.mission import items as mi
from mavreact.mission.items import MissionItem
from sitl.units import e7_to_deg

from .checks import command_name, frame_name

SCHEMA = "mavreact.mission-show/1"
ALTITUDE_REFS = {**{f: "amsl" for f in mi.AMSL_FRAMES}, **{f: "home" for f in mi.RELATIVE_ALT_FRAMES},
                 **{f: "terrain" for f in mi.TERRAIN_FRAMES}}


def _num(v: float):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return int(v) if isinstance(v, float) and v == int(v) and abs(v) < 2**53 else v


def _position(it: MissionItem) -> dict | None:
    spec = commands.get(it.command)
    area = it.mission_type != mi.MISSION_TYPE_MISSION  # a fence vertex or circle centre, a rally point
    if not area and spec is not None and spec.position is commands.Position.NONE \
            and it.command != mi.NAV_RETURN_TO_LAUNCH:
        return None
    if it.is_global:
        return {"latitude": e7_to_deg(int(it.x)), "longitude": e7_to_deg(int(it.y)), "altitude_m": _num(it.z),
                "altitude_ref": ALTITUDE_REFS[it.frame]}
    if it.frame in mi.LOCAL_FRAMES:
        return {"north_m": _num(float(it.x)), "east_m": _num(float(it.y)), "down_m": _num(it.z)}
    return None


def item_document(it: MissionItem) -> dict:
    """One item: command and frame by number and name, params, raw x/y/z and the position."""
    return {"seq": it.seq, "command": it.command, "command_name": command_name(it.command), "frame": it.frame,
            "frame_name": frame_name(it.frame), "current": it.current, "autocontinue": it.autocontinue,
            "params": [_num(p) for p in (it.param1, it.param2, it.param3, it.param4)],
            "x": _num(it.x) if isinstance(it.x, float) else int(it.x), "y": _num(it.y) if isinstance(it.y, float)
            else int(it.y), "z": _num(it.z), "position": _position(it)}


def _problem(p) -> dict:
    return {"where": p.where, "what": p.what}


def _flight_warning(text: str) -> dict:
    where, _, what = text.partition(": ")
    return {"where": where, "what": what} if what else {"where": "", "what": text}


def mission_document(path, fmt: str, mf, summary, fence=(), rally=()) -> dict:
    """The document of a loaded file (``mf``: MissionFile, ``summary``: MissionSummary; both
    None for a fence or rally list)."""
    from mavreact.mission.summary import describe_params
    items = []
    if mf is not None:
        for leg in summary.legs:
            doc = item_document(leg.item)
            doc.update({"leg_m": round(leg.distance_m, 3), "time_s": round(leg.time_s, 3), "visits": leg.visits,
                        "what": describe_params(leg.item)})
            items.append(doc)
    home = None
    if mf is not None and mf.home is not None:
        home = {"latitude": mf.home.lat_deg, "longitude": mf.home.lon_deg, "altitude_m": _num(mf.home.alt_m),
                "source": "file"}
    elif mf is not None:
        home = {"latitude": None, "longitude": None, "altitude_m": None, "source": "vehicle"}
    warnings = [_problem(w) for w in (mf.warnings if mf is not None else ())]
    warnings += [_flight_warning(w) for w in (summary.warnings if summary is not None else ())]
    totals = None
    if summary is not None:
        totals = {"distance_m": round(summary.total_distance_m, 3), "time_s": round(summary.total_time_s, 3),
                  "speeds": [{"from_item": seq, "m_s": v} for seq, v in
                             (summary.speeds or [(None, summary.limits.cruise_m_s)])],
                  "notes": list(summary.notes)}
    return {"schema": SCHEMA, "file": str(path), "format": fmt, "loaded": True, "home": home, "items": items,
            "fence": [item_document(it) for it in fence], "rally": [item_document(it) for it in rally],
            "totals": totals, "warnings": warnings, "refusals": []}


def refusal_document(path, fmt: str, error) -> dict:
    """The document of a refused file: nothing loaded, every problem with its location."""
    return {"schema": SCHEMA, "file": str(path), "format": fmt, "loaded": False, "home": None, "items": [],
            "fence": [], "rally": [], "totals": None, "warnings": [],
            "refusals": [_problem(p) for p in error.problems]}
