"""The package boundary of docs/architecture.md: ``sitl`` imports nothing from ``mavreact``, and the
controller and the ground side know the simulator only through MAVLink and the client API it
publishes (``sitl.CLIENT_API``: its contract, its wire protocol and scalings, its geodesy and
frame conventions), never through its plant."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

import sitl

REPO = Path(__file__).resolve().parents[3]
CLIENT_API = set(sitl.CLIENT_API)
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
def test_that_the_controller_side_uses_only_the_simulators_client_api(path):
    from_sitl = {m for m in imported_modules(path) if m == "sitl" or m.startswith("sitl.")}
    # "from sitl.geodesy import Home" records both sitl.geodesy and sitl.geodesy.Home
    bad = {m for m in from_sitl if not any(m == p or m.startswith(p + ".") for p in CLIENT_API | {"sitl.CLIENT_API"})}
    assert not bad, f"{path.relative_to(REPO)} imports the plant (not in sitl.CLIENT_API): {sorted(bad)}"


@pytest.mark.parametrize("module", sorted(CLIENT_API))
def test_that_the_client_api_stands_alone_and_says_so(module):
    path = REPO / (module.replace(".", "/") + ".py")
    tree = ast.parse(path.read_text(encoding="utf-8"))
    inside = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module:
            inside.add(f"sitl.{node.module}")
    inside |= {m for m in imported_modules(path) if m.startswith("sitl.")}
    bad = {m for m in inside if not any(m == p or m.startswith(p + ".") for p in CLIENT_API)}
    assert not bad, f"{module} is published but drags in the plant: {sorted(bad)}"
    doc = " ".join((ast.get_docstring(tree) or "").split())
    assert "sitl's client API" in doc, f"{module} is published: its docstring should say it is part of sitl's client API"


def test_that_the_check_sees_a_plant_import(tmp_path):
    f = tmp_path / "x.py"
    f.write_text("def f():\n    from sitl.simulator import Simulator\n")
    assert "sitl.simulator" in imported_modules(f)


def test_that_every_test_module_has_a_unique_basename():
    # tests/ has no __init__.py: pytest imports test modules by basename, so two files of
    # one name in unit/ and integration/ stop the whole collection
    names = [p.name for p in (REPO / "tests").rglob("test_*.py")]
    assert sorted(n for n in set(names) if names.count(n) > 1) == []
