"""MAVLink 2 message signing on the ground links (mavlink.io "Message Signing").

The key file (``--signing-key FILE``) holds one of, tried in this order:

- exactly 32 bytes: the raw secret key;
- 64 hexadecimal digits (surrounding whitespace ignored): the key in hex;
- one line of text: a passphrase, hashed with SHA-256 into the key, exactly as MAVProxy's
  ``signing setup PASSPHRASE`` / ``signing key PASSPHRASE`` do (the trailing newline is not
  part of it). A 32-character passphrase must end with a newline, or it reads as a raw key.

Timestamps are 10 µs ticks since 2015-01-01 00:00 UTC. Outgoing frames carry
``max(wall clock, last timestamp + 1)`` (:class:`WallClockSigning`), so several tools sharing
one stream identity never fall behind one another. Incoming frames are checked by
:class:`Verifier`: the signature is verified *before* the stream's timestamp moves, so a
forged frame with a huge timestamp cannot lock a ground station out (pymavlink's own
``check_signature`` records the timestamp first, and that bug lets it). A frame whose
timestamp is not newer than the last accepted one of its stream ``(link id, sysid, compid)`` is
a replay; a new stream is accepted when it is at most one minute behind the vehicle's clock.
"""
from __future__ import annotations

import enum
import hashlib
import re
import struct
import time
from pathlib import Path

from pymavlink.dialects.v20.common import MAVLinkSigning

from mavreact.errors import UserError

KEY_LEN = 32
SIGNATURE_LEN = 13  # link id (1) + timestamp (6) + signature (6)
INCOMPAT_SIGNED = 0x01
STX_V2 = 0xFD
EPOCH_2015_S = 1420070400
TICKS_PER_S = 100_000  # 10 µs
NEW_STREAM_WINDOW_TICKS = 60 * TICKS_PER_S
_HEX64 = re.compile(r"[0-9a-fA-F]{64}")


def passphrase_to_key(passphrase: str) -> bytes:
    """MAVProxy's ``passphrase_to_key``: SHA-256 of the passphrase's bytes."""
    return hashlib.sha256(passphrase.encode("utf-8")).digest()


def parse_key(data: bytes, where: str = "signing key") -> bytes:
    """The 32-byte key that ``data`` (a key file's content) holds (see the module doc)."""
    if len(data) == KEY_LEN:
        return bytes(data)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise UserError(f"{where}: {len(data)} bytes that are neither a 32-byte raw key, 64 hex digits "
                        "nor a text passphrase") from None
    stripped = text.strip()
    if _HEX64.fullmatch(stripped):
        return bytes.fromhex(stripped)
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if not lines:
        raise UserError(f"{where}: the file is empty (expected a 32-byte key, 64 hex digits or a passphrase)")
    if len(lines) > 1:
        raise UserError(f"{where}: {len(lines)} lines; a passphrase file holds one line")
    return passphrase_to_key(lines[0].rstrip("\r\n"))


def load_key(path: str | Path) -> bytes:
    """Read a key file; a missing or unreadable file is a ``UserError`` naming it."""
    from mavreact import input_file
    data = input_file.read_bytes(path, "key", f"--signing-key {path}")
    return parse_key(data, f"--signing-key {path}")


def wall_ticks(now_s: float | None = None) -> int:
    """The signing clock: 10 µs ticks since 2015-01-01 UTC."""
    now_s = time.time() if now_s is None else now_s
    return int((max(now_s, EPOCH_2015_S) - EPOCH_2015_S) * TICKS_PER_S)


class WallClockSigning(MAVLinkSigning):
    """pymavlink's signing state whose ``timestamp`` never lags the wall clock.

    pymavlink reads ``timestamp`` for each frame it signs and adds one; here the read value is
    ``max(stored, wall_ticks())``, so timestamps stay strictly increasing and near real time.
    """

    def __init__(self, clock=time.time) -> None:
        self._clock = clock
        self._ts = 0
        super().__init__()

    @property
    def timestamp(self) -> int:  # type: ignore[override]
        return max(self._ts, wall_ticks(self._clock()))

    @timestamp.setter
    def timestamp(self, value: int) -> None:
        self._ts = int(value)


def sign_outgoing(mav, key: bytes, link_id: int, clock=time.time) -> None:
    """Make the pymavlink ``MAVLink`` object ``mav`` sign every frame it packs."""
    signing = WallClockSigning(clock)
    signing.secret_key = bytes(key)
    signing.link_id = int(link_id) & 0xFF
    signing.sign_outgoing = True
    mav.signing = signing


class Verdict(enum.Enum):
    UNSIGNED = "unsigned"
    GOOD = "good"
    BAD_SIGNATURE = "bad signature"
    REPLAY = "replayed or old timestamp"


class Verifier:
    """Checks incoming frames against one key, remembering each stream's last timestamp."""

    def __init__(self, key: bytes, clock=time.time) -> None:
        if len(key) != KEY_LEN:
            raise ValueError(f"a signing key has {KEY_LEN} bytes, got {len(key)}")
        self.key = bytes(key)
        self.clock = clock
        self.streams: dict[tuple[int, int, int], int] = {}
        self.latest = 0  # highest accepted timestamp
        self.counts = {v: 0 for v in Verdict}

    def now_ticks(self) -> int:
        return max(self.latest, wall_ticks(self.clock()))

    def check(self, frame: bytes) -> Verdict:
        """The verdict on one complete, CRC-checked frame (its bytes as received)."""
        verdict = self._check(bytes(frame))
        self.counts[verdict] += 1
        return verdict

    def _check(self, frame: bytes) -> Verdict:
        if len(frame) < 12 + SIGNATURE_LEN or frame[0] != STX_V2 or not frame[2] & INCOMPAT_SIGNED:
            return Verdict.UNSIGNED
        link_id = frame[-13]
        tlow, thigh = struct.unpack("<IH", frame[-12:-6])
        ts = tlow | (thigh << 32)
        digest = hashlib.sha256(self.key + frame[:-6]).digest()[:6]
        if digest != frame[-6:]:
            return Verdict.BAD_SIGNATURE
        stream = (link_id, frame[5], frame[6])
        last = self.streams.get(stream)
        if last is not None:
            if ts <= last:
                return Verdict.REPLAY
        elif ts + NEW_STREAM_WINDOW_TICKS < self.now_ticks():
            return Verdict.REPLAY
        self.streams[stream] = ts
        if ts > self.latest:
            self.latest = ts
        return Verdict.GOOD
