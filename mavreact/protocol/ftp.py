"""MAVLink FTP's wire format (``FILE_TRANSFER_PROTOCOL``'s payload), shared by the vehicle's
read-only FTP server and the ground's log client: opcodes, NAK error codes, the header, and
``pack`` / ``unpack``. ``LOG_ROOT`` is PX4's log directory as FTP names it.
"""
from __future__ import annotations

import struct

# opcodes
NONE, TERMINATE, RESET, LIST, OPEN_RO, READ, CREATE, WRITE, REMOVE, MKDIR, RMDIR, OPEN_WO, TRUNCATE, RENAME, CRC32, \
    BURST = range(16)
ACK, NAK = 128, 129
# NAK error codes
ERR_FAIL, ERR_FAIL_ERRNO, ERR_INVALID_DATA_SIZE, ERR_INVALID_SESSION, ERR_NO_SESSIONS, ERR_EOF, ERR_UNKNOWN_COMMAND, \
    ERR_FILE_EXISTS, ERR_FILE_PROTECTED, ERR_FILE_NOT_FOUND = range(1, 11)

HEADER = struct.Struct("<HBBBBBBI")  # seq, session, opcode, size, req_opcode, burst_complete, padding, offset
DATA_MAX = 239
PAYLOAD_LEN = 251
LOG_ROOT = "/fs/microsd/log"


def pack(seq: int, session: int, opcode: int, req_opcode: int, offset: int, data: bytes = b"",
         burst_complete: int = 0) -> list[int]:
    raw = HEADER.pack(seq & 0xFFFF, session, opcode, len(data), req_opcode, burst_complete, 0, offset) + data
    return list(raw.ljust(PAYLOAD_LEN, b"\0"))


def unpack(payload) -> tuple:
    raw = bytes(payload)
    seq, session, opcode, size, req_opcode, burst, _, offset = HEADER.unpack_from(raw)
    return seq, session, opcode, req_opcode, burst, offset, raw[HEADER.size:HEADER.size + min(size, DATA_MAX)]
