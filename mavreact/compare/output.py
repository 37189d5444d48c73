"""Where ``mavreact compare`` writes its results: one JSON file, written whole or not at all."""
from __future__ import annotations

import json
from pathlib import Path

from mavreact.atomic_file import write_atomic
from mavreact.errors import OperationFailed


def write_json(out: Path, obj: dict, name: str = "compare.json") -> Path:
    """``obj`` as ``out/name`` (indented JSON), written whole or not at all."""
    path = out / name
    try:
        write_atomic(path, json.dumps(obj, indent=2) + "\n", new_mode=0o644)
    except OSError as exc:
        raise OperationFailed(f"--out {str(out)!r}: cannot write {name} ({exc.strerror})") from None
    return path
