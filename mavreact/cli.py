"""The ``mavreact`` command: a thin dispatcher over ``mavreact.commands.*``.

Each module in ``mavreact/commands/`` defines ``register(subparsers)``, adding its
sub-command(s) with ``set_defaults(func=...)``; ``func(args)`` returns an exit status. Command
modules import heavy libraries inside their functions so that ``mavreact --help`` is fast.
"""
from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys

from . import __version__, commands
from .errors import UserError


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: ``mavreact CMD: error: ... (see --help)``."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="mavreact",
        description="MAVLink ground station and SITL bridge for a quadrotor flown by the reactive position controller.",
    )
    parser.add_argument("--version", action="version", version=f"mavreact {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except UserError as exc:
        print(f"mavreact {args.command}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # output piped into `head` and the like
        try:
            sys.stdout = open(os.devnull, "w")
        except OSError:
            pass
        return 0
    except ValueError as exc:  # validation errors of dataclasses (airframe, gains, ...)
        print(f"mavreact {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
