"""A CSV log on sim time, as the controller keeps its own logs (``--law-csv``, ``--estimator-csv``).

A header, then at most one row per ``1 / rate_hz`` of sim time: a row is *due* when its time
reaches the next sample time, which then moves to the next multiple of the period. Written to
``FILE.part`` and moved to ``FILE`` on ``close()`` (idempotent), so a reader never sees a log
that is still being written. Through a ``LogFile``: a full or failing disk stops the log (the
rows written before kept whole, ``error`` says why, ``on_error`` hears it once), never the flight.
"""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from mavreact.log_file import LogFile


class CsvFile:
    """A CSV log written to ``FILE.part`` through a ``LogFile`` and moved to ``FILE`` on ``close()``
    (idempotent): the header, then rows; a full or failing disk stops it (``error``, ``on_error``),
    never the flight. ``flush_every_record``: each row reaches the disk as it is written."""

    def __init__(self, path: str | Path, header: str, on_error: Callable[[str], None] | None = None,
                 flush_every_record: bool = False) -> None:
        self.path = Path(path)
        self.part = self.path.with_name(self.path.name + ".part")
        self.rows = 0
        self._file = LogFile(self.part, on_error, flush_every_record=flush_every_record)
        self._file.write(header + "\n")

    @property
    def error(self) -> str | None:
        """Why the log stopped (``strerror``), or None."""
        return self._file.error

    @property
    def on_error(self):
        return self._file.on_error

    @on_error.setter
    def on_error(self, fn: Callable[[str], None] | None) -> None:
        self._file.on_error = fn

    def close(self) -> None:
        """Flush, close and move ``FILE.part`` to ``FILE`` (idempotent); after a write error the
        rows written before it are kept, whole, under ``FILE``."""
        if self._file.closed and not self.part.exists():
            return
        self._file.close()
        try:
            self.part.replace(self.path)
        except OSError as exc:
            if self._file.error is None:
                self._file.error = exc.strerror or str(exc)


class SampledCsv(CsvFile):
    def __init__(self, path: str | Path, header: str, rate_hz: float,
                 on_error: Callable[[str], None] | None = None) -> None:
        super().__init__(path, header, on_error)
        self.period_us = round(1e6 / rate_hz)
        self.next_us = 0

    def due(self, time_usec: int) -> bool:
        """Would a row at ``time_usec`` be written?"""
        return time_usec >= self.next_us and not self._file.closed

    def write_row(self, time_usec: int, line: str) -> None:
        """Write one row (``line``, without its newline) taken at ``time_usec``; the caller
        checked :meth:`due`."""
        self._file.write(line + "\n")
        self.rows += 1
        self.next_us = (time_usec // self.period_us + 1) * self.period_us
