"""``mavreact router``: a zenoh router inside this Python process (mode ``router``).

No separate ``zenohd`` binary exists for this machine, so the router is a zenoh session
opened in mode ``router``: it listens (default ``tcp/127.0.0.1:7447``), optionally connects
to other routers (``--connect tcp/otherhost:7447``, how a fleet spans machines), and takes
TLS / user-password / access-control settings from a JSON5 ``--config`` file. It prints
one ready line, then runs until SIGINT or SIGTERM and closes the session.
"""
from __future__ import annotations

import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path

from .session import Mode, build_config, close_quietly, listen_endpoints, zenoh_error_text
from .signals import install_stop_signals, restore_signals

READY_PREFIX = "zenoh router listening on"


def run_router(*, listen: Sequence[str] = (), connect: Sequence[str] = (), config_file: str | Path | None = None,
               stop: threading.Event | None = None, say: Callable[[str], None] | None = None) -> int:
    """Run the router until ``stop`` is set or SIGINT/SIGTERM arrives; returns the exit status.

    :param listen: endpoints to listen on (default ``tcp/127.0.0.1:7447`` unless the file sets some).
    :param connect: endpoints of other routers to connect to.
    :param config_file: zenoh JSON5 config (TLS, user/password, access control).
    :param stop: set it to stop the router (tests, embedding); signals also set it when this runs
        in the main thread.
    :param say: where the ready line goes (default: stdout, flushed).
    :raises UserError: bad configuration or an endpoint that cannot be listened on.
    """
    import zenoh

    from mavreact.errors import UserError

    say = say or (lambda line: print(line, flush=True))
    stop = stop or threading.Event()
    config = build_config(Mode.ROUTER, listen=listen, connect=connect, config_file=config_file)
    endpoints = listen_endpoints(config)
    previous = install_stop_signals(stop)
    session = None
    try:
        try:
            session = zenoh.open(config)
        except zenoh.ZError as exc:
            raise UserError(f"cannot start the router on {', '.join(endpoints)}: {zenoh_error_text(exc)}") from None
        line = f"{READY_PREFIX} {', '.join(endpoints)} (zid {session.zid()})"
        if connect:
            line += f", connecting to {', '.join(connect)}"
        say(line)
        while not stop.wait(0.5):
            pass
        return 0
    finally:
        close_quietly(session)
        restore_signals(previous)


if __name__ == "__main__":  # pragma: no cover - ``python -m mavreact router`` is the entry point
    sys.exit(run_router())
