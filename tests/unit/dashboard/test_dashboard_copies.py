"""The dashboard's link figures when one vehicle is heard on two links (``--connect`` twice, or
a listening and a sending URL to the same vehicle): each frame arrives twice, interleaved, and
is counted once; the copies are not lost frames (they read lost=43220 after 3 s)."""
from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

from mavreact.dashboard.tracker import TelemetryTracker


def _frames(n: int) -> list:
    sender = mavlink.MAVLink(None, srcSystem=7, srcComponent=1)
    out = []
    for _ in range(n):
        m = mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3)
        m.pack(sender)
        sender.seq = (sender.seq + 1) % 256  # the next sequence number, as a vehicle sends them
        out.append(m)
    return out


def test_that_a_frame_heard_on_two_links_is_counted_once_and_not_lost():
    t = TelemetryTracker()
    frames = _frames(300)  # more than one cycle of the 8-bit sequence number
    for k in range(0, 300, 30):  # link A gives a burst of 30, then link B the same 30
        for link in range(2):
            for m in frames[k:k + 30]:
                t.feed(m, 0.01 * k + 0.001 * link)
    link = t.snapshot(3.0).vehicles[0].link
    assert (link.frames, link.lost) == (300, 0)


def test_that_frames_skipped_are_still_lost():
    t = TelemetryTracker()
    frames = _frames(40)
    for m in frames[:10] + frames[15:]:
        t.feed(m, 0.0)
    link = t.snapshot(1.0).vehicles[0].link
    assert (link.frames, link.lost) == (35, 5)
