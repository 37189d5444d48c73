"""A ULog writer (PX4's log format, https://docs.px4.io/main/en/dev_log/ulog_file_format.html),
written from the spec: read by pyulog, PlotJuggler and PX4 Flight Review.

File: the 16-byte header (magic ``ULog\\x01\\x12\\x35``, version 1, start timestamp µs), the
flag bits message ``B``, then the definitions (``F`` formats, ``I`` info, ``P`` initial
parameters), then the data section: ``A`` subscriptions, ``D`` data, ``L`` log text, ``P``
parameter changes, ``S`` sync. Every message is ``uint16 size, uint8 type, payload``; every
topic's format starts with ``uint64_t timestamp`` (µs). Little-endian, no padding (formats are
laid out so that fields fall on their natural alignment anyway).
"""
from __future__ import annotations

import struct
from typing import BinaryIO

MAGIC = b"ULog\x01\x12\x35"
VERSION = 1
SYNC_MAGIC = bytes([0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12])

_TYPES = {"int8_t": "b", "uint8_t": "B", "int16_t": "h", "uint16_t": "H", "int32_t": "i", "uint32_t": "I",
          "int64_t": "q", "uint64_t": "Q", "float": "f", "double": "d", "bool": "?", "char": "c"}

# log levels of 'L' messages (ASCII digits, as syslog / PX4)
LEVEL = {0: b"0", 1: b"1", 2: b"2", 3: b"3", 4: b"4", 5: b"5", 6: b"6", 7: b"7"}


class Topic:
    """One logged topic: name, its fields ``[(type, name, count)]`` and the packer of a row."""

    def __init__(self, name: str, fields: list[tuple[str, str, int]], msg_id: int) -> None:
        if not fields or fields[0][:2] != ("uint64_t", "timestamp"):
            raise ValueError(f"topic {name}: the first field must be 'uint64_t timestamp'")
        self.name, self.fields, self.msg_id = name, fields, msg_id
        codes = "".join(f"{n}s" if t == "char" else (str(n) if n > 1 else "") + _TYPES[t] for t, _, n in fields)
        self.struct = struct.Struct("<" + codes)
        # the whole 'D' message in one pack: size, type, msg_id, row
        self.message = struct.Struct("<HBH" + codes)
        self.prefix = (2 + self.struct.size, ord("D"), msg_id)
        self.format = name + ":" + "".join(f"{t}{f'[{n}]' if n > 1 else ''} {f};" for t, f, n in fields)


def _msg(kind: bytes, payload: bytes) -> bytes:
    if len(payload) > 0xFFFF:
        raise ValueError("ULog message longer than 65535 bytes")
    return struct.pack("<HB", len(payload), kind[0]) + payload


def _key_value(type_name: str, key: str, value: bytes) -> bytes:
    k = f"{type_name} {key}".encode("ascii")
    return struct.pack("<B", len(k)) + k + value


def _param_payload(name: str, value, integer: bool) -> bytes:
    if integer:
        return _key_value("int32_t", name, struct.pack("<i", int(value)))
    return _key_value("float", name, struct.pack("<f", float(value)))


class ULogWriter:
    """Writes one ULog file. ``add_topic`` before ``start_data``; then ``write`` rows."""

    def __init__(self, f: BinaryIO, start_us: int) -> None:
        self.f = f
        self.topics: dict[str, Topic] = {}
        self._data = False
        f.write(MAGIC + struct.pack("<BQ", VERSION, start_us))
        f.write(_msg(b"B", bytes(8) + bytes(8) + bytes(24)))  # no compat/incompat flags, no appended data

    def add_topic(self, name: str, fields: list[tuple[str, str, int]]) -> Topic:
        if self._data:
            raise RuntimeError("formats belong to the definitions section")
        topic = Topic(name, fields, len(self.topics))
        self.topics[name] = topic
        self.f.write(_msg(b"F", topic.format.encode("ascii")))
        return topic

    def info(self, key: str, value) -> None:
        """An ``I`` message: str -> char[len], int -> int32_t, float -> float."""
        if isinstance(value, str):
            raw = value.encode("utf-8")
            self.f.write(_msg(b"I", _key_value(f"char[{len(raw)}]", key, raw)))
        elif isinstance(value, int):
            self.f.write(_msg(b"I", _key_value("int32_t", key, struct.pack("<i", value))))
        else:
            self.f.write(_msg(b"I", _key_value("float", key, struct.pack("<f", float(value)))))

    def param(self, name: str, value, integer: bool) -> None:
        """A ``P`` message: initial values before ``start_data``, changes after it."""
        self.f.write(_msg(b"P", _param_payload(name, value, integer)))

    def start_data(self) -> None:
        """End the definitions: subscribe every topic (``A``, multi id 0)."""
        self._data = True
        for t in self.topics.values():
            self.f.write(_msg(b"A", struct.pack("<BH", 0, t.msg_id) + t.name.encode("ascii")))
        self.sync()

    def write(self, topic: Topic, *values) -> None:
        self.f.write(topic.message.pack(*topic.prefix, *values))

    def row(self, topic: Topic, *values) -> bytes:
        """The ``D`` message of one row, to write later with others (``write_rows``)."""
        return topic.message.pack(*topic.prefix, *values)

    def write_rows(self, rows) -> None:
        self.f.write(b"".join(rows))

    def text(self, level: int, timestamp_us: int, text: str) -> None:
        self.f.write(_msg(b"L", LEVEL.get(level, b"6") + struct.pack("<Q", timestamp_us) + text.encode("utf-8", "replace")))

    def sync(self) -> None:
        self.f.write(_msg(b"S", SYNC_MAGIC))
