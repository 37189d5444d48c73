"""SIGINT/SIGTERM set a ``threading.Event`` so long-running bus processes stop cleanly
(closing their zenoh sessions) instead of dying with a traceback."""
from __future__ import annotations

import signal
import threading


def install_stop_signals(stop: threading.Event) -> dict:
    """Make SIGINT and SIGTERM set ``stop``; returns the previous handlers (empty off the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        return {}
    previous = {}
    for signum in (signal.SIGINT, signal.SIGTERM):
        previous[signum] = signal.signal(signum, lambda *_: stop.set())
    return previous


def restore_signals(previous: dict) -> None:
    """Put back the handlers :func:`install_stop_signals` replaced."""
    for signum, handler in previous.items():
        signal.signal(signum, handler)
