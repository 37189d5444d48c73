"""The contract (docs/architecture.md) has one home each side: ``sitl/contract.py`` for the sim link,
``mavreact/contract.py`` for the rest. Its numbers are checked against the written rule, and no
other module of ``mavreact/`` or ``sitl/`` may write a port number or the sysid rule again."""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink

from mavreact import contract
from sitl import contract as sim_contract

REPO = Path(__file__).resolve().parents[2]
HOMES = {"sitl/contract.py", "mavreact/contract.py"}
PORTS = (4560, 18570, 14580, 14540, 14550, 7447)
PORT_IN_TEXT = re.compile(r"(?<!\d)(?:" + "|".join(map(str, PORTS)) + r")(?!\d)")
CONTRACT_NAMES = {"GCS_SYSID", "GCS_COMPID", "MAV_TYPE_GCS", "MAV_AUTOPILOT_INVALID", "GCS_PORT_BASE",
                  "GCS_PEER_PORT", "API_PORT_BASE", "API_PEER_BASE", "SIM_PORT_BASE", "ZENOH_PORT"}
CONTRACT_FUNCTIONS = {"is_vehicle_heartbeat", "vehicle_sysid", "sim_port", "gcs_port", "api_port", "api_peer_port"}
# documented exceptions: "path": "why this module may write a contract number"; docstrings and
# comments are documentation and always allowed
ALLOWED: dict[str, str] = {}


def test_that_the_numbers_are_the_written_rule():
    for i in (0, 1, 7, 254, 255, 256, 2000):
        assert contract.sim_port(i) == 4560 + i
        assert contract.gcs_port(i) == 18570 + i
        assert contract.api_port(i) == 14580 + i
        assert contract.api_peer_port(i) == 14540 + i
        assert contract.vehicle_sysid(i) == 1 + i % 255
        assert 1 <= contract.vehicle_sysid(i) <= 255
    assert contract.GCS_PEER_PORT == 14550 and contract.ZENOH_PORT == 7447
    assert contract.DEFAULT_ZENOH_ENDPOINT == "tcp/127.0.0.1:7447"
    assert contract.gcs_url(3) == "udpout:127.0.0.1:18573" and contract.DEFAULT_GCS_URL == "udpout:127.0.0.1:18570"
    assert contract.sim_port is sim_contract.sim_port and contract.vehicle_sysid is sim_contract.vehicle_sysid
    assert sim_contract.sim_port(sim_contract.MAX_INSTANCE) == 65535


def test_that_the_mavlink_values_are_pymavlinks():
    assert contract.MAV_TYPE_GCS == mavlink.MAV_TYPE_GCS
    assert contract.MAV_AUTOPILOT_INVALID == mavlink.MAV_AUTOPILOT_INVALID
    assert contract.GCS_COMPID == mavlink.MAV_COMP_ID_MISSIONPLANNER
    assert contract.GCS_SYSID == 255


def _heartbeat(mav_type: int, autopilot: int):
    return mavlink.MAVLink_heartbeat_message(mav_type, autopilot, 0, 0, mavlink.MAV_STATE_ACTIVE, 3)


def test_that_a_vehicle_heartbeat_is_an_autopilots_and_not_a_ground_stations():
    assert contract.is_vehicle_heartbeat(_heartbeat(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4))
    assert not contract.is_vehicle_heartbeat(_heartbeat(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID))
    assert not contract.is_vehicle_heartbeat(_heartbeat(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_PX4))
    assert not contract.is_vehicle_heartbeat(_heartbeat(mavlink.MAV_TYPE_CAMERA, mavlink.MAV_AUTOPILOT_INVALID))


def _docstrings(tree: ast.AST) -> set[int]:
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                out.add(id(first.value))
    return out


def contract_copies(source: str) -> list[str]:
    """Where ``source`` writes a contract number, the sysid rule or a contract name again."""
    tree = ast.parse(source)
    docs = _docstrings(tree)
    found = []
    for node in ast.walk(tree):
        line = getattr(node, "lineno", 0)
        if isinstance(node, ast.Constant) and id(node) not in docs:
            if isinstance(node.value, int) and not isinstance(node.value, bool) and node.value in PORTS:
                found.append(f"line {line}: port number {node.value}")
            elif isinstance(node.value, str) and PORT_IN_TEXT.search(node.value):
                found.append(f"line {line}: port number in {node.value!r}")
        elif (isinstance(node, ast.BinOp) and isinstance(node.op, ast.Mod)
              and isinstance(node.right, ast.Constant) and node.right.value == 255):
            found.append(f"line {line}: the sysid rule (% 255)")
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for t in targets:
                for name in ast.walk(t):
                    if isinstance(name, ast.Name) and name.id in CONTRACT_NAMES:
                        found.append(f"line {line}: defines {name.id}")
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name in CONTRACT_FUNCTIONS:
            found.append(f"line {line}: defines {node.name}()")
    return found


def library_files() -> list[Path]:
    return sorted(p for root in ("mavreact", "sitl") for p in (REPO / root).rglob("*.py"))


@pytest.mark.parametrize("path", library_files(), ids=lambda p: str(p.relative_to(REPO)))
def test_that_no_module_writes_the_contract_again(path):
    rel = str(path.relative_to(REPO))
    if rel in HOMES or rel in ALLOWED:
        return
    found = contract_copies(path.read_text(encoding="utf-8"))
    assert not found, f"{rel} writes the contract again (use mavreact.contract / sitl.contract): {found}"


@pytest.mark.parametrize("source", [
    "PORT = 18570 + i\n",
    "url = f'udpout:127.0.0.1:{18570 + i}'\n",
    "HELP = 'default tcp/127.0.0.1:7447'\n",
    "sysid = 1 + instance % 255\n",
    "GCS_SYSID = 255\n",
    "MAV_TYPE_GCS, X = 6, 1\n",
    "def is_vehicle_heartbeat(msg):\n    return True\n",
])
def test_that_the_check_sees_a_copy(source):
    assert contract_copies(source)


def test_that_the_check_leaves_documentation_and_other_numbers_alone():
    source = '"""Listens on 18570+i."""\n\ndef f():\n    """Sends to 14550."""\n    return x % 256 + 45600  # 4560\n'
    assert contract_copies(source) == []
