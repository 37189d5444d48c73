"""Long STATUSTEXT: MAVLink 2's chunking rule, checked by reassembling real frames."""
from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import common as mavlink

from mavreact.protocol.statustext import statustext_chunks


def reassemble(frames) -> str:
    """What a ground station rebuilds: chunks of one id in chunk_seq order, up to the NUL."""
    text = ""
    for f in sorted(frames, key=lambda m: m.chunk_seq):
        text += f.text  # pymavlink cuts the 50-byte field at its first NUL
        if len(f.text) < 50:  # a NUL was there: the last chunk
            break
    return text


def frames_of(text: str, text_id: int = 7):
    enc, dec = mavlink.MAVLink(None), mavlink.MAVLink(None)
    out = []
    for chunk, tid, seq in statustext_chunks(text, text_id):
        out.extend(dec.parse_buffer(mavlink.MAVLink_statustext_message(4, chunk, tid, seq).pack(enc)) or [])
    return out


@pytest.mark.parametrize("n", [0, 1, 49, 50, 51, 99, 100, 101, 230])
def test_that_any_text_comes_back_whole(n):
    text = "".join(chr(ord("a") + k % 26) for k in range(n))
    frames = frames_of(text)
    assert reassemble(frames) == text
    if n <= 50:
        assert [(f.id, f.chunk_seq) for f in frames] == [(0, 0)]  # one frame, emitted at once
    else:
        assert {f.id for f in frames} == {7} and [f.chunk_seq for f in frames] == list(range(len(frames)))
        assert len(frames[-1].text) < 50 and all(len(f.text) == 50 for f in frames[:-1])  # the last one ends it


def test_that_a_text_filling_its_last_chunk_gets_an_empty_closing_chunk():
    assert [len(c) for c, _, _ in statustext_chunks("x" * 100, 3)] == [50, 50, 0]


def test_that_the_dashboard_shows_a_long_text_as_one_line():
    from mavreact.dashboard.tracker import TelemetryTracker
    text = "mission rejected: item 3 has autocontinue 0 (stop-and-wait) which this vehicle does not fly"
    tracker = TelemetryTracker()
    enc = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    dec = mavlink.MAVLink(None)
    for chunk, tid, seq in statustext_chunks(text, 9):
        for m in dec.parse_buffer(mavlink.MAVLink_statustext_message(4, chunk, tid, seq).pack(enc)) or []:
            tracker.feed(m, 1.0)
    lines = [t for _, t in tracker.snapshot(1.0).vehicle(1).statustext]
    assert lines == [text]
