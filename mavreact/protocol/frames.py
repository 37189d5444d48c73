"""Splitting a ground datagram into MAVLink frames, cheaply and without resynchronising.

A datagram (or a bus sample) holds whole frames: a frame never spans two of them. So the
first byte must start a frame (``0xFD`` MAVLink 2, ``0xFE`` MAVLink 1), each frame's length
follows from its header, and the byte after a frame must start the next one. At the first
byte that cannot start a frame, or a frame that would run past the end, the rest of the
datagram is dropped and counted as one bad frame: garbage costs a byte comparison, not the
byte-by-byte hunt for a start marker that a stream parser does (pymavlink's ``parse_buffer``
took 5.7 ms over one 65 kB datagram of garbage).
"""
from __future__ import annotations

STX_V2 = 0xFD
STX_V1 = 0xFE
HEADER_V2 = 10
HEADER_V1 = 6
CRC_LEN = 2
SIGNATURE_LEN = 13
IFLAG_SIGNED = 0x01
MAX_FRAME_LEN = HEADER_V2 + 255 + CRC_LEN + SIGNATURE_LEN  # 280 bytes


def split_frames(data: bytes) -> tuple[list[bytes], int]:
    """``(frames, bad)``: the complete frames of ``data`` in order (CRC not checked yet), and
    1 when the datagram ends in bytes that are not a frame (then dropped), else 0."""
    frames = []
    n = len(data)
    at = 0
    while at < n:
        stx = data[at]
        if stx == STX_V2:
            if at + 3 > n:
                return frames, 1
            length = HEADER_V2 + data[at + 1] + CRC_LEN + (SIGNATURE_LEN if data[at + 2] & IFLAG_SIGNED else 0)
        elif stx == STX_V1:
            if at + 2 > n:
                return frames, 1
            length = HEADER_V1 + data[at + 1] + CRC_LEN
        else:
            return frames, 1
        end = at + length
        if end > n:
            return frames, 1
        frames.append(data[at:end])
        at = end
    return frames, 0
