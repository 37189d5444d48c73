"""A log file that a full or failing disk cannot crash: the one appending writer of the
vehicle's logs (the ULog flight log, ``--law-csv``, ``--estimator-csv``, the payload's CSV logs).

As PX4's logger (``src/modules/logger/log_writer_file.cpp``): records are buffered and written
in whole chunks; a failed ``write`` (``ENOSPC``, ``EIO``) is tried once more (here record by
record), and if it fails again the file stops: what was written before stays, cut back to the
last whole record (a reader never meets half of one), and every later ``write`` does nothing. ``error`` says why
(``strerror``), ``on_error(text)`` is called once with one line naming the file, and the
writer's owner flies on.

Records handed to ``write`` must be whole (a CSV row, a ULog message): the file is only ever cut
between two of them.
"""
from __future__ import annotations

import errno
import os
import time
from collections.abc import Callable
from pathlib import Path

CHUNK_BYTES = 1 << 16  # written when this much is waiting (PX4's logger writes in 4 kB+ blocks)
RETRY_S = 0.01  # PX4's logger waits 10 ms before its one retry


class LogFile:
    """Appends whole records to ``path`` (created or truncated); see the module doc."""

    def __init__(self, path: str | os.PathLike, on_error: Callable[[str], None] | None = None,
                 chunk_bytes: int = CHUNK_BYTES, flush_every_record: bool = False) -> None:
        self.path = Path(path)
        self.on_error = on_error
        self.chunk_bytes = chunk_bytes
        self.flush_every_record = flush_every_record
        self.error: str | None = None  # strerror of the failure that stopped the file
        self.bytes_written = 0  # kept in the file (whole records)
        self._pending: list[bytes] = []
        self._pending_bytes = 0
        self._fd: int | None = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)

    @property
    def failed(self) -> bool:
        return self.error is not None

    @property
    def closed(self) -> bool:
        return self._fd is None

    def write(self, data: bytes | str) -> None:
        """Hand one or more whole records (text is ASCII / UTF-8)."""
        if self._fd is None:
            return
        if isinstance(data, str):
            data = data.encode("utf-8")
        self._pending.append(data)
        self._pending_bytes += len(data)
        if self.flush_every_record or self._pending_bytes >= self.chunk_bytes:
            self.flush()

    def flush(self) -> None:
        """Write what waits (a failure stops the file, never raises)."""
        if self._fd is None or not self._pending:
            return
        records, self._pending = self._pending, []
        self._pending_bytes = 0
        data = b"".join(records)
        try:
            self._write_all(data)
            self.bytes_written += len(data)
            return
        except OSError as exc:
            error = exc
        time.sleep(RETRY_S)  # PX4: "write failed ..., retrying" once; here record by record, to keep all that fits
        try:
            os.ftruncate(self._fd, self.bytes_written)
            os.lseek(self._fd, self.bytes_written, os.SEEK_SET)
            for record in records:
                self._write_all(record)
                self.bytes_written += len(record)
        except OSError:
            self._stop(error)

    def _write_all(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            if n <= 0:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            view = view[n:]

    def _stop(self, exc: OSError) -> None:
        self.error = exc.strerror or str(exc)
        try:
            os.ftruncate(self._fd, self.bytes_written)  # back to the last whole chunk
        except OSError:
            pass
        self._close_fd()
        if self.on_error is not None:
            self.on_error(f"{self.error}: stopped writing {self.path} ({self.bytes_written} bytes kept)")

    def _close_fd(self) -> None:
        fd, self._fd = self._fd, None
        if fd is not None:
            try:
                os.close(fd)
            except OSError as exc:
                if self.error is None:
                    self.error = exc.strerror or str(exc)

    def close(self) -> None:
        """Write what waits and close (idempotent; a failure is kept in ``error``, never raised)."""
        self.flush()
        had_error = self.error
        self._close_fd()
        if self.error is not None and had_error is None and self.on_error is not None:
            self.on_error(f"{self.error}: closing {self.path}")
