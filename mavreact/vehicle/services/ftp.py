"""MAVLink FTP (``FILE_TRANSFER_PROTOCOL``) at the vehicle, read-only, as PX4's ``mavlink_ftp``
answers QGroundControl and MAVSDK.

The file system seen over FTP: ``/fs/microsd/log`` is the vehicle's log directory (PX4's path);
``/``, ``/fs`` and ``/fs/microsd`` are directories leading to it. ``mftp://[;comp=1]`` prefixes
(component metadata URIs) are understood; any file that is not there (parameter or component
metadata QGC and MAVSDK look for, other components' files) is ``NAK FileNotFound``.

Opcodes: ListDirectory, OpenFileRO, ReadFile, BurstReadFile (paced from the timers), CalcFileCRC32,
TerminateSession, ResetSessions, RemoveFile (logs only, never the one being written); writes are
``NAK FileProtected``; anything else ``NAK UnknownCommand``. A request repeated with the same
sequence number (the client's retry after a lost reply) gets the same reply again. Every reply
carries the request's session number, except a successful open's (the new session), as PX4's.
"""
from __future__ import annotations

import posixpath
import re
import struct
import zlib
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

from mavreact.protocol.ftp import (
    ACK,
    BURST,
    CRC32,
    CREATE,
    DATA_MAX,
    ERR_EOF,
    ERR_FAIL,
    ERR_FILE_NOT_FOUND,
    ERR_FILE_PROTECTED,
    ERR_INVALID_SESSION,
    ERR_NO_SESSIONS,
    ERR_UNKNOWN_COMMAND,
    LIST,
    LOG_ROOT,
    MKDIR,
    NAK,
    OPEN_RO,
    OPEN_WO,
    READ,
    REMOVE,
    RENAME,
    RESET,
    RMDIR,
    TERMINATE,
    TRUNCATE,
    WRITE,
    pack,
    unpack,
)

VIRTUAL_DIRS = {"/": ["fs"], "/fs": ["microsd"], "/fs/microsd": ["log"]}
MAX_SESSIONS = 4
RATE_PKT_S = 4000.0  # burst-read packets per wall second (~950 kB/s)
MAX_BURST = 60
_MFTP = re.compile(r"^mftp://(\[;comp=(\d+)\])?")


class FtpService:
    def __init__(self, ctx, log_dir, logger=None, clock=None) -> None:
        import time
        self.ctx = ctx
        self.log_dir = Path(log_dir) if log_dir is not None else None
        self.logger = logger
        self.clock = clock or time.monotonic
        self.sessions: dict[int, object] = {}
        self._last_reply: dict[tuple, tuple] = {}  # (sysid, compid) -> (request seq, payload)
        self._burst = None  # [link, target, session, seq, offset, the request (its sender gets the burst)]
        self._credit = 0.0
        self._last = None
        self.messages = {"FILE_TRANSFER_PROTOCOL": self.handle}  # declared to the registry

    # ------------------------------------------------------------------ paths
    def _local(self, path: str) -> tuple[str, Path | None]:
        """(virtual path, local file or None) of a requested path."""
        m = _MFTP.match(path)
        if m:
            if m.group(2) is not None and int(m.group(2)) != 1:
                return "", None
            path = path[m.end():]
        path = posixpath.normpath("/" + path.lstrip("/")) if path else "/"
        if path == LOG_ROOT or path.startswith(LOG_ROOT + "/"):
            if self.log_dir is None:
                return path, None
            rel = path[len(LOG_ROOT):].lstrip("/")
            return path, (self.log_dir / rel) if rel else self.log_dir
        return path, None

    # ------------------------------------------------------------------ protocol
    def handle(self, ctx, inbound) -> None:
        msg, link = inbound.msg, inbound.link
        if msg.target_system not in (0, self.ctx.sysid) or msg.target_component not in (0, 1):
            return
        who = (msg.get_srcSystem(), msg.get_srcComponent())
        seq, session, opcode, _, _, offset, data = unpack(msg.payload)
        last = self._last_reply.get(who)
        if last is not None and last[0] == seq and opcode != BURST:
            self._send(link, who, last[1])
            return
        reply = self._answer(link, who, seq, session, opcode, offset, data)
        if reply is not None:
            if reply[3] == NAK or reply[5] != OPEN_RO:
                reply[2] = session  # as PX4: the reply keeps the request's session (MAVProxy checks it)
            self._last_reply[who] = (seq, reply)
            self._send(link, who, reply)

    def _send(self, link, who, payload, to=None) -> None:
        self.ctx.send(mavlink.MAVLink_file_transfer_protocol_message(0, who[0], who[1], payload), link, to=to)

    def _nak(self, seq, session, req, err, offset=0):
        return pack(seq + 1, session, NAK, req, offset, bytes([err]))

    def _answer(self, link, who, seq, session, opcode, offset, data):
        if opcode == LIST:
            return self._list(seq, offset, data)
        if opcode == OPEN_RO:
            return self._open(seq, data)
        if opcode == READ:
            return self._read(seq, session, offset, len(data) or DATA_MAX, opcode)
        if opcode == BURST:
            if session not in self.sessions:
                return self._nak(seq, session, opcode, ERR_INVALID_SESSION)
            self._burst = [link, who, session, seq, offset, self.ctx.requester()]
            self._credit = float(MAX_BURST)
            self._last = self.clock()
            self._send_burst()
            return None
        if opcode == TERMINATE:
            entry = self.sessions.pop(session, None)
            if entry is None:
                return self._nak(seq, session, opcode, ERR_INVALID_SESSION)
            entry[0].close()
            if self._burst is not None and self._burst[2] == session:
                self._burst = None
            return pack(seq + 1, session, ACK, opcode, 0)
        if opcode == RESET:
            self.close()
            self._burst = None
            return pack(seq + 1, 0, ACK, opcode, 0)
        if opcode == CRC32:
            return self._crc(seq, data)
        if opcode == REMOVE:
            return self._remove(seq, data)
        if opcode in (CREATE, WRITE, MKDIR, RMDIR, OPEN_WO, TRUNCATE, RENAME):
            return self._nak(seq, session, opcode, ERR_FILE_PROTECTED)
        return self._nak(seq, session, opcode, ERR_UNKNOWN_COMMAND)

    def _path_arg(self, data: bytes) -> str:
        return data.split(b"\0", 1)[0].decode("utf-8", "replace")

    def _list(self, seq, offset, data):
        vpath, local = self._local(self._path_arg(data))
        if vpath in VIRTUAL_DIRS:
            entries = [f"D{name}" for name in VIRTUAL_DIRS[vpath]]
        elif local is not None and local.is_dir():
            entries = []
            for p in sorted(local.iterdir()):
                if p.is_dir():
                    entries.append(f"D{p.name}")
                elif p.is_file():
                    entries.append(f"F{p.name}\t{p.stat().st_size}")
        else:
            return self._nak(seq, 0, LIST, ERR_FILE_NOT_FOUND)
        if offset >= len(entries):
            return self._nak(seq, 0, LIST, ERR_EOF, offset)
        out = b""
        for e in entries[offset:]:
            raw = e.encode("utf-8", "replace") + b"\0"
            if len(out) + len(raw) > DATA_MAX:
                break
            out += raw
        return pack(seq + 1, 0, ACK, LIST, offset, out)

    def _open(self, seq, data):
        _, local = self._local(self._path_arg(data))
        if local is None or not local.is_file():
            return self._nak(seq, 0, OPEN_RO, ERR_FILE_NOT_FOUND)
        if len(self.sessions) >= MAX_SESSIONS:
            return self._nak(seq, 0, OPEN_RO, ERR_NO_SESSIONS)
        if self.logger is not None:
            self.logger.flush()
        try:
            f = open(local, "rb")
            size = local.stat().st_size
        except OSError:
            return self._nak(seq, 0, OPEN_RO, ERR_FAIL)
        session = next(s for s in range(256) if s not in self.sessions)
        self.sessions[session] = (f, size)
        return pack(seq + 1, session, ACK, OPEN_RO, 0, struct.pack("<I", size))

    def _read(self, seq, session, offset, size, req):
        entry = self.sessions.get(session)
        if entry is None:
            return self._nak(seq, session, req, ERR_INVALID_SESSION)
        f, total = entry
        if offset >= total:
            return self._nak(seq, session, req, ERR_EOF, offset)
        f.seek(offset)
        chunk = f.read(min(size, DATA_MAX, total - offset))
        return pack(seq + 1, session, ACK, req, offset, chunk)

    def _crc(self, seq, data):
        _, local = self._local(self._path_arg(data))
        if local is None or not local.is_file():
            return self._nak(seq, 0, CRC32, ERR_FILE_NOT_FOUND)
        crc = 0
        with open(local, "rb") as f:
            for block in iter(lambda: f.read(1 << 16), b""):
                crc = zlib.crc32(block, crc)
        return pack(seq + 1, 0, ACK, CRC32, 0, struct.pack("<I", crc & 0xFFFFFFFF))

    def _remove(self, seq, data):
        vpath, local = self._local(self._path_arg(data))
        if local is None or not local.is_file():
            return self._nak(seq, 0, REMOVE, ERR_FILE_NOT_FOUND)
        active = self.logger.active_path if self.logger is not None else None
        if active is not None and local.resolve() == Path(active).resolve():
            return self._nak(seq, 0, REMOVE, ERR_FILE_PROTECTED)
        try:
            local.unlink()
        except OSError:
            return self._nak(seq, 0, REMOVE, ERR_FAIL)
        return pack(seq + 1, 0, ACK, REMOVE, 0)

    # ------------------------------------------------------------------ burst read
    def tick(self, now: float) -> None:
        if self._burst is None:
            return
        self._credit = min(float(MAX_BURST), self._credit + (now - self._last) * RATE_PKT_S)
        self._last = now
        self._send_burst()

    def _send_burst(self) -> None:
        b = self._burst
        link, who, session, seq, offset, to = b
        entry = self.sessions.get(session)
        if entry is None:
            self._burst = None
            return
        f, total = entry
        while self._credit >= 1.0:
            self._credit -= 1.0
            seq += 1
            if offset >= total:
                self._send(link, who, pack(seq, session, NAK, BURST, offset, bytes([ERR_EOF]), burst_complete=1), to)
                self._burst = None
                return
            f.seek(offset)
            chunk = f.read(min(DATA_MAX, total - offset))
            last = offset + len(chunk) >= total
            self._send(link, who, pack(seq, session, ACK, BURST, offset, chunk, burst_complete=int(last)), to)
            offset += len(chunk)
            if last:
                self._burst = None
                return
        b[3], b[4] = seq, offset

    def close(self) -> None:
        for f, _ in self.sessions.values():
            f.close()
        self.sessions.clear()
