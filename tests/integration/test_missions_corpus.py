"""Every real mission file of the missions corpus (``CORPUS``: kept beside the repository, not shipped
in it; files other people and tools wrote,
taken unchanged from public repositories), treated as a user's file is:

- it loads, agrees item by item with an independent reading (pymavlink's ``mavwp`` for QGC WPL
  files, plain ``json`` for QGroundControl ``.plan``/``.mission``), goes up with the real
  ``mavreact mission upload`` to a real controller and comes back unchanged with ``mission
  download`` (every mission type the file holds);
- or it is refused as a whole, each problem for a reason the table of docs/mission-file-rules.md
  lists (which also states the figure "N of M real files load" this test counts).

One vehicle serves every file. The CLI commands run in this process (``mavreact.cli.main``, the
same code ``python -m mavreact`` runs), so that 45 files cost seconds, not minutes of start-ups.
"""
from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path

import pytest
from conftest import REPO, Processes, allocate_instance
from pymavlink import mavwp
from pymavlink.dialects.v20 import ardupilotmega as apm

from mavreact.cli import main as cli_main
from mavreact.ground import mission_client
from mavreact.ground.connection import connect
from mavreact.mission import items as mi
from mavreact.mission.files import MissionFileError, read_mission_file, same_items
from mavreact.mission.files.area_files import read_area_file
from mavreact.mission.files.checks import to_float32
from mavreact.mission.files.plan_areas import read_plan_areas

pytestmark = pytest.mark.integration
# beside the repository in the team's workspace; MAVREACT_MISSIONS_CORPUS names it from a worktree elsewhere
CORPUS = Path(os.environ.get("MAVREACT_MISSIONS_CORPUS", REPO.parent / "shared" / "missions-corpus"))
NOT_MISSIONS = {"README.md", "SOURCES.tsv"}
FILES = sorted(p.name for p in CORPUS.iterdir() if p.name not in NOT_MISSIONS) if CORPUS.is_dir() else []

if not FILES:
    pytest.skip(f"the mission corpus {CORPUS} is not here (it sits beside the repository in the team's "
                "workspace)", allow_module_level=True)


RULES_DOC = REPO / "docs" / "mission-file-rules.md"


def refusal_reasons() -> list[str]:
    """The phrases of the documentation's table of refusal reasons (first column, in backticks)."""
    text = RULES_DOC.read_text()
    section = text.split("## Why a file is refused", 1)[1].split("\n## ", 1)[0]
    return [m.group(1) for line in section.splitlines() if line.startswith("| `")
            for m in [re.match(r"\| `([^`]+)`", line)] if m]


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    procs = Processes(tmp_path_factory.mktemp("corpus-vehicle"))
    i = allocate_instance(1)
    procs.mavreact("sitl", "--instance", str(i), "--speed", "max")
    procs.mavreact("controller", "--instance", str(i), "--api", "none", "--gcs", f"127.0.0.1:{18570 + i}")
    url = f"udpout:127.0.0.1:{18570 + i}"
    try:
        connect(url, timeout_s=30).close()
        yield url
    finally:
        procs.stop_all()


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


def _mavlink_leaves_empty(command: int) -> bool:
    """MAVLink's own definition of the command calls param5 and param6 "Empty"/"Reserved"."""
    entry = apm.enums["MAV_CMD"].get(command)
    return entry is not None and all(str(entry.param.get(k, "")).strip().lower().startswith(("empty", "reserved"))
                                     or not str(entry.param.get(k, "")).strip() for k in (5, 6))


def _wire_xy(frame: int, v, command: int = 0) -> float:
    """x/y as MISSION_ITEM_INT carries a file's number (MAVSDK's import rules; a fraction in a
    field the command never reads is sent as 0: docs/mission-file-rules.md rule 5)."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return 0
    if frame in mi.GLOBAL_FRAMES:
        return int(round(float(v) * 1e7))
    if frame in mi.LOCAL_FRAMES:
        return round(float(v) * 1e4) / 1e4
    if float(v) != int(float(v)) and _mavlink_leaves_empty(command):
        return 0
    return int(float(v))


def _compare(item, frame, command, params4, x, y, z, autocontinue, where):
    assert (item.frame, item.command, item.autocontinue) == (frame, command, autocontinue), where
    for k, p in enumerate(params4):
        assert _same(getattr(item, f"param{k + 1}"), to_float32(math.nan if p is None else float(p))), (where, k)
    assert item.x == _wire_xy(frame, x, command) and item.y == _wire_xy(frame, y, command), where
    assert _same(item.z, to_float32(math.nan if z is None else float(z))), where


def check_against_mavwp(path: Path, items) -> None:
    loader = mavwp.MAVWPLoader()
    loader.load(str(path))
    rows = [loader.wp(k) for k in range(loader.count())]
    assert len(rows) == len(items) + 1, "mavwp reads the home row too"
    for item, w in zip(items, rows[1:]):
        p1 = w.param1 - 1 if w.command == mi.DO_JUMP else w.param1  # WPL numbers jump targets with home as 0
        _compare(item, w.frame, w.command, (p1, w.param2, w.param3, w.param4), w.x, w.y, w.z, w.autocontinue,
                 f"{path.name} item {item.seq}")


def _structure_scan_count(raw) -> int:
    """QGroundControl's StructureScanComplexItem::lastSequenceNumber: per layer every vertex, back
    to the first and the two trigger commands; the ROI pair and the entrance and exit."""
    camera = raw["CameraCalc"]
    layers = max(math.ceil(max(raw["StructureHeight"] - raw["ScanBottomAlt"], 0) / camera["AdjustedFootprintFrontal"]),
                 1)
    return (len(raw["polygon"]) + 1 + 2) * layers + 2 + 2


def _json_items(raw_items) -> list[dict | None]:
    """The simple items of a plan; None for each item a StructureScan generates (QGroundControl
    saves none of them: only their count is known independently)."""
    out: list[dict | None] = []
    for raw in raw_items:
        if raw.get("type") == "ComplexItem" and raw.get("complexItemType") == "StructureScan":
            out.extend([None] * _structure_scan_count(raw))
        elif raw.get("type") == "ComplexItem":
            out.extend(raw["TransectStyleComplexItem"]["Items"])
        elif raw.get("type") == "missionItem":  # the legacy .mission layout
            out.append({"command": raw["command"], "frame": raw["frame"], "autoContinue": raw["autoContinue"],
                        "doJumpId": raw.get("doJumpId", raw.get("id")),
                        "params": [raw.get(f"param{k}", 0) for k in range(1, 5)] + list(raw["coordinate"])})
        else:
            out.append(raw)
    return out


def check_against_json(path: Path, items) -> None:
    doc = json.loads(path.read_text())
    raw = _json_items(doc["mission"]["items"] if doc.get("fileType") == "Plan" else doc["items"])
    assert len(raw) == len(items)
    index_of_jump_id = {r["doJumpId"]: k for k, r in enumerate(raw) if r is not None and "doJumpId" in r}
    for item, r in zip(items, raw):
        if r is None:
            continue  # generated (tests/unit/mission/test_structure_scan.py checks those against QGroundControl's rules)
        params = list(r["params"]) if len(r["params"]) == 7 else list(r["params"]) + list(r["coordinate"])
        if r["command"] == mi.DO_JUMP:
            params[0] = index_of_jump_id[params[0]]
        _compare(item, r["frame"], r["command"], params[:4], params[4], params[5], params[6],
                 int(r["autoContinue"]), f"{path.name} item {item.seq}")


@pytest.mark.parametrize("name", FILES)
def test_that_a_real_file_loads_round_trips_and_agrees_or_is_refused_for_a_listed_reason(vehicle, tmp_path, name):
    path = CORPUS / name
    area = read_area_file(path.read_text(encoding="utf-8-sig"), str(path)) if path.suffix != ".plan" else None
    if area is not None:  # a fence or rally list that sits beside missions: uploaded as that type
        kind, area_items = area
        assert cli_main(["mission", "upload", str(path), "--connect", vehicle]) == 0
        conn = connect(vehicle, timeout_s=10)
        try:
            back = mission_client.download(conn, mission_type=kind)
        finally:
            conn.close()
        assert back.ok and same_items(back.items, [it.replace(mission_type=kind) for it in area_items])
        return
    try:
        mission = read_mission_file(path)
    except MissionFileError as exc:
        reasons = refusal_reasons()
        assert reasons, "docs/mission-file-rules.md lists the reasons a file is refused"
        for problem in exc.problems:
            assert any(r in problem.what for r in reasons), f"{name}: {problem} is not a reason docs/mission-file-rules.md lists"
        return
    if path.suffix == ".plan" or path.read_text(encoding="utf-8-sig").lstrip().startswith("{"):
        check_against_json(path, mission.items)
    else:
        check_against_mavwp(path, mission.items)
    assert cli_main(["mission", "upload", str(path), "--connect", vehicle]) == 0
    out = tmp_path / ("back.plan" if path.suffix == ".plan" else "back.waypoints")
    assert cli_main(["mission", "download", str(out), "--connect", vehicle]) == 0
    back = read_mission_file(out)
    assert same_items(back.items, mission.items), f"{name}: the vehicle's mission differs from the file's"
    if path.suffix == ".plan":
        fence, rally = read_plan_areas(path.read_text(), str(path))
        fence_back, rally_back = read_plan_areas(out.read_text(), str(out))
        assert same_items(fence_back, fence) and same_items(rally_back, rally)


def test_that_most_real_files_load():
    """The count docs/mission-file-rules.md states ("N of M real files load")."""
    loaded = 0
    for name in FILES:
        path = CORPUS / name
        if path.suffix != ".plan" and read_area_file(path.read_text(encoding="utf-8-sig"), str(path)) is not None:
            loaded += 1  # a fence or rally list: `mission upload` sends it as that type
            continue
        try:
            read_mission_file(path)
            loaded += 1
        except MissionFileError:
            pass
    stated = re.search(r"(\d+) of (\d+) real files load", RULES_DOC.read_text())
    assert stated, "docs/mission-file-rules.md states how many real files load"
    assert (int(stated.group(1)), int(stated.group(2))) == (loaded, len(FILES))
