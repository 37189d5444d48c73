"""The payload's own logs on the vehicle, on sim time: ``captures.csv`` (one row per picture,
the photo log a user geotags with) and ``payload_events.csv`` (one row per actuator, camera or
gimbal event, with its time and place).

Written to ``FILE.part`` while running (flushed at every row: a picture is rare and must not
be lost to a crash) and renamed to ``FILE`` on ``close()``, as the law's and the simulator's
CSV files; floats with ``repr``.
"""
from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

from mavreact.sampled_csv import CsvFile

CAPTURES_HEADER = ("t,index,lat,lon,alt,rel_alt,qw,qx,qy,qz,roll_deg,pitch_deg,yaw_deg,north,east,down,"
                   "gimbal_pitch_deg,gimbal_yaw_deg,file")
EVENTS_HEADER = "t,kind,detail,lat,lon,alt,north,east,down"


class Capture(NamedTuple):
    """One picture: sim time (s), index (from 0), geotag (WGS-84 degrees, AMSL m, m above
    home), attitude (body->NED quaternion and its Euler angles, deg), local NED position (m)
    and the gimbal's angles (deg) at that instant."""

    t_s: float
    index: int
    lat_deg: float
    lon_deg: float
    alt_m: float
    rel_alt_m: float
    q: tuple
    rpy_deg: tuple
    pos_ned_m: tuple
    gimbal_deg: tuple
    file_name: str


class PayloadEvent(NamedTuple):
    t_s: float
    kind: str
    detail: str
    lat_deg: float
    lon_deg: float
    alt_m: float
    pos_ned_m: tuple


class CsvLog(CsvFile):
    """A payload log flushed at every row (``CsvFile``): rows of fields, quoted as CSV needs."""

    def __init__(self, path: str | Path, header: str, on_error=None) -> None:
        super().__init__(path, header, on_error, flush_every_record=True)

    def write(self, fields) -> None:
        if self._file.closed:
            return
        self._file.write(",".join(_cell(f) for f in fields) + "\n")
        self.rows += 1


def _cell(v) -> str:
    if isinstance(v, float):
        return repr(v)
    text = str(v)
    return '"' + text.replace('"', '""') + '"' if any(c in text for c in ',"\n') else text


def capture_row(c: Capture) -> tuple:
    return (c.t_s, c.index, c.lat_deg, c.lon_deg, c.alt_m, c.rel_alt_m, *c.q, *c.rpy_deg, *c.pos_ned_m,
            *c.gimbal_deg, c.file_name)


def event_row(e: PayloadEvent) -> tuple:
    return (e.t_s, e.kind, e.detail, e.lat_deg, e.lon_deg, e.alt_m, *e.pos_ned_m)
