"""The reference pages of the documentation, generated from the code so that they cannot drift:
the command line (``mavreact.cli.build_parser``), the vehicle's parameters (their ``SPECS``) and
the mission commands (``mavreact.mission.commands.TABLE``).

Each function returns a markdown string; ``gen_pages.py`` writes them into the site through
mkdocs-gen-files, and ``tests/unit/test_docs.py`` calls them directly.
"""
from __future__ import annotations

import argparse
import math
import re
from collections.abc import Iterator

USAGE_WIDTH = 100  # columns of the usage blocks, fixed so that the page does not depend on the terminal


def _cell(text: str) -> str:
    """A table cell: no line breaks, pipes escaped outside code spans (inside one a pipe is literal)."""
    parts = re.split(r"(``.*?``|`[^`]*`)", " ".join(str(text).split()))
    return "".join(part if part.startswith("`") else part.replace("|", "\\|") for part in parts)


def _code(text: str) -> str:
    """Inline code that survives backticks inside."""
    text = str(text)
    return f"`` {text} ``" if "`" in text else f"`{text}`"


# ----------------------------------------------------------------------------- the command line
def walk_parsers(parser: argparse.ArgumentParser,
                 path: tuple[str, ...] = ("mavreact",)) -> Iterator[tuple[tuple[str, ...], argparse.ArgumentParser, str]]:
    """Every (sub)parser, depth first, in the order ``--help`` lists them: (command path, parser,
    the help line its parent gives it). An alias of a subcommand is reported once, under its name."""
    yield from _walk(parser, path, parser.description or "")


def _walk(parser, path, help_text):
    yield path, parser, help_text
    for action in parser._actions:
        if not isinstance(action, argparse._SubParsersAction):
            continue
        helps = {choice.dest: choice.help or "" for choice in action._choices_actions}
        seen: set[int] = set()
        for name, sub in action.choices.items():
            if id(sub) in seen:
                continue
            seen.add(id(sub))
            yield from _walk(sub, (*path, name), helps.get(name, "") or sub.description or "")


def _usage(parser: argparse.ArgumentParser) -> str:
    formatter = parser.formatter_class(prog=parser.prog, width=USAGE_WIDTH)
    formatter.add_usage(parser.usage, parser._actions, parser._mutually_exclusive_groups)
    return formatter.format_help().strip()


def _help(parser: argparse.ArgumentParser, action: argparse.Action) -> str:
    if action.help in (None, argparse.SUPPRESS):
        return ""
    formatter = parser.formatter_class(prog=parser.prog, width=USAGE_WIDTH)
    try:
        return formatter._expand_help(action)
    except (KeyError, TypeError, ValueError):
        return str(action.help)


def _metavar(parser: argparse.ArgumentParser, action: argparse.Action) -> str:
    if action.nargs == 0:
        return ""
    formatter = parser.formatter_class(prog=parser.prog, width=USAGE_WIDTH)
    if action.option_strings:
        return formatter._format_args(action, action.dest.upper())
    return formatter._format_args(action, action.dest)


def _default(action: argparse.Action) -> str:
    if action.nargs == 0 or action.default in (None, argparse.SUPPRESS, False) or action.required:
        return ""
    if isinstance(action.default, float) and not math.isfinite(action.default):
        return str(action.default)
    if isinstance(action.default, (list, tuple)) and not action.default:
        return ""
    if isinstance(action.default, (list, tuple)):
        return " ".join(str(v) for v in action.default)
    return str(action.default)


def cli_markdown(parser: argparse.ArgumentParser | None = None) -> str:
    """The CLI reference: every command and subcommand, its usage, its help and every option."""
    if parser is None:
        from mavreact.cli import build_parser

        parser = build_parser()
    out = ["# Command-line reference", "",
           "Generated from `mavreact.cli.build_parser()` when the site is built; `mavreact COMMAND --help` "
           "prints the same. Bad input gets one line on stderr and exit 2, a refused or failed operation "
           "exit 1 (see [the command line](../usage.md)).", ""]
    for path, sub, help_text in walk_parsers(parser):
        level = min(len(path) + 1, 6)
        out += ["#" * level + " " + " ".join(path), ""]
        if help_text:
            out += [_cell(help_text), ""]
        if sub.description and sub.description != help_text:
            out += [sub.description.strip(), ""]
        out += ["```text", _usage(sub), "```", ""]
        rows = []
        for action in sub._actions:
            if isinstance(action, argparse._SubParsersAction):
                names = ", ".join(_code(name) for name in dict.fromkeys(action.choices))
                rows.append((_code(action.metavar or "COMMAND"), names, "", "one of the subcommands below"))
                continue
            if action.option_strings:
                name = ", ".join(_code(s) for s in action.option_strings)
            else:
                name = _code(action.metavar or action.dest)
            meta = _metavar(sub, action)
            text = _help(sub, action)
            if action.help == argparse.SUPPRESS:
                text = "(hidden from --help)"
            rows.append((name, _code(meta) if meta and action.option_strings else "", _default(action), text))
        if rows:
            out += ["| option | value | default | what |", "| --- | --- | --- | --- |"]
            out += [f"| {name} | {meta} | {_code(default) if default else ''} | {_cell(text)} |"
                    for name, meta, default, text in rows]
            out.append("")
    return "\n".join(out)


# ----------------------------------------------------------------------------- parameters
def _param_specs():
    from mavreact.vehicle.services.params import SPECS

    return SPECS


def _number(value: float) -> str:
    if isinstance(value, int) or (isinstance(value, float) and value.is_integer() and abs(value) < 1e15):
        return str(int(value))
    return f"{value:.6g}"


def params_markdown(specs=None) -> str:
    """The parameter table: every parameter the vehicle declares, its type, default, range and unit."""
    specs = _param_specs() if specs is None else specs
    out = ["# Parameter reference", "",
           f"The {len(specs)} parameters the vehicle declares, generated from their specifications "
           "(`SPECS`) when the site is built. INT32 parameters travel byte-wise in the float field "
           "(see [services](../services.md#parameters-and-their-types)); a `PARAM_SET` outside the range "
           "is answered `VALUE_OUT_OF_RANGE` with the unchanged value.", "",
           "| name | type | default | min | max | unit | meaning |",
           "| --- | --- | --- | --- | --- | --- | --- |"]
    for spec in specs:
        kind = "INT32" if spec.integer else "REAL32"
        out.append(f"| `{spec.name}` | {kind} | {_number(spec.default)} | {_number(spec.min)} | {_number(spec.max)} "
                   f"| {_cell(spec.unit)} | {_cell(spec.description)} |")
    out.append("")
    return "\n".join(out)


# ----------------------------------------------------------------------------- mission commands
HANDLER_NOTE = ("handed to the vehicle's command handler, as a COMMAND_INT would be "
                "(see [payload](../payload.md))")


def mission_commands_markdown(table=None) -> str:
    """The mission-command table: every MAV_CMD the mission table knows, what the vehicle does with it."""
    from mavreact.mission import commands

    table = commands.TABLE if table is None else table
    out = ["# Mission-command reference", "",
           "Generated from the one command table, `mavreact/mission/commands.py`, when the site is built. "
           "The vehicle's upload check and the file loader read the same table, so a file loads exactly when "
           "the vehicle would accept its upload. A command missing here is refused: "
           "\"216 DO_SPRAYER, ArduPilot only: not flown by this vehicle\", "
           "\"N NAME: not a mission command this vehicle flies\" (see [the refusal table]"
           "(../mission-file-rules.md#why-a-file-is-refused)).", "",
           "| command | kind | support | params read | how |", "| --- | --- | --- | --- | --- |"]
    for number in sorted(table):
        spec = table[number]
        note = _cell(spec.note) if spec.note else HANDLER_NOTE if spec.support is commands.Support.HANDLER else ""
        if spec.note and spec.support is commands.Support.HANDLER:
            note += " (see [payload](../payload.md))"
        params = ", ".join(f"{i}: {label}" for i, label in enumerate(spec.params, 1) if label)
        out.append(f"| {number} `{spec.name}` | {spec.kind.value} | {spec.support.value} | {_cell(params)} | {note} |")
    out.append("")
    return "\n".join(out)


# pages that live beside the code they document, copied into the site as they are
INCLUDED = {
    "bus/fleet.md": "mavreact/bus/fleet.md",
    "bus/security.md": "mavreact/bus/security.md",
}

PAGES = {
    "reference/cli.md": cli_markdown,
    "reference/parameters.md": params_markdown,
    "reference/mission-commands.md": mission_commands_markdown,
}
