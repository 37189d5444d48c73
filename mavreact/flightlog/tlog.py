"""MAVLink telemetry logs (``.tlog``) in the standard format.

Each record is an 8-byte big-endian unsigned timestamp in microseconds since the Unix
epoch followed by one raw MAVLink frame, exactly as MAVProxy and QGroundControl write it,
so pymavlink's ``mavutil.mavlink_connection(path)``, ``mavlogdump.py`` and MAVExplorer
read it back. A ground tool logs both directions: frames it receives and frames it sends.
"""
from __future__ import annotations

import struct
import time
from pathlib import Path
from typing import Any, BinaryIO

_STAMP = struct.Struct(">Q")
FLUSH_EVERY_S = 1.0


class TlogWriter:
    """Appends timestamped frames to a ``.tlog`` file; flushes about once a second and on
    close, so a killed process loses at most the last second. Use as a context manager."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file: BinaryIO | None = open(self.path, "wb")
        self._last_flush = time.monotonic()
        self.records = 0

    def write_frame(self, frame: bytes, unix_time_s: float | None = None) -> None:
        """One raw MAVLink frame received or sent at ``unix_time_s`` (default: now)."""
        if self._file is None or not frame:
            return
        t = time.time() if unix_time_s is None else unix_time_s
        self._file.write(_STAMP.pack(int(t * 1e6)) + bytes(frame))
        self.records += 1
        now = time.monotonic()
        if now - self._last_flush >= FLUSH_EVERY_S:
            self._file.flush()
            self._last_flush = now

    def write_message(self, msg: Any, unix_time_s: float | None = None) -> None:
        """A pymavlink message (parsed or just sent): its wire bytes as they were."""
        buf = msg.get_msgbuf()
        if buf:
            self.write_frame(bytes(buf), unix_time_s)

    def flush(self) -> None:
        if self._file is not None:
            self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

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
        magic = data[j]
        if magic == 0xFD:
            length = 12 + data[j + 1] + (13 if data[j + 2] & 0x01 else 0)
        elif magic == 0xFE:
            length = 8 + data[j + 1]
        else:
            raise ValueError(f"{path}: byte {j}: not a MAVLink frame (0x{magic:02x})")
        out.append((usec * 1e-6, data[j:j + length]))
        i = j + length
    return out
