"""MAVLink telemetry logs (``.tlog``) in the standard format.

Each record is an 8-byte big-endian unsigned timestamp in microseconds since the Unix
epoch followed by one raw MAVLink frame, exactly as MAVProxy and QGroundControl write it,
so pymavlink's ``mavutil.mavlink_connection(path)``, ``mavlogdump.py`` and MAVExplorer
read it back. A ground tool logs both directions: frames it receives and frames it sends.
"""
from __future__ import annotations

import os
import struct
import time
from pathlib import Path
from typing import Any, BinaryIO

_STAMP = struct.Struct(">Q")
FLUSH_EVERY_S = 1.0


class TlogWriter:
    """Appends timestamped frames to a ``.tlog`` file; flushes about once a second and on
    close, so a killed process loses at most the last second. Use as a context manager.

    A write that fails (a full disk, a file-size limit) never raises: the writer stops, keeps
    the records written before (a whole number of them: a record cut short is truncated off,
    so the file still reads), and holds the failure in ``error`` for its owner to act on."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file: BinaryIO | None = open(self.path, "wb")
        self._last_flush = time.monotonic()
        self.records = 0
        self.error: OSError | None = None
        self._good_bytes = 0  # bytes of whole records handed to the file
        self._flushed_bytes = 0  # of which the file had at its last flush
        self._ends: list[int] = []  # where each record handed over since that flush ends

    def write_frame(self, frame: bytes, unix_time_s: float | None = None) -> None:
        """One raw MAVLink frame received or sent at ``unix_time_s`` (default: now)."""
        if self._file is None or not frame:
            return
        t = time.time() if unix_time_s is None else unix_time_s
        record = _STAMP.pack(int(t * 1e6)) + bytes(frame)
        try:
            self._file.write(record)
        except OSError as exc:
            self._fail(exc)
            return
        self._good_bytes += len(record)
        self._ends.append(self._good_bytes)
        self.records += 1
        now = time.monotonic()
        if now - self._last_flush >= FLUSH_EVERY_S:
            self._last_flush = now
            self.flush()

    def write_message(self, msg: Any, unix_time_s: float | None = None) -> None:
        """A pymavlink message (parsed or just sent): its wire bytes as they were."""
        buf = msg.get_msgbuf()
        if buf:
            self.write_frame(bytes(buf), unix_time_s)

    def flush(self) -> None:
        if self._file is not None:
            try:
                self._file.flush()
            except OSError as exc:
                self._fail(exc)
                return
            self._flushed_bytes = self._good_bytes
            self._ends.clear()

    def close(self) -> None:
        if self._file is not None:
            try:
                self._file.close()
            except OSError as exc:
                self._fail(exc)
            self._file = None

    def _fail(self, exc: OSError) -> None:
        """Stop writing; cut the file back to its last whole record (it stays readable)."""
        if self.error is None:
            self.error = exc
        f, self._file = self._file, None
        if f is not None:
            try:
                f.close()
            except OSError:
                pass
        try:  # the buffer reached the file only in part: cut at the last record that is whole there
            size = self.path.stat().st_size
            cut = max(e for e in (self._flushed_bytes, *self._ends) if e <= size) if size >= self._flushed_bytes \
                else 0
            if size > cut:
                os.truncate(self.path, cut)
            self.records -= sum(1 for e in self._ends if e > cut)  # the records the file keeps
        except OSError:
            pass

    @property
    def closed(self) -> bool:
        return self._file is None

    def __enter__(self) -> TlogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def log_outgoing(connection: Any, writer: TlogWriter) -> None:
    """Make every message sent through a pymavlink ``mavutil`` connection go into ``writer``
    too (frames received are logged by whoever reads them, with ``write_message``)."""
    connection.mav.set_send_callback(lambda msg: writer.write_message(msg))


def read_tlog(path: str | Path) -> list[tuple[float, bytes]]:
    """(unix time s, raw frame) of every record, by walking the MAVLink frame lengths; for
    tests and tools that want the bytes rather than parsed messages."""
    data = Path(path).read_bytes()
    out = []
    i = 0
    while i + 8 < len(data):
        (usec,) = _STAMP.unpack_from(data, i)
        j = i + 8
        if j + 3 > len(data):
            break
        magic = data[j]
        if magic == 0xFD:
            length = 12 + data[j + 1] + (13 if data[j + 2] & 0x01 else 0)
        elif magic == 0xFE:
            length = 8 + data[j + 1]
        else:
            raise ValueError(f"{path}: byte {j}: not a MAVLink frame (0x{magic:02x})")
        if j + length > len(data):
            break
        out.append((usec * 1e-6, data[j:j + length]))
        i = j + length
    return out
