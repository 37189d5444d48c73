"""The ``mavreact`` command: a thin dispatcher over ``mavreact.commands.*``.

Each module in ``mavreact/commands/`` defines ``register(subparsers)``, adding its
sub-command(s) with ``set_defaults(func=...)``; ``func(args)`` returns an exit status. Command
modules import heavy libraries inside their functions so that ``mavreact --help`` is fast.
"""
from __future__ import annotations

import argparse
import importlib
import logging
import os
import pkgutil
import signal
import sys
import threading

from . import __version__, commands
from .errors import UserError


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: ``mavreact CMD: error: ... (see --help)``; an argument no
    parser takes is named by the (sub)command that was given it, not by ``mavreact``."""

    innermost = "mavreact"  # the prog of the last (sub)parser that parsed, the command's own

    def parse_known_args(self, args=None, namespace=None):  # type: ignore[override]
        _Parser.innermost = self.prog
        return super().parse_known_args(args, namespace)

    def parse_args(self, args=None, namespace=None):  # type: ignore[override]
        parsed, extra = self.parse_known_args(args, namespace)
        if extra:
            prog = _Parser.innermost
            self.exit(2, f"{prog}: error: unrecognized arguments: {' '.join(extra)} (see {prog} --help)\n")
        return parsed

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="mavreact",
        description="MAVLink ground station and SITL bridge for a quadrotor flown by the reactive position controller.",
    )
    parser.add_argument("--version", action="version", version=f"mavreact {__version__}")
    parser.add_argument("-v", "--verbose", dest="log_verbose", action="count", default=0,
                        help="more of the library's log on stderr (-v info, -vv debug; default: warnings)")
    parser.add_argument("-q", "--quiet", dest="log_quiet", action="store_true",
                        help="only errors from the library's log (the command's own output is unchanged)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        module.register(sub)
    from .cli_numbers import bound
    bound(parser)  # every numeric option checked against its range while parsing
    return parser


def configure_logging(command: str, verbose: int = 0, quiet: bool = False) -> None:
    """The ``mavreact`` loggers go to stderr as ``COMMAND: message``: warnings by default,
    ``-v`` adds info, ``-vv`` debug, ``-q`` leaves errors only."""
    level = logging.ERROR if quiet else (logging.WARNING, logging.INFO, logging.DEBUG)[min(verbose, 2)]
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter(f"{command}: %(message)s"))
    root = logging.getLogger("mavreact")
    root.handlers[:] = [handler]
    root.setLevel(level)
    root.propagate = False


class Terminated(BaseException):
    """SIGTERM or SIGHUP to a command without its own handling: it stops as on Ctrl-C (its
    ``finally`` blocks and context managers run: children stopped, partial files removed, an
    empty ``--out`` taken away) and exits 128 + the signal, where the default action would kill
    it on the spot. ``fly``, ``up``, ``controller``, ``sitl`` and the dashboard set their own."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _stop_on_signal(signum, frame) -> None:  # noqa: ARG001 - signal handler signature
    if os.getpid() != _main_pid:  # a forked worker (analyze's pool) dies as by default
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)
        return
    raise Terminated(signum)


_main_pid = os.getpid()


def _catch_stop_signals() -> dict:
    """Install ``_stop_on_signal`` where the default action stands; returns what to restore."""
    global _main_pid
    _main_pid = os.getpid()
    if threading.current_thread() is not threading.main_thread():
        return {}
    return {s: signal.signal(s, _stop_on_signal) for s in (signal.SIGTERM, signal.SIGHUP)
            if signal.getsignal(s) is signal.SIG_DFL}


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, a bad argument (one line, exit 2): a status like any other
        return exc.code if isinstance(exc.code, int) else 2
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    configure_logging(args.command, args.log_verbose, args.log_quiet)
    restore = _catch_stop_signals()
    code = 1
    try:
        code = _run(args)
    finally:
        for s, handler in restore.items():
            signal.signal(s, handler)
        if code != 0:  # no empty --out directory left behind by a command that failed
            from .out_dir import remove_unused_dirs
            remove_unused_dirs()
    return code


def _run(args) -> int:
    try:
        return int(args.func(args) or 0)
    except UserError as exc:
        print(f"mavreact {args.command}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        return 130
    except Terminated as exc:
        return 128 + exc.signum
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
