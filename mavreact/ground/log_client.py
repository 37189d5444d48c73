"""Ground side of the vehicle's log services: the log protocol (``LOG_REQUEST_LIST`` /
``LOG_ENTRY``, ``LOG_REQUEST_DATA`` / ``LOG_DATA``, ``LOG_REQUEST_END``) and MAVLink FTP
(``FILE_TRANSFER_PROTOCOL``: list, open, burst read, read, terminate), over a connection from
``mavreact.ground.connection``. Lost packets are asked for again; a file is written whole or not
at all (a temporary file renamed when complete)."""
from __future__ import annotations

import struct
import time
from pathlib import Path
from typing import NamedTuple

from mavreact.atomic_file import write_atomic
from mavreact.errors import OperationFailed
from mavreact.protocol import ftp

LOG_DATA_LEN = 90
QUIET_S = 0.4        # no data for this long: ask again for what is missing
TIMEOUT_S = 10.0     # no answer at all for this long: give up
HEARTBEAT_S = 1.0
FTP_LOG_ROOT = ftp.LOG_ROOT


class LogEntry(NamedTuple):
    id: int
    time_utc_s: int
    size: int


def _heartbeat(conn, state: dict) -> None:
    now = time.monotonic()
    if now >= state.get("next_hb", 0.0):
        from mavreact.ground.connection import send_gcs_heartbeat
        send_gcs_heartbeat(conn)
        state["next_hb"] = now + HEARTBEAT_S


def _from_vehicle(conn, msg) -> bool:
    return msg.get_srcSystem() == conn.target_system


# ------------------------------------------------------------------ the log protocol
def list_logs(conn, timeout_s: float = 5.0) -> list[LogEntry]:
    entries: dict[int, LogEntry] = {}
    total = None
    hb: dict = {}
    tries = 0
    while tries < 3:
        tries += 1
        missing = None if total is None else [i for i in range(total) if i not in entries]
        if missing == []:
            break
        lo, hi = (0, 0xFFFF) if not missing else (missing[0], missing[-1])
        conn.mav.log_request_list_send(conn.target_system, 1, lo, hi)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            _heartbeat(conn, hb)
            m = conn.recv_match(type="LOG_ENTRY", blocking=True, timeout=0.3)
            if m is None or not _from_vehicle(conn, m):
                continue
            tries = 0
            deadline = time.monotonic() + QUIET_S * 2
            total = m.num_logs
            if total == 0:
                return []
            entries[m.id] = LogEntry(m.id, m.time_utc, m.size)
            if len(entries) >= total:
                break
        if total is None:
            raise OperationFailed(f"no LOG_ENTRY from sysid {conn.target_system} within {timeout_s:g} s")
    return [entries[i] for i in sorted(entries)]


def download_log(conn, entry: LogEntry, out: Path, progress=None) -> int:
    """Fetch log ``entry`` over LOG_REQUEST_DATA into ``out``; returns its size in bytes. The
    whole log is asked for at once; then each range a lost packet left, the next as soon as
    the previous one has arrived."""
    size = entry.size
    data = bytearray(size)
    have = bytearray((size + LOG_DATA_LEN - 1) // LOG_DATA_LEN)  # one flag per 90-byte bin
    hb: dict = {}
    asked = [0, len(have) - 1]  # the bins of the request in flight

    def request_missing() -> bool:
        first = have.find(0)
        if first < 0:
            return False
        last = have.find(1, first)
        last = (len(have) if last < 0 else last) - 1
        ofs = first * LOG_DATA_LEN
        count = min(size, (last + 1) * LOG_DATA_LEN) - ofs
        asked[0], asked[1] = first, last
        conn.mav.log_request_data_send(conn.target_system, 1, entry.id, ofs, count)
        return True

    received = 0
    last_rx = time.monotonic()
    if size and request_missing():
        while received < len(have):
            _heartbeat(conn, hb)
            m = conn.recv_match(type="LOG_DATA", blocking=True, timeout=0.1)
            now = time.monotonic()
            if m is None or not _from_vehicle(conn, m) or m.id != entry.id:
                if now - last_rx > TIMEOUT_S:
                    raise OperationFailed(f"log {entry.id}: no LOG_DATA for {TIMEOUT_S:g} s "
                                          f"({received * LOG_DATA_LEN}/{size} bytes)")
                if now - last_rx > QUIET_S:
                    request_missing()
                    last_rx = now - QUIET_S / 2
                continue
            last_rx = now
            if m.count == 0 or m.ofs % LOG_DATA_LEN or m.ofs >= size:
                continue
            b = m.ofs // LOG_DATA_LEN
            if not have[b]:
                n = min(m.count, size - m.ofs)
                data[m.ofs:m.ofs + n] = bytes(m.data[:n])
                have[b] = 1
                received += 1
                if progress is not None:
                    progress(min(size, received * LOG_DATA_LEN), size)
            if b >= asked[1] and received < len(have):
                request_missing()  # the range asked for has come, with holes: the next one now
    conn.mav.log_request_end_send(conn.target_system, 1)
    write_atomic(out, bytes(data), new_mode=0o644)  # an ordinary file
    return size


# ------------------------------------------------------------------ MAVLink FTP
class FtpClient:
    def __init__(self, conn) -> None:
        self.conn = conn
        self.seq = 0
        self.hb: dict = {}

    def _request(self, opcode: int, session: int = 0, offset: int = 0, data: bytes = b"", size: int | None = None,
                 timeout_s: float = 1.0, tries: int = 5):
        """Send one request; the reply (seq, session, opcode, req_opcode, burst, offset, data)."""
        for _ in range(tries):
            self.seq = (self.seq + 1) & 0xFFFF
            payload = bytearray(ftp.pack(self.seq, session, opcode, 0, offset, data))
            if size is not None:
                payload[4] = size
            self.conn.mav.file_transfer_protocol_send(0, self.conn.target_system, 1, bytes(payload))
            deadline = time.monotonic() + timeout_s
            while time.monotonic() < deadline:
                _heartbeat(self.conn, self.hb)
                m = self.conn.recv_match(type="FILE_TRANSFER_PROTOCOL", blocking=True, timeout=0.2)
                if m is None or not _from_vehicle(self.conn, m):
                    continue
                reply = ftp.unpack(m.payload)
                if reply[0] == (self.seq + 1) & 0xFFFF and reply[3] == opcode:
                    return reply
        raise OperationFailed(f"MAVLink FTP: no answer to opcode {opcode} from sysid {self.conn.target_system}")

    @staticmethod
    def _error(reply) -> int | None:
        return reply[6][0] if reply[2] == ftp.NAK and reply[6] else (0 if reply[2] == ftp.NAK else None)

    def list_dir(self, path: str) -> list[tuple[str, str, int]]:
        """[(kind 'F'/'D', name, size)] of a directory."""
        out, offset = [], 0
        while True:
            reply = self._request(ftp.LIST, offset=offset, data=path.encode() + b"\0")
            err = self._error(reply)
            if err == ftp.ERR_EOF:
                return out
            if err is not None:
                raise OperationFailed(f"MAVLink FTP: cannot list {path} (error {err})")
            entries = [e for e in reply[6].split(b"\0") if e]
            if not entries:
                return out
            for e in entries:
                text = e.decode("utf-8", "replace")
                kind, rest = text[0], text[1:]
                if kind == "F":
                    name, _, size = rest.partition("\t")
                    out.append(("F", name, int(size or 0)))
                elif kind == "D":
                    out.append(("D", rest, 0))
                offset += 1

    def download(self, path: str, out: Path, progress=None) -> int:
        reply = self._request(ftp.OPEN_RO, data=path.encode() + b"\0")
        err = self._error(reply)
        if err == ftp.ERR_FILE_NOT_FOUND:
            raise OperationFailed(f"MAVLink FTP: {path}: file not found")
        if err is not None:
            raise OperationFailed(f"MAVLink FTP: cannot open {path} (error {err})")
        session = reply[1]
        size = struct.unpack("<I", reply[6][:4])[0]
        data = bytearray(size)
        have = bytearray((size + ftp.DATA_MAX - 1) // ftp.DATA_MAX)  # one flag per 239-byte chunk
        try:
            start = 0
            for _ in range(20):  # bursts from the first hole while many chunks are missing
                self._burst(session, start, size, data, have, progress)
                missing = have.find(0)
                if missing < 0 or have.count(0) <= 16:
                    break
                start = missing * ftp.DATA_MAX
            while (k := have.find(0)) >= 0:  # the few holes left: read them one by one
                reply = self._request(ftp.READ, session, k * ftp.DATA_MAX, size=ftp.DATA_MAX)
                if self._error(reply) is not None:
                    raise OperationFailed(f"MAVLink FTP: read of {path} at {k * ftp.DATA_MAX} failed "
                                          f"(error {self._error(reply)})")
                self._store(reply[5], reply[6], data, have)
        finally:
            try:
                self._request(ftp.TERMINATE, session, tries=2)
            except OperationFailed:
                pass
        write_atomic(out, bytes(data), new_mode=0o644)  # an ordinary file
        return size

    @staticmethod
    def _store(offset: int, chunk: bytes, data: bytearray, have: bytearray) -> None:
        if offset % ftp.DATA_MAX or offset >= len(data):
            return
        data[offset:offset + len(chunk)] = chunk
        have[offset // ftp.DATA_MAX] = 1

    def _burst(self, session: int, start: int, size: int, data: bytearray, have: bytearray, progress) -> None:
        """One burst read from ``start`` until the vehicle says it is complete (or goes quiet)."""
        self.seq = (self.seq + 1) & 0xFFFF
        self.conn.mav.file_transfer_protocol_send(0, self.conn.target_system, 1,
                                                  bytes(ftp.pack(self.seq, session, ftp.BURST, 0, start)))
        last_rx = time.monotonic()
        while True:
            _heartbeat(self.conn, self.hb)
            m = self.conn.recv_match(type="FILE_TRANSFER_PROTOCOL", blocking=True, timeout=0.1)
            if m is None or not _from_vehicle(self.conn, m):
                if time.monotonic() - last_rx > QUIET_S:
                    return
                continue
            last_rx = time.monotonic()
            seq, sess, opcode, req, burst, offset, chunk = ftp.unpack(m.payload)
            if sess != session or req != ftp.BURST:
                continue
            if opcode == ftp.ACK:
                self._store(offset, chunk, data, have)
                if progress is not None:
                    progress(min(size, (len(have) - have.count(0)) * ftp.DATA_MAX), size)
            if burst or opcode == ftp.NAK:
                return


def ftp_logs(client: FtpClient) -> list[tuple[str, int]]:
    """[(path, size)] of every .ulg under PX4's log directory, oldest first (the log ids' order)."""
    out = []
    for kind, name, size in client.list_dir(FTP_LOG_ROOT):
        if kind == "D":
            for k2, n2, s2 in client.list_dir(f"{FTP_LOG_ROOT}/{name}"):
                if k2 == "F" and n2.endswith(".ulg"):
                    out.append((f"{FTP_LOG_ROOT}/{name}/{n2}", s2))
        elif kind == "F" and name.endswith(".ulg"):
            out.append((f"{FTP_LOG_ROOT}/{name}", size))
    return sorted(out)
