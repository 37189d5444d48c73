"""How ``mavreact fly`` is stopped: Ctrl-C, SIGTERM, SIGHUP (a closed terminal) or ``q`` become
``Interrupted``, raised once; the clean-up that follows runs with those signals ignored."""
from __future__ import annotations

import contextlib
import signal


class Interrupted(BaseException):
    """Ctrl-C, SIGTERM or ``q``: stop everything, keep the log."""

    def __init__(self, signum: int | None, text: str) -> None:
        super().__init__(text)
        self.signum = signum


class StopSignals:
    """SIGINT/SIGTERM/SIGHUP (a closed terminal) raise ``Interrupted`` once; during the clean-up they
    are ignored.

    Inside ``critical()`` (starting processes) a signal is held back until the block ends: an
    exception raised inside ``Popen`` would leave a started child that nobody knows about."""

    def __enter__(self) -> StopSignals:
        self.deferring = False
        self.pending: int | None = None
        self.old = {s: signal.signal(s, self._raise) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
        return self

    def _raise(self, signum, frame) -> None:
        if self.deferring:
            self.pending = signum
            return
        self.hold()
        raise Interrupted(signum, f"stopped by {signal.Signals(signum).name}")

    @contextlib.contextmanager
    def critical(self):
        self.deferring = True
        try:
            yield
        finally:
            self.deferring = False
            if self.pending is not None:
                self._raise(self.pending, None)

    def hold(self) -> None:
        for s in self.old:
            signal.signal(s, signal.SIG_IGN)

    def __exit__(self, *exc) -> None:
        for s, handler in self.old.items():
            signal.signal(s, handler)
