"""The library reports through ``logging``; the CLI decides where it goes and how much
(``mavreact -v`` / ``-q``), as MAVSDK and cflib leave it to the application."""
from __future__ import annotations

import ast
import logging
from pathlib import Path

import pytest

from mavreact.cli import build_parser, configure_logging

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def restore_logging():
    root = logging.getLogger("mavreact")
    saved = root.handlers[:], root.level, root.propagate
    yield
    root.handlers[:], root.level, root.propagate = saved[0], saved[1], saved[2]


@pytest.mark.parametrize("verbose, quiet, shown", [
    (0, False, {"warning", "error"}),
    (1, False, {"info", "warning", "error"}),
    (2, False, {"debug", "info", "warning", "error"}),
    (0, True, {"error"}),
])
def test_that_the_cli_sets_how_much_is_logged(capsys, restore_logging, verbose, quiet, shown):
    configure_logging("controller", verbose, quiet)
    log = logging.getLogger("mavreact.vehicle.vehicle")
    for level in ("debug", "info", "warning", "error"):
        getattr(log, level)("%s %d", level, 7)
    err = capsys.readouterr().err.splitlines()
    assert err == [f"controller: {level} 7" for level in ("debug", "info", "warning", "error") if level in shown]


def test_that_the_options_are_on_the_top_level_parser():
    args = build_parser().parse_args(["-vv", "-q", "sitl"])
    assert args.log_verbose == 2 and args.log_quiet is True


def _stderr_prints(path: Path) -> list[int]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return [node.lineno for node in ast.walk(tree)
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "print"
            and any(k.arg == "file" and ast.unparse(k.value) == "sys.stderr" for k in node.keywords)]


@pytest.mark.parametrize("path", sorted((REPO / "mavreact" / "vehicle").rglob("*.py")),
                         ids=lambda p: str(p.relative_to(REPO)))
def test_that_vehicle_code_logs_instead_of_printing_to_stderr(path):
    assert _stderr_prints(path) == [], f"{path.relative_to(REPO)}: use logging.getLogger(__name__)"
