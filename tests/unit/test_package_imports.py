"""Imports inside ``mavreact/`` follow its package notes: no two modules import each other,
directly or round a longer loop (each import, at module level or inside a function, points
one way), and each package imports only the packages its ``__init__`` docstring names under
"May import:" (besides the shared top-level modules)."""
from __future__ import annotations

import ast
import functools
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def module_name(path: Path) -> str:
    parts = list(path.relative_to(REPO).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _type_checking_only(tree: ast.AST) -> set[int]:
    """ids of the import nodes under ``if TYPE_CHECKING:`` (never run)."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            out.update(id(n) for stmt in node.body for n in ast.walk(stmt))
    return out


def imports_of(path: Path, modules: set[str]) -> set[str]:
    """The modules of ``modules`` that ``path`` imports (relative imports resolved)."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip = _type_checking_only(tree)
    out = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name in modules)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                if sub in modules:
                    out.add(sub)
                elif target in modules:
                    out.add(target)
    out.discard(name)
    return out


@functools.cache
def import_graph(root: str) -> dict[str, set[str]]:
    files = sorted((REPO / root).rglob("*.py"))
    modules = {module_name(p) for p in files}
    return {module_name(p): imports_of(p, modules) for p in files}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


@pytest.mark.parametrize("root", ["mavreact", "sitl"])
def test_that_no_modules_import_each_other(root):
    assert cycles(import_graph(root)) == []


def test_that_the_check_sees_a_cycle(tmp_path):
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(graph) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


SHARED = {"mavreact", "contract", "errors", "processes", "atomic_file", "out_dir", "controller_option",
          "sampled_csv", "input_file", "log_file", "protocol"}
PACKAGES = sorted(p.parent.name for p in (REPO / "mavreact").glob("*/__init__.py"))
TOP_MODULES = sorted(p.stem for p in (REPO / "mavreact").glob("*.py") if p.stem != "__init__")


def declared_imports(package: str) -> set[str]:
    """The packages named (``mavreact.X``) in the "May import:" paragraph of a package's docstring."""
    doc = ast.get_docstring(ast.parse((REPO / "mavreact" / package / "__init__.py").read_text(encoding="utf-8"))) or ""
    paragraph = doc.partition("May import:")[2].split("\n\n")[0]
    return set(re.findall(r"mavreact\.(\w+)", paragraph)) & set(PACKAGES + TOP_MODULES)


def package_of(module: str) -> str:
    """``mavreact.protocol.codec`` -> ``vehicle``, ``mavreact.launcher`` -> ``launcher``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else module


@pytest.mark.parametrize("package", PACKAGES)
def test_that_a_package_imports_only_what_its_note_allows(package):
    doc = (REPO / "mavreact" / package / "__init__.py").read_text(encoding="utf-8")
    assert "May import:" in doc, f"mavreact/{package}/__init__.py: its docstring should say what it may import"
    allowed = declared_imports(package)
    graph = import_graph("mavreact")
    used = {package_of(t) for m, targets in graph.items() if package_of(m) == package for t in targets}
    extra = sorted(u for u in used - SHARED - {package} if u not in allowed)
    assert not extra, f"mavreact.{package} imports {extra}, which its package note does not allow"


def test_that_the_note_is_read():
    assert declared_imports("control") - SHARED == set() and "control" in declared_imports("mission")


LINK_INTERFACE = "mavreact.vehicle.link.transport"


@pytest.mark.parametrize("package", ["ground", "dashboard", "flightlog", "bus"])
def test_that_the_ground_side_reads_the_protocol_not_the_autopilot(package):
    """What both ends of a link share lives in ``mavreact.protocol``; the ground side, the dashboard,
    the flight log and the bus reach the autopilot only for the ``Link`` interface a bus link implements."""
    graph = import_graph("mavreact")
    reached = sorted({t for m, targets in graph.items() if package_of(m) == package for t in targets
                      if package_of(t) == "vehicle" and t != LINK_INTERFACE})
    assert reached == [], f"mavreact.{package} imports the autopilot: {reached}"
