"""The package boundary of ARCHITECTURE.md: ``sitl`` imports nothing from ``mavreact``, and the
controller knows the vehicle only through MAVLink, so it may use sitl's pure maths (geodesy,
quaternions, the array-generic op namespaces) but never its plant."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PURE_MATHS = {"sitl.geodesy", "sitl.quaternion", "sitl.mathops",
              "sitl.wire",  # the sim link's codec, shared by both ends
              "sitl.busypoll",  # the sim link's lockstep wait, shared by both ends
              "sitl.contract"}  # the simulator's published ports and sysid rule
# everything that runs in the controller process or on the ground side
CONTROLLER_SIDE = ["mavreact/vehicle", "mavreact/control", "mavreact/mission", "mavreact/ground",
                   "mavreact/dashboard", "mavreact/bus", "mavreact/commands/controller.py", "mavreact/contract.py"]


def imported_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    names = set()
    for node in ast.walk(tree):  # function-local imports included
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def python_files(*roots: str) -> list[Path]:
    out = []
    for root in roots:
        p = REPO / root
        out.extend([p] if p.is_file() else sorted(p.rglob("*.py")))
    return out


@pytest.mark.parametrize("path", python_files("sitl"), ids=lambda p: str(p.relative_to(REPO)))
def test_that_the_simulator_imports_nothing_from_mavreact(path):
    bad = {m for m in imported_modules(path) if m == "mavreact" or m.startswith("mavreact.")}
    assert not bad, f"{path.name} imports {sorted(bad)}"


@pytest.mark.parametrize("path", python_files(*CONTROLLER_SIDE), ids=lambda p: str(p.relative_to(REPO)))
def test_that_the_controller_side_uses_only_the_simulators_pure_maths(path):
    from_sitl = {m for m in imported_modules(path) if m == "sitl" or m.startswith("sitl.")}
    # "from sitl.geodesy import Home" records both sitl.geodesy and sitl.geodesy.Home
    bad = {m for m in from_sitl if not any(m == p or m.startswith(p + ".") for p in PURE_MATHS)}
    assert not bad, f"{path.relative_to(REPO)} imports the plant: {sorted(bad)}"


def test_that_the_check_sees_a_plant_import(tmp_path):
    f = tmp_path / "x.py"
    f.write_text("def f():\n    from sitl.simulator import Simulator\n")
    assert "sitl.simulator" in imported_modules(f)


def test_that_every_test_module_has_a_unique_basename():
    # tests/ has no __init__.py: pytest imports test modules by basename, so two files of
    # one name in unit/ and integration/ stop the whole collection
    names = [p.name for p in (REPO / "tests").rglob("test_*.py")]
    assert sorted(n for n in set(names) if names.count(n) > 1) == []
