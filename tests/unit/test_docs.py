"""The README's quick start is what CI runs: exactly two commands, the second word for word
in .ci/run, the first a mavreact command that exists. And the documentation site (docs/,
mkdocs.yml): `mkdocs build --strict` runs in .ci/run, not here (too slow); these tests hold what
the build does not check: the generated reference pages against the code, the README's size,
and no link out of the repository."""
from __future__ import annotations

import argparse
import importlib.util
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


# ----------------------------------------------------------------------------- the documentation site
README_MAX_LINES = 250
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
OUTSIDE = re.compile(r"^[a-z][a-z0-9+.-]*:|^//", re.I)  # http:, https:, mailto:, file:, //host


def reference():
    spec = importlib.util.spec_from_file_location("mavreact_docs_reference", REPO / "docs" / "gen" / "reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def parser_tree(parser: argparse.ArgumentParser, path=("mavreact",)):
    """(command path, option strings) of every parser, walked here independently of the generator."""
    options = [s for action in parser._actions for s in action.option_strings]
    yield path, options
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                if sub.prog.split()[-1] == name:  # an alias names the same parser under its own prog
                    yield from parser_tree(sub, (*path, name))


def sections(markdown: str) -> dict[str, str]:
    """Heading text -> the text up to the next heading."""
    parts = re.split(r"^#{1,6} (.+)$", markdown, flags=re.M)
    return {parts[i].strip(): parts[i + 1] for i in range(1, len(parts) - 1, 2)}


def test_that_the_cli_reference_lists_every_subcommand_and_every_option():
    page = sections(reference().cli_markdown(build_parser()))
    tree = list(parser_tree(build_parser()))
    assert len(tree) > 30  # every command and its nested subcommands (mission upload, bench flood, ...)
    for path, options in tree:
        heading = " ".join(path)
        assert heading in page, f"no section for {heading}"
        for option in options:
            assert f"`{option}`" in page[heading], f"{heading}: {option} missing"
        assert "usage: " + heading in page[heading]


def test_that_the_parameter_reference_lists_every_parameter_with_its_range():
    mod = reference()
    specs = mod._param_specs()
    page = mod.params_markdown()
    rows = {line.split("|")[1].strip().strip("`"): line for line in page.splitlines() if line.startswith("| `")}
    assert set(rows) == {spec.name for spec in specs}
    rct_sat = rows["RCT_SAT"]
    assert "INT32" in rct_sat and "| 0 | 0 | 1 |" in rct_sat


def test_that_the_mission_command_reference_lists_every_command_of_the_table():
    from mavreact.mission import commands

    page = reference().mission_commands_markdown()
    listed = {int(m.group(1)) for m in re.finditer(r"^\| (\d+) `", page, re.M)}
    assert listed == set(commands.TABLE)
    assert "| 16 `NAV_WAYPOINT` | navigation | flown |" in page
    assert "| 216 " not in page  # DO_SPRAYER is ArduPilot's: refused, so not in the table


def test_that_the_readme_is_a_front_door_of_at_most_250_lines():
    lines = (REPO / "README.md").read_text(encoding="utf-8").splitlines()
    assert len(lines) <= README_MAX_LINES, f"README.md has {len(lines)} lines"


def markdown_files() -> list[Path]:
    skip = {".git", "site", "build", "dist", ".venv", "node_modules"}
    return sorted(p for p in REPO.rglob("*.md") if not skip & set(p.relative_to(REPO).parts))


def generated_pages() -> dict[str, str]:
    """Site path (under docs/) -> text of every page the build generates or copies in."""
    mod = reference()
    pages = {page: build() for page, build in mod.PAGES.items()}
    pages.update({page: (REPO / source).read_text(encoding="utf-8") for page, source in mod.INCLUDED.items()})
    return pages


def broken_links(text: str, where: Path, site_pages: set[Path]) -> list[str]:
    bad = []
    for target in LINK.findall(text):
        if "../shared" in target or "shared/" in target.split("#")[0]:
            bad.append(f"{target} (../shared is not in the repository)")
        elif OUTSIDE.match(target):
            bad.append(f"{target} (outside the repository)")
        elif not target.startswith("#"):
            path = (where.parent / target.split("#")[0]).resolve()
            if not path.is_relative_to(REPO):
                bad.append(f"{target} (outside the repository)")
            elif not path.exists() and path not in site_pages:
                bad.append(f"{target} (no such file)")
    return bad


def test_that_no_markdown_file_or_docs_page_links_outside_the_repository():
    docs = REPO / "docs"
    generated = generated_pages()
    site_pages = {(docs / page).resolve() for page in generated}
    problems = []
    for path in markdown_files():
        text = path.read_text(encoding="utf-8")
        if "../shared" in text:
            problems.append(f"{path.relative_to(REPO)}: names ../shared")
        problems += [f"{path.relative_to(REPO)}: {b}" for b in broken_links(text, path, site_pages)]
    for page, text in generated.items():
        where = docs / page
        if "../shared" in text:
            problems.append(f"docs/{page} (generated): names ../shared")
        problems += [f"docs/{page} (generated): {b}" for b in broken_links(text, where, site_pages)]
    assert not problems, "\n".join(problems)


def test_that_every_docs_page_is_in_the_site_navigation():
    nav = set(re.findall(r":\s*([\w/.-]+\.md)\s*$", (REPO / "mkdocs.yml").read_text(encoding="utf-8"), re.M))
    docs = REPO / "docs"
    pages = {str(p.relative_to(docs)) for p in docs.rglob("*.md")} | set(generated_pages())
    assert pages == nav, f"not in nav: {sorted(pages - nav)}; in nav, no page: {sorted(nav - pages)}"


def test_that_every_repository_path_the_docs_name_exists():
    """A file or folder named in backticks (`mavreact/...`, `sitl/...`, `tests/...`) is there: the pages
    follow the layout when it moves."""
    named = re.compile(r"`((?:mavreact|sitl|tests|mission_files|docs)/[\w./-]*)`")
    missing = []
    for path in [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md"))]:
        if "paper" in path.relative_to(REPO).parts:
            continue
        for name in named.findall(path.read_text(encoding="utf-8")):
            if not (REPO / name.rstrip("/")).exists():
                missing.append(f"{path.relative_to(REPO)}: {name}")
    assert not missing, "\n".join(missing)
