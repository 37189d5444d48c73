"""STATUSTEXT as a ground station reads it: MAVLink 2's long texts come in 50-character chunks
sharing a non-zero ``id`` (``chunk_seq`` 0, 1, ...; the last chunk is shorter), joined here."""
from __future__ import annotations

from typing import Any

CHUNK = 50  # characters in one STATUSTEXT


def reassemble(parts: dict[int, dict[int, str]], msg: Any) -> str | None:
    """The whole text ``msg`` completes (None while a long text's chunks are still coming);
    ``parts`` holds the chunks heard so far, by text id, between calls."""
    text = msg.text if isinstance(msg.text, str) else msg.text.decode(errors="replace")
    text = text.rstrip("\x00")
    text_id = getattr(msg, "id", 0)
    if not text_id:
        return text
    chunks = parts.setdefault(text_id, {})
    chunks[int(getattr(msg, "chunk_seq", 0))] = text
    if len(text) == CHUNK:
        return None
    del parts[text_id]
    return "".join(chunks[k] for k in sorted(chunks))
