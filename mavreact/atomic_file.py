"""Writing a file whole or not at all: the one atomic write of mavreact (the vehicle's stored
state and parameters, mission files, downloaded logs, reports and results).

:func:`write_atomic` writes into a temporary file beside the target, flushes and fsyncs it,
gives it the target's permissions (an existing file keeps its own; a new one gets
``new_mode``), renames it over the target and fsyncs the directory, so a reader, a crash or a
full disk never leaves a half-written file: the target is either as it was or complete.
"""
from __future__ import annotations

import os
import tempfile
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
