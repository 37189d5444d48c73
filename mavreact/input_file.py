"""Reading a file a user named: the one rule of mavreact for every input file (keys, airframes,
parameters, missions, terrain tiles, zenoh configs, tlogs).

A named file is opened without blocking (a FIFO with no writer would wait for ever), must be a
regular file (a device such as ``/dev/zero``, a FIFO or a directory is refused, not read), and is
read only up to the limit of its kind (``LIMITS``): a larger file is refused naming its size and
the limit, so ``/dev/urandom`` or a 10 GB file never fills the memory. Every refusal is a
``UserError``: one line naming the option and the file, exit 2. The simulator has its twin
(``sitl/input_file.py``), as sitl imports nothing from mavreact.
"""
from __future__ import annotations

import os
import stat

from mavreact.errors import UserError

KB, MB = 1024, 1024 * 1024
LIMITS = {  # bytes, by kind of file
    "key": 1 * KB,  # a 32-byte key as 64 hex digits, or a passphrase, on one line
    "airframe": 64 * KB,  # a TOML of a few kB
    "params": 1 * MB,  # QGC's parameter file: a few hundred lines
    "mission": 16 * MB,  # a plan of 10,000 items is ~5 MB
    "terrain": 26 * MB,  # an SRTM1 tile: 3601 x 3601 int16 (25.9 MB)
    "zenoh config": 1 * MB,
    "tlog": 2048 * MB,  # a telemetry log of hours
    "storage": 16 * MB,  # the vehicle's own state.json / missions.json
}
_KINDS_OF_FILE = ((stat.S_ISFIFO, "is a named pipe (FIFO)"), (stat.S_ISCHR, "is a character device"),
                  (stat.S_ISBLK, "is a block device"), (stat.S_ISSOCK, "is a socket"), (stat.S_ISDIR, "is a directory"))


def what_it_is(mode: int) -> str:
    for test, name in _KINDS_OF_FILE:
        if test(mode):
            return name
    return "is not a regular file"


def read_bytes(path: str | os.PathLike, kind: str, where: str | None = None) -> bytes:
    """The bytes of ``path``, a regular file of at most ``LIMITS[kind]`` bytes. ``where``: how
    the error names it (default: the path). Raises UserError (missing, unreadable, not a regular
    file, too large)."""
    limit = LIMITS[kind]
    where = where or str(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise UserError(f"{where}: cannot read it ({exc.strerror})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise UserError(f"{where}: {what_it_is(st.st_mode)}, not a regular file; refused")
        if st.st_size > limit:
            raise UserError(f"{where}: {st.st_size} bytes, more than {_a(kind)} file may be ({_size(limit)})")
        chunks, total = [], 0
        while total <= limit:
            chunk = os.read(fd, min(1 * MB, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
        if total > limit:  # it grew while read
            raise UserError(f"{where}: more than {_a(kind)} file may be ({_size(limit)})")
        return b"".join(chunks)
    except OSError as exc:
        raise UserError(f"{where}: cannot read it ({exc.strerror})") from None
    finally:
        os.close(fd)


def read_text(path: str | os.PathLike, kind: str, where: str | None = None, encoding: str = "utf-8") -> str:
    """``read_bytes`` decoded; bytes that are not ``encoding`` are a UserError naming the first."""
    data = read_bytes(path, kind, where)
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as exc:
        raise UserError(f"{where or path}: byte {exc.start}: not UTF-8 text: is this {_a(kind)} file?") from None


def _a(kind: str) -> str:
    return ("an " if kind[0] in "aeiou" else "a ") + kind


def _size(n: int) -> str:
    return f"{n // MB} MB" if n >= MB else f"{n // KB} kB"


# The input files of the command line, by option (``"--option"`` for every command that has it,
# ``"COMMAND dest"`` for a positional), with their kind. ``mavreact.cli`` checks each while parsing
# (``option_type``): a device, a FIFO, a file over its kind's limit or an empty one is refused
# before the command starts anything; the command then reads it with ``read_bytes``.
INPUT_OPTIONS = {
    "--signing-key": "key", "--airframe": "airframe", "--params": "params", "--terrain": "terrain",
    "--zenoh-config": "zenoh config", "router --config": "zenoh config", "bench flood --mission": "mission",
    "bench mission --file": "mission", "mission show file": "mission", "mission upload file": "mission",
    "fly mission": "mission",
}
# The files the command line writes: an existing device, FIFO or directory in their place is refused.
OUTPUT_OPTIONS = ("--timing", "--law-csv", "--estimator-csv", "--captures-csv", "--events-csv", "--truth-csv",
                  "dashboard --tlog")
MAY_BE_EMPTY = {"params"}  # an empty parameter file: every parameter at its default (changes saved to it)
MAY_BE_DIRECTORY = {"terrain"}  # a directory of SRTM tiles


def option_type(kind: str | None, option: str, previous=None):
    """The argparse ``type`` of a file option: the path (a string), once checked (see
    ``INPUT_OPTIONS``); ``kind`` None: an output file. ``previous``: the option's own type, applied after."""
    import argparse

    def parse(text):
        value = previous(text) if previous is not None else text
        try:
            st = os.stat(text)
        except (OSError, ValueError):
            return value  # missing: the command says so (or creates it)
        if stat.S_ISDIR(st.st_mode) and kind in MAY_BE_DIRECTORY:
            return value
        if not stat.S_ISREG(st.st_mode):
            raise argparse.ArgumentTypeError(f"{text}: {what_it_is(st.st_mode)}, not a regular file; refused")
        if kind is not None:
            if st.st_size > LIMITS[kind]:
                raise argparse.ArgumentTypeError(f"{text}: {st.st_size} bytes, more than {_a(kind)} file may be "
                                                 f"({_size(LIMITS[kind])})")
            if st.st_size == 0 and kind not in MAY_BE_EMPTY:
                raise argparse.ArgumentTypeError(f"{text}: the file is empty (expected {_a(kind)} file)")
        return value

    parse.__name__ = "file"
    return parse
