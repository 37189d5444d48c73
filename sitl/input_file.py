"""Reading a file the user named (``--airframe``): the simulator's twin of ``mavreact/input_file.py``
(sitl imports nothing from mavreact). Opened without blocking, refused unless a regular file
(a FIFO, ``/dev/zero``, a directory), read only up to ``limit`` bytes; every refusal an
``OSError``-free ``ValueError`` naming the file, which the CLI prints as one line (exit 2).
"""
from __future__ import annotations

import os
import stat


def read_bytes(path: str | os.PathLike, limit: int, kind: str) -> bytes:
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise ValueError(f"{path}: cannot read {kind} file ({exc.strerror})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            what = ("a named pipe (FIFO)" if stat.S_ISFIFO(st.st_mode) else "a device"
                    if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else "a directory"
                    if stat.S_ISDIR(st.st_mode) else "not a regular file")
            raise ValueError(f"{path}: {what}, not an {kind} file; refused")
        if st.st_size > limit:
            raise ValueError(f"{path}: {st.st_size} bytes, more than an {kind} file may be ({limit // 1024} kB)")
        data = os.read(fd, limit + 1)
        if len(data) > limit:
            raise ValueError(f"{path}: more than an {kind} file may be ({limit // 1024} kB)")
        return data
    except OSError as exc:
        raise ValueError(f"{path}: cannot read {kind} file ({exc.strerror})") from None
    finally:
        os.close(fd)
