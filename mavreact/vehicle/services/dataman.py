"""Persistent vehicle storage (``controller --storage DIR``), as PX4's dataman and parameter file.

The directory holds, each file written atomically (a temporary file, ``fsync``, ``rename``,
``fsync`` of the directory) whenever what it holds changes, and read back at start:

- ``params.params``: the parameters (QGroundControl's format; ``ParamTable(path=...)`` writes it on
  every change), unless ``--params FILE`` names another file;
- ``missions.json``: the items of every mission type the vehicle keeps (mission, fence, rally:
  whatever ``MissionStores.items_by_type`` holds), with their MAVLink fields;
- ``state.json``: home (local NED, m), the current mission item, the flight mode, armed and in
  the air, the sim time, and the MAVLink 2 signing state: the highest timestamp accepted, each
  stream's last timestamp, and the wall time they were written at; the telemetry peers each
  ground link had admitted, with the wall time each was last heard (``Persistence``);
- ``estimate.json``: the EKF's estimate while armed (state, covariance, the sim and wall time it
  was taken at: ``mavreact.estimation.stored``), which a filter restarted in the air starts from
  when it is fresh.

A file that cannot be read (corrupt, from another version) is reported and ignored: the vehicle
starts with what it has, never with half a file. ``StoredState`` is the pure record.

The writes happen in a writer thread (``save_*`` only hand over the newest text of each file), as
PX4's dataman runs in its own task: an ``fsync`` takes 10-30 ms on this VM, and done in the
control loop at 50 Hz it slowed the simulation to 0.3x real time.
"""
from __future__ import annotations

import dataclasses
import json
import os
import time
from pathlib import Path

from mavreact import atomic_file, input_file
from mavreact.errors import UserError
from mavreact.mission.items import MissionItem

VERSION = 1
PARAMS_FILE = "params.params"
MISSIONS_FILE = "missions.json"
STATE_FILE = "state.json"
STATE_BYTES = 16 * 1024  # state.json is padded to this size (JSON allows trailing spaces): see VehicleStorage
ESTIMATE_FILE = "estimate.json"
ESTIMATE_BYTES = 8 * 1024  # estimate.json likewise (about 3 kB of text, 136 of it covariance terms)
FIXED_SIZE = {STATE_FILE: STATE_BYTES, ESTIMATE_FILE: ESTIMATE_BYTES}  # rewritten in place on a full disk
MAX_STREAMS = 64  # signing streams kept (the most recent)
_ITEM_FIELDS = [f.name for f in dataclasses.fields(MissionItem)]


@dataclasses.dataclass(frozen=True)
class StoredState:
    """What ``state.json`` holds (see the module doc)."""
    home_ned_m: tuple | None = None
    current_seq: int = 0
    mode: str = "HOLD"  # FlightMode name
    armed: bool = False
    in_air: bool = False
    t_s: float = 0.0  # sim time of the last state
    signing_latest: int = 0  # 10 µs ticks since 2015
    signing_streams: tuple = ()  # ((link_id, sysid, compid, last_ts), ...)
    wall_s: float = 0.0  # time.time() when written
    peers: tuple = ()  # ((link name, host, port, time.time() last heard), ...): the admitted telemetry peers

    def to_json(self) -> dict:
        d = dataclasses.asdict(self)
        d["version"] = VERSION
        return d

    @classmethod
    def from_json(cls, d: dict) -> StoredState:
        if d.get("version") != VERSION:
            raise ValueError(f"version {d.get('version')!r}, expected {VERSION}")
        home = d.get("home_ned_m")
        return cls(tuple(float(x) for x in home) if home is not None else None, int(d["current_seq"]),
                   str(d["mode"]), bool(d["armed"]), bool(d["in_air"]), float(d["t_s"]), int(d["signing_latest"]),
                   tuple(tuple(int(x) for x in s) for s in d["signing_streams"]), float(d["wall_s"]),
                   tuple((str(n), str(h), int(p), float(t)) for n, h, p, t in d.get("peers", ())))


def write_atomic(path: Path, text: str) -> None:
    """``text`` into ``path`` atomically and durably (``mavreact.atomic_file``), private to
    this user (0600) when new. Raises ``OSError`` (full disk, read-only) with ``path`` left as it was."""
    atomic_file.write_atomic(path, text, new_mode=0o600)


def items_to_json(by_type: dict) -> dict:
    return {"version": VERSION,
            "types": {str(t): [[getattr(it, name) for name in _ITEM_FIELDS] for it in items]
                      for t, items in by_type.items()}}


def items_from_json(d: dict) -> dict[int, list[MissionItem]]:
    if d.get("version") != VERSION:
        raise ValueError(f"version {d.get('version')!r}, expected {VERSION}")
    return {int(t): [MissionItem(*row) for row in rows] for t, rows in d["types"].items()}


class VehicleStorage:
    """The storage directory of one vehicle; ``problems`` lists files that could not be read."""

    def __init__(self, directory: str | os.PathLike) -> None:
        self.dir = Path(directory)
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UserError(f"--storage {directory}: cannot create the directory ({exc.strerror})") from None
        if not os.access(self.dir, os.W_OK):
            raise UserError(f"--storage {directory}: the directory is not writable")
        self.problems: list[str] = []
        # PX4's dataman allocates its file once, so a full disk cannot stop it saving. Here
        # state.json always has STATE_BYTES (the text padded with spaces): when the atomic write
        # finds the disk full, the new state is written in place over the old one, into the
        # blocks it already holds, so state.json keeps following the flight (the item reached,
        # the mode) on a disk the logs or another program filled. estimate.json likewise (FIXED_SIZE).
        self.writer = atomic_file.LatestWriter("storage-writer", on_full=self._write_in_place)
        for stale in self.dir.glob(".*.tmp"):  # a write cut short by a kill: the real file is intact
            try:
                stale.unlink()
            except OSError:
                pass

    def _write_in_place(self, path: Path, data: str | bytes) -> bool:
        """The disk is full: a fixed-size file's (``FIXED_SIZE``) new text over its old one, in the
        same blocks (True if written; other files, or a text longer than the file, wait for space)."""
        raw = data.encode("utf-8") if isinstance(data, str) else data
        if path.name not in FIXED_SIZE:
            return False
        try:
            fd = os.open(path, os.O_WRONLY)
        except OSError:
            return False
        try:
            if os.fstat(fd).st_size != len(raw):
                return False
            os.pwrite(fd, raw, 0)
            os.fsync(fd)
            return True
        except OSError:
            return False
        finally:
            os.close(fd)

    @property
    def params_path(self) -> Path:
        return self.dir / PARAMS_FILE

    def _read(self, name: str):
        path = self.dir / name
        if not path.exists():
            return None
        try:
            return json.loads(input_file.read_bytes(path, "storage"))
        except (UserError, ValueError) as exc:
            self.problems.append(f"{path}: unreadable ({exc}); ignored")
            return None

    def load_state(self) -> StoredState | None:
        d = self._read(STATE_FILE)
        if d is None:
            return None
        try:
            return StoredState.from_json(d)
        except (KeyError, TypeError, ValueError) as exc:
            self.problems.append(f"{self.dir / STATE_FILE}: {exc}; ignored")
            return None

    def load_estimate(self):
        """The stored EKF estimate (``estimation.stored.StoredEstimate``), None if absent or unreadable."""
        from mavreact.estimation.stored import StoredEstimate
        d = self._read(ESTIMATE_FILE)
        if d is None:
            return None
        try:
            return StoredEstimate.from_json(d)
        except (KeyError, TypeError, ValueError) as exc:
            self.problems.append(f"{self.dir / ESTIMATE_FILE}: {exc}; ignored")
            return None

    def load_missions(self) -> dict[int, list[MissionItem]]:
        d = self._read(MISSIONS_FILE)
        if d is None:
            return {}
        try:
            return items_from_json(d)
        except (KeyError, TypeError, ValueError) as exc:
            self.problems.append(f"{self.dir / MISSIONS_FILE}: {exc}; ignored")
            return {}

    def save_state(self, state: StoredState) -> bool:
        """Hand ``state`` to the writer; False if the last write of any file failed."""
        text = json.dumps(state.to_json())
        self._hand_over(STATE_FILE, text.ljust(STATE_BYTES - 1) + "\n")  # a fixed size, to be rewritten in place
        return self.dir / STATE_FILE not in self.writer.failing

    def save_estimate(self, estimate) -> bool:
        """Hand the EKF's estimate (``StoredEstimate``) to the writer, fixed-size as state.json;
        False if the last write of any file failed."""
        text = json.dumps(estimate.to_json())
        if len(text) >= ESTIMATE_BYTES:
            return True  # cannot happen (16 states); never a file of another size
        self._hand_over(ESTIMATE_FILE, text.ljust(ESTIMATE_BYTES - 1) + "\n")
        return self.dir / ESTIMATE_FILE not in self.writer.failing

    def save_missions(self, by_type: dict) -> bool:
        self._hand_over(MISSIONS_FILE, json.dumps(items_to_json(by_type)))
        return self.dir / MISSIONS_FILE not in self.writer.failing

    @property
    def write_errors(self) -> int:
        return self.writer.write_errors

    def _hand_over(self, name: str, text: str) -> None:
        self.writer.hand(self.dir / name, text)  # the newest wins: an older text still waiting is never written

    def flush(self, timeout_s: float = 5.0) -> None:
        """Write what is waiting and stop the writer (at exit)."""
        self.writer.close(timeout_s)


def restored_signing_latest(stored: StoredState, now_wall_s: float | None = None) -> int:
    """The signing clock after a restart: at least the last stored timestamp plus the wall time
    since it was stored (MAVLink 2 signing: a timestamp never goes back across a reboot)."""
    from mavreact.protocol.signing import TICKS_PER_S
    now = time.time() if now_wall_s is None else now_wall_s
    return stored.signing_latest + max(0, int((now - stored.wall_s) * TICKS_PER_S))
