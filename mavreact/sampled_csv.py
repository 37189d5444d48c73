"""A CSV log on sim time, as the controller keeps its own logs (``--law-csv``, ``--estimator-csv``).

A header, then at most one row per ``1 / rate_hz`` of sim time: a row is *due* when its time
reaches the next sample time, which then moves to the next multiple of the period. Written to
``FILE.part`` and moved to ``FILE`` on ``close()`` (idempotent), so a reader never sees a log
that is still being written.
"""
from __future__ import annotations

from pathlib import Path


class SampledCsv:
    def __init__(self, path: str | Path, header: str, rate_hz: float) -> None:
        self.path = Path(path)
        self.part = self.path.with_name(self.path.name + ".part")
        self.period_us = round(1e6 / rate_hz)
        self.next_us = 0
        self.rows = 0
        self._file = open(self.part, "w", encoding="ascii", newline="\n")
        self._file.write(header + "\n")

    def due(self, time_usec: int) -> bool:
        """Would a row at ``time_usec`` be written?"""
        return time_usec >= self.next_us and not self._file.closed

    def write_row(self, time_usec: int, line: str) -> None:
        """Write one row (``line``, without its newline) taken at ``time_usec``; the caller
        checked :meth:`due`."""
        self._file.write(line + "\n")
        self.rows += 1
        self.next_us = (time_usec // self.period_us + 1) * self.period_us

    def close(self) -> None:
        """Flush, close and move ``FILE.part`` to ``FILE`` (idempotent)."""
        if self._file.closed:
            return
        self._file.close()
        self.part.replace(self.path)
