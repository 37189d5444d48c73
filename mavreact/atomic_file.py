"""Writing a file whole or not at all: the one atomic write of mavreact (the vehicle's stored
state and parameters, mission files, downloaded logs, reports and results).

:func:`write_atomic` writes into a temporary file beside the target, flushes and fsyncs it,
gives it the target's permissions (an existing file keeps its own; a new one gets
``new_mode``), renames it over the target and fsyncs the directory, so a reader, a crash or a
full disk never leaves a half-written file: the target is either as it was or complete.
"""
from __future__ import annotations

import errno
import os
import tempfile
import threading
from pathlib import Path


def write_atomic(path: str | os.PathLike, data: str | bytes, new_mode: int = 0o600) -> None:
    """``data`` (text as UTF-8 with ``\\n`` line ends, or bytes) into ``path`` atomically and
    durably. Raises ``OSError`` (no such directory, full disk, read-only) with ``path`` left as
    it was and no temporary file behind."""
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)
    try:
        if isinstance(data, bytes):
            with os.fdopen(fd, "wb") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
        else:
            with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
        try:
            mode = path.stat().st_mode & 0o7777
        except FileNotFoundError:
            mode = new_mode
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    try:
        dfd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    except OSError:
        pass


class LatestWriter:
    """Writes files atomically from a thread of its own, so that a caller that must not wait for a
    disk (the vehicle's control loop: an ``fsync`` takes 10-30 ms on a loaded VM) only hands the
    text over. For each path only the newest text handed is written; an older one still waiting
    is dropped. ``write_errors`` counts failed writes; ``close`` writes what waits and stops.
    ``on_full(path, data)``: called when a write fails for want of space (``ENOSPC``,
    ``EDQUOT``); True if it wrote ``data`` some other way (in place, into blocks already held)."""

    def __init__(self, name: str = "file-writer", new_mode: int = 0o600, on_full=None) -> None:
        self.new_mode = new_mode
        self.on_full = on_full
        self.write_errors = 0
        self.failing: dict[Path, str] = {}  # the files whose last write failed, with why (strerror)
        self._pending: dict[Path, str | bytes] = {}
        self._cond = threading.Condition()
        self._closed = False
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self._thread.start()

    def hand(self, path: str | os.PathLike, data: str | bytes) -> None:
        with self._cond:
            if not self._closed:
                self._pending[Path(path)] = data  # the newest wins
                self._cond.notify()
                return
        self._write(Path(path), data)  # closed (at exit): nobody waits on this caller any more

    def _write(self, path: Path, data: str | bytes) -> None:
        try:
            write_atomic(path, data, self.new_mode)
        except OSError as exc:
            full = exc.errno in (errno.ENOSPC, errno.EDQUOT)
            if not (full and self.on_full is not None and self.on_full(path, data)):
                self.write_errors += 1
                self.failing[path] = exc.strerror or str(exc)
                return
        self.failing.pop(path, None)

    def _loop(self) -> None:
        while True:
            with self._cond:
                while not self._pending and not self._closed:
                    self._cond.wait()
                if not self._pending:
                    return
                path, data = self._pending.popitem()
            self._write(path, data)

    def close(self, timeout_s: float = 5.0) -> None:
        """Write what is waiting and stop the thread (at exit; later calls do nothing more)."""
        with self._cond:
            self._closed = True
            self._cond.notify()
        self._thread.join(timeout_s)


def save_figure(fig, path: str | os.PathLike, dpi: int = 100) -> None:
    """A matplotlib figure as a PNG at ``path``, written whole or not at all; a full disk or
    another write error is an ``OperationFailed`` naming the file (one line, exit 1), the
    files written before it kept."""
    import io

    from mavreact.errors import OperationFailed
    buf = io.BytesIO()
    fig.savefig(buf, dpi=dpi, format="png")
    try:
        write_atomic(path, buf.getvalue(), new_mode=0o644)
    except OSError as exc:
        raise OperationFailed(f"{path}: cannot write it ({exc.strerror}); the files written before it are kept") from None
