"""Parameter values and ids on the wire (PARAM_VALUE / PARAM_SET), as PX4 and QGroundControl
exchange them: an INT32 parameter travels byte-wise in the float field (PX4's
``MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE``: the int32's four bytes, not its value cast to
float); a REAL32 as itself. Both ends of a link use these: the vehicle's parameter table, the
ground's ``fault`` command and the flight log's parameter reader.
"""
from __future__ import annotations

import struct

MAV_PARAM_TYPE_INT32 = 6
MAV_PARAM_TYPE_REAL32 = 9
PARAM_ID_LEN = 16
INT32_MIN, INT32_MAX = -2 ** 31, 2 ** 31 - 1
_INT_TYPES = {1: (0, 255), 2: (-128, 127), 3: (0, 65535), 4: (-32768, 32767),
              5: (0, 2 ** 32 - 1), 6: (INT32_MIN, INT32_MAX)}  # MAV_PARAM_TYPE_(U)INT8..32


def encode_wire_value(value: float, param_type: int) -> float:
    """The float that carries ``value`` in PARAM_VALUE/PARAM_SET under byte-wise encoding: an
    integer type's bytes reinterpreted as a float32, a REAL32 as itself."""
    if param_type in _INT_TYPES:
        lo, hi = _INT_TYPES[param_type]
        fmt = "<I" if lo == 0 else "<i"
        return struct.unpack("<f", struct.pack(fmt, max(lo, min(hi, int(value)))))[0]
    return float(value)


def decode_wire_value(raw: float, param_type: int) -> float:
    """The value a PARAM_VALUE/PARAM_SET float field carries (byte-wise encoding): an integer
    type's value from the float32's bytes (``int`` for those), a REAL32 as is."""
    if param_type in _INT_TYPES:
        bits = struct.pack("<f", raw)
        if param_type in (1, 3, 5):
            return struct.unpack("<I", bits)[0] & (0xFF if param_type == 1 else 0xFFFF if param_type == 3 else 0xFFFFFFFF)
        value = struct.unpack("<i", bits)[0]
        if param_type == 2:
            value = (value & 0xFF) - 256 * bool(value & 0x80)
        elif param_type == 4:
            value = (value & 0xFFFF) - 65536 * bool(value & 0x8000)
        return value
    return float(raw)


def param_id_bytes(name: str) -> str:
    """PARAM_VALUE.param_id: at most 16 characters (no terminator when exactly 16)."""
    return name[:PARAM_ID_LEN]


def decode_param_id(raw) -> str:
    """A received param_id (str or bytes, NUL padded) as a name."""
    if isinstance(raw, (bytes, bytearray)):
        raw = raw.decode("ascii", errors="replace")
    return str(raw).split("\x00", 1)[0].strip()
