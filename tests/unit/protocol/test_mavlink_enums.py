"""MAVLink's result enums come from pymavlink (``mavreact/protocol/enums.py``), and no module
declares its own copy."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink

from mavreact.ground.command_client import CommandResult
from mavreact.ground.mission_client import MissionResult as GroundMissionResult
from mavreact.mission.validate import MissionResult as ValidateMissionResult
from mavreact.protocol.enums import MavResult, MissionResult
from mavreact.vehicle.commander.state_machine import MavResult as AutopilotMavResult

REPO = Path(__file__).resolve().parents[3]


def test_that_the_members_are_pymavlinks():
    for value, entry in mavlink.enums["MAV_RESULT"].items():
        if not entry.name.endswith("_ENUM_END"):
            assert MavResult[entry.name.removeprefix("MAV_RESULT_")] == value
    for value, entry in mavlink.enums["MAV_MISSION_RESULT"].items():
        if not entry.name.endswith("_ENUM_END"):
            assert MissionResult[entry.name.removeprefix("MAV_MISSION_")] == value
    assert MissionResult.INVALID_PARAM5_X == mavlink.MAV_MISSION_INVALID_PARAM5_X
    assert MavResult.CANCELLED == 6 and MavResult.UNSUPPORTED_MAV_FRAME == 9  # common.xml's, whatever pymavlink has


def test_that_the_vehicle_and_the_validator_use_the_one_enum():
    assert AutopilotMavResult is MavResult and ValidateMissionResult is MissionResult


@pytest.mark.parametrize("ground, wire, unknown", [(CommandResult, MavResult, "FAILED"),
                                                    (GroundMissionResult, MissionResult, "ERROR")])
def test_that_the_ground_results_are_the_wire_values_plus_timeout(ground, wire, unknown):
    assert {m.name: m.value for m in ground} == {**{m.name: m.value for m in wire}, "TIMEOUT": -1}
    assert ground.from_wire(int(wire.ACCEPTED)) is ground.ACCEPTED
    assert ground.from_wire(200) is ground[unknown]


def _result_enum_copies(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ClassDef) and any(ast.unparse(b).endswith("IntEnum") for b in node.bases):
            text = ast.unparse(node)
            if node.name.endswith("Result") or "MAV_RESULT_" in text or "MAV_MISSION_" in text:
                found.append(f"line {node.lineno}: class {node.name}")
    return found


ENUMS = REPO / "mavreact" / "protocol" / "enums.py"  # its type checkers' view of MavResult is the one class allowed


@pytest.mark.parametrize("path", sorted(p for p in (REPO / "mavreact").rglob("*.py") if p != ENUMS),
                         ids=lambda p: str(p.relative_to(REPO)))
def test_that_no_module_redeclares_a_mavlink_result_enum(path):
    assert not _result_enum_copies(path), f"{path.relative_to(REPO)}: use mavreact.protocol.enums"


@pytest.mark.parametrize("made", [MavResult, MissionResult], ids=lambda e: e.__name__)
def test_that_the_type_checkers_enum_is_the_one_made_from_pymavlink(made):
    """``enums.py`` declares MavResult's and MissionResult's members for mypy (the enums
    themselves are made at run time from pymavlink's tables): each declaration has the made
    enum's names and values, in the same order."""
    tree = ast.parse(ENUMS.read_text(encoding="utf-8"))
    (stub,) = [n for n in ast.walk(tree) if isinstance(n, ast.ClassDef) and n.name == made.__name__]
    declared = [(a.targets[0].id, ast.literal_eval(a.value)) for a in stub.body if isinstance(a, ast.Assign)]
    assert declared == [(m.name, m.value) for m in made]


def test_that_the_check_sees_a_copy(tmp_path):
    f = tmp_path / "x.py"
    f.write_text("import enum\nclass MavResult(enum.IntEnum):\n    ACCEPTED = 0\n")
    assert _result_enum_copies(f)
