"""Output paths checked before the work starts: a command that will write files refuses, in one
line, a directory it cannot create or write in (a full or read-only disk, a file in the way),
rather than fail after minutes of work. A directory made for a command that then fails (bad
options found later, a diverged run, Ctrl-C) is removed again if it is still empty
(``remove_unused_dirs``, called by the CLI on a non-zero exit)."""
from __future__ import annotations

import tempfile
from pathlib import Path

from mavreact.errors import UserError


def writable_dir(path: str | Path, option: str) -> Path:
    """``path`` as a directory that exists (created with its parents) and takes a new file;
    ``option`` names the command-line option in the error (``--out``)."""
    d = Path(path)
    missing = [p for p in (d, *d.parents) if not p.exists()]
    try:
        d.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise UserError(f"{option} {d}: not a directory (a file is in the way)") from None
    except OSError as exc:
        raise UserError(f"{option} {d}: cannot create the directory ({exc.strerror})") from None
    _created.extend(reversed(missing))
    probe_writable(d, option)
    return d


_created: list[Path] = []  # the directories writable_dir made in this process, outermost first


def remove_unused_dirs() -> None:
    """Remove the directories ``writable_dir`` made that are still empty, innermost first."""
    for d in reversed(_created):
        try:
            d.rmdir()
        except OSError:
            pass  # it holds what the command wrote before it failed, or is gone
    _created.clear()


def probe_writable(directory: str | Path, option: str) -> None:
    """Raise a ``UserError`` naming ``option`` unless a file can be created in ``directory``."""
    try:
        with tempfile.TemporaryFile(dir=directory):
            pass
    except NotADirectoryError:
        raise UserError(f"{option} {directory}: not a directory") from None
    except OSError as exc:
        raise UserError(f"{option} {directory}: cannot write in it ({exc.strerror})") from None
