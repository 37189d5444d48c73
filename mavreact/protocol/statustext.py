"""MAVLink 2's long STATUSTEXT rule, both ways: the vehicle cuts a text into 50-character
chunks sharing a non-zero ``id`` (``chunk_seq`` 0, 1, ...; the last chunk is shorter), a
ground station joins them (the dashboard, the command client)."""
from __future__ import annotations

from typing import Any

STATUSTEXT_CHUNK = 50  # characters in one STATUSTEXT


def statustext_chunks(text: str, text_id: int) -> list[tuple[bytes, int, int]]:
    """``(text, id, chunk_seq)`` of the STATUSTEXT frames that carry ``text``.

    MAVLink 2's long-statustext rule: a text of up to 50 characters is one frame with id 0;
    a longer one is cut into 50-character chunks sharing a non-zero ``id`` with ``chunk_seq``
    0, 1, ...; the last chunk holds a NUL (a text filling its last chunk exactly gets an empty
    chunk after it), so ground stations know where it ends.
    """
    data = text.encode("ascii", "replace")
    if len(data) <= STATUSTEXT_CHUNK:
        return [(data, 0, 0)]
    chunks = [data[k:k + STATUSTEXT_CHUNK] for k in range(0, len(data), STATUSTEXT_CHUNK)]
    if len(chunks[-1]) == STATUSTEXT_CHUNK:
        chunks.append(b"")
    return [(c, text_id, i) for i, c in enumerate(chunks)]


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
    if len(text) == STATUSTEXT_CHUNK:
        return None
    del parts[text_id]
    return "".join(chunks[k] for k in sorted(chunks))
