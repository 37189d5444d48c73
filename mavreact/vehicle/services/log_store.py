"""The vehicle's log directory as the log protocols see it: every ``*.ulg`` under it, oldest
first; a log's id is its index in that order (0-based, as PX4's log handler numbers them and
MAVSDK expects), its time the UTC time in its name (``YYYY-MM-DD/HH_MM_SS.ulg``) or else its
modification time."""
from __future__ import annotations

import calendar
import datetime as _dt
import os
from pathlib import Path
from typing import NamedTuple


class LogFile(NamedTuple):
    id: int
    path: Path
    size: int
    time_utc_s: int


def _time_of(path: Path) -> int:
    try:
        when = _dt.datetime.strptime(f"{path.parent.name} {path.stem[:8]}", "%Y-%m-%d %H_%M_%S")
        return calendar.timegm(when.timetuple())
    except ValueError:
        try:
            return int(path.stat().st_mtime)
        except OSError:
            return 0


def list_logs(log_dir: Path | None) -> list[LogFile]:
    if log_dir is None or not Path(log_dir).is_dir():
        return []
    paths = sorted(p for p in Path(log_dir).rglob("*.ulg") if p.is_file())
    out = []
    for p in paths:
        try:
            size = p.stat().st_size
        except OSError:
            continue
        out.append(LogFile(len(out), p, size, _time_of(p)))
    return out


def erase_logs(log_dir: Path | None, keep: Path | None = None) -> int:
    """Delete every log except ``keep`` (the one being written); empty day directories go too.
    Returns how many files were deleted."""
    n = 0
    for log in list_logs(log_dir):
        if keep is not None and log.path == keep:
            continue
        try:
            log.path.unlink()
            n += 1
        except OSError:
            continue
        try:
            if log.path.parent != Path(log_dir) and not any(log.path.parent.iterdir()):
                os.rmdir(log.path.parent)
        except OSError:
            pass
    return n
