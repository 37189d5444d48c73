"""Ground-truth CSV at a fixed sim-time rate (plus the row of a crash's impact), with the header of ``mavreact reproduce``.

Written to ``FILE.part`` while running and renamed to ``FILE`` on ``close()``, so a reader
never sees a half-written file under the final name. Floats are written with ``repr``
(shortest round trip): two identical runs give byte-identical files.

A full or failing disk (``ENOSPC``, ``EIO``) stops the log, never the simulation: rows are
written in blocks, a failed block is tried once more row by row and the file is cut back to the
last whole row; ``error`` says why (``strerror``), the simulator says it once on stderr, keeps
what was written (renamed to ``FILE`` as usual) and exits 1 at the end (as
``mavreact/log_file.py`` on the controller's side: sitl imports nothing from mavreact).
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

TRUTH_HEADER = ("t,px,py,pz,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz,"
                "thrust,tau_x,tau_y,tau_z,pdx,pdy,pdz,wind_n,wind_e,wind_d,crash")
STILL_AIR = (0.0, 0.0, 0.0)
TRUTH_RATE_HZ = 100.0
BLOCK_BYTES = 1 << 16


def part_path(path: Path) -> Path:
    return path.with_name(path.name + ".part")


class TruthLog:
    """Rows ``t, 13 rigid-body states, rotor wrench (thrust, tau_x, tau_y, tau_z), pd* empty,
    the air velocity at the vehicle (NED, m/s: steady wind, gusts and turbulence, ``sitl.air``),
    crash (0 or 1)``."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.part = part_path(self.path)
        if self.path.exists() and not self.path.is_file():
            raise OSError(0, "not a regular file", str(self.path))
        self._fd: int | None = os.open(self.part, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._rows: list[bytes] = [(TRUTH_HEADER + "\n").encode("ascii")]
        self._pending = 0
        self.kept = 0  # bytes in the file, whole rows
        self.rows = 0
        self.error: str | None = None
        self._closed = False

    def write(self, t_s: float, x, wrench, wind_ned_m_s=STILL_AIR, crashed: bool = False) -> None:
        """One row: sim time (s), state ``x`` (first 13 components used), wrench (N, N m), wind,
        crash (1 from the ground impact of a crash on, ``sitl.motor_faults``)."""
        if self._fd is None:
            return
        row = (",".join(map(repr, (t_s, *x[:13], *wrench))) + ",,,," + ",".join(map(repr, wind_ned_m_s))
               + (",1\n" if crashed else ",0\n")).encode("ascii")
        self._rows.append(row)
        self._pending += len(row)
        self.rows += 1
        if self._pending >= BLOCK_BYTES:
            self._flush()

    def _flush(self) -> None:
        if self._fd is None or not self._rows:
            return
        rows, self._rows, self._pending = self._rows, [], 0
        data = b"".join(rows)
        try:
            _write_all(self._fd, data)
            self.kept += len(data)
            return
        except OSError as exc:
            error = exc
        try:
            os.ftruncate(self._fd, self.kept)
            os.lseek(self._fd, self.kept, os.SEEK_SET)
            for row in rows:
                _write_all(self._fd, row)
                self.kept += len(row)
        except OSError:
            self.error = error.strerror or str(error)
            try:
                os.ftruncate(self._fd, self.kept)
            except OSError:
                pass
            os.close(self._fd)
            self._fd = None
            print(f"sitl: --truth-csv {self.path}: {self.error}; stopped writing it ({self.kept} bytes of "
                  "whole rows kept)", file=sys.stderr, flush=True)

    def close(self) -> None:
        """Flush, close and move ``FILE.part`` to ``FILE`` (idempotent; never raises: ``error``)."""
        if self._closed:
            return
        self._closed = True
        self._flush()
        if self._fd is not None:
            try:
                os.close(self._fd)
            except OSError as exc:
                self.error = self.error or exc.strerror
            self._fd = None
        try:
            self.part.replace(self.path)
        except OSError as exc:
            self.error = self.error or exc.strerror


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def truth_status(logs) -> int:
    """The exit status of the simulator for its truth logs: 1 (with one line each on stderr) if
    one could not be written whole, else 0."""
    failed = [log for log in logs if log is not None and log.error is not None]
    for log in failed:
        print(f"sitl: error: --truth-csv {log.path}: {log.error} (the whole rows before it kept)",
              file=sys.stderr, flush=True)
    return 1 if failed else 0
