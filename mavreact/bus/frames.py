"""Split a byte string (a UDP datagram) into whole MAVLink frames, without decoding them.

The bus carries one frame per sample. A datagram from a ground station may hold several
frames (or junk); :func:`split_frames` cuts it at the frame boundaries the headers give, so
every frame, signed or not, is forwarded byte for byte and checked (CRC, signature) only by
the vehicle's own parser. Pure functions.
"""
from __future__ import annotations

MAGIC_V2 = 0xFD
MAGIC_V1 = 0xFE
HEADER_LEN_V2 = 10  # magic, len, incompat, compat, seq, sysid, compid, msgid x3
HEADER_LEN_V1 = 6   # magic, len, seq, sysid, compid, msgid
CRC_LEN = 2
SIGNATURE_LEN = 13
INCOMPAT_SIGNED = 0x01


def frame_length(buf: bytes, start: int = 0) -> int | None:
    """Length in bytes of the frame whose magic byte is ``buf[start]``; ``None`` if
    ``buf[start]`` is not a magic byte or the header is cut off."""
    if start >= len(buf):
        return None
    magic = buf[start]
    if magic == MAGIC_V2:
        if start + 3 > len(buf):
            return None
        payload_len, incompat = buf[start + 1], buf[start + 2]
        signed = SIGNATURE_LEN if incompat & INCOMPAT_SIGNED else 0
        return HEADER_LEN_V2 + payload_len + CRC_LEN + signed
    if magic == MAGIC_V1:
        if start + 2 > len(buf):
            return None
        return HEADER_LEN_V1 + buf[start + 1] + CRC_LEN
    return None


def split_frames(buf: bytes) -> list[bytes]:
    """The complete frames in ``buf``, in order; bytes before a magic byte and a cut-off
    last frame are dropped."""
    frames: list[bytes] = []
    i, n = 0, len(buf)
    while i < n:
        length = frame_length(buf, i)
        if length is None:
            i += 1
            continue
        if i + length > n:
            break
        frames.append(bytes(buf[i:i + length]))
        i += length
    return frames


def frame_msgid(frame: bytes) -> int | None:
    """The message id in a frame's header, or ``None`` if it is not a frame header."""
    if len(frame) >= HEADER_LEN_V2 and frame[0] == MAGIC_V2:
        return frame[7] | (frame[8] << 8) | (frame[9] << 16)
    if len(frame) >= HEADER_LEN_V1 and frame[0] == MAGIC_V1:
        return frame[5]
    return None
