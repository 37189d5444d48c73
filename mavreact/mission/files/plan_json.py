"""A ``.plan`` file's JSON, read once for its mission, geofence and rally readers
(``plan.read_plan_file``, ``plan_areas.read_plan_areas``): its problems as a user meets them."""
from __future__ import annotations

import json

from .problems import Problems


def load_json(text: str, problems: Problems):
    """The document of ``text``; a JSON error (with its line and column, a comment named as
    one), NaN/Infinity or nesting too deep for the parser is added to ``problems`` and raised."""
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except ValueError as exc:
        line = getattr(exc, "lineno", None)
        where = f"line {line} column {exc.colno}" if line is not None else "file"  # type: ignore[attr-defined]
        pos = getattr(exc, "pos", None)
        if pos is not None and text[pos:pos + 2] in ("//", "/*"):
            problems.add(where, "a comment: JSON allows no comments (// or /* */); remove it")
        else:
            problems.add(where, f"not valid JSON: {getattr(exc, 'msg', exc)}")
        problems.raise_if_any()
    except RecursionError:
        problems.add("file", "not valid JSON for a plan: arrays or objects nested too deeply")
        problems.raise_if_any()


def _reject_constant(name: str):
    raise ValueError(f"{name} is not allowed in JSON (write null for NaN)")
