"""The README's quick start is what CI runs: exactly two commands, the second word for word
in .ci/run, the first a mavreact command that exists."""
from __future__ import annotations

import re
from pathlib import Path

from mavreact.cli import build_parser

REPO = Path(__file__).resolve().parents[2]


def quick_start() -> list[str]:
    text = (REPO / "README.md").read_text(encoding="utf-8")
    section = text.split("## Quick start", 1)[1]
    block = re.search(r"```bash\n(.*?)```", section, re.S).group(1)
    return [line for line in block.splitlines() if line.strip()]


def test_that_the_quick_start_is_two_commands_and_ci_runs_the_second_word_for_word():
    install_and_run, test = quick_start()
    assert test == "pip install '.[test]' && pytest"
    ci = (REPO / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert test in ci


def test_that_the_main_job_is_a_real_mavreact_command():
    install_and_run, _ = quick_start()
    pip, run = (part.strip() for part in install_and_run.split("&&"))
    assert pip == "pip install ."
    words = run.split()
    assert words[0] == "mavreact"
    build_parser().parse_args(words[1:])  # exits (SystemExit) on an unknown command or flag
