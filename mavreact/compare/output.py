"""Where ``mavreact compare`` writes its results: one JSON file, written whole or not at all."""
from __future__ import annotations

import json
import os
from pathlib import Path

from mavreact.errors import UserError


def write_json(out: Path, obj: dict, name: str = "compare.json") -> Path:
    """``obj`` as ``out/name`` (indented JSON), through a temporary file and a rename."""
    path = out / name
    tmp = out / f".{name}.{os.getpid()}.tmp"
    try:
        tmp.write_text(json.dumps(obj, indent=2) + "\n", encoding="utf-8")
        os.replace(tmp, path)
    except OSError as exc:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise UserError(f"--out {str(out)!r}: cannot write {name} ({exc.strerror})") from None
    return path
