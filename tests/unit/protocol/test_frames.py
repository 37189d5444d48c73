"""Whole-datagram frame splitting (mavreact.protocol.frames) against pymavlink's own packing."""
from __future__ import annotations

import random

from pymavlink.dialects.v20 import common as mavlink

from mavreact.protocol.frames import MAX_FRAME_LEN, split_frames
from mavreact.vehicle.link.transport import Link


def _frames():
    mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    hb = mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(mav)
    cmd = mavlink.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(mav)
    return hb, cmd


def test_that_a_datagram_of_frames_splits_into_exactly_those_frames():
    hb, cmd = _frames()
    frames, bad = split_frames(hb + cmd + hb)
    assert frames == [hb, cmd, hb] and bad == 0


def test_that_parsing_stops_at_the_first_byte_that_cannot_start_a_frame():
    hb, cmd = _frames()
    frames, bad = split_frames(hb + b"\x00" + cmd)
    assert frames == [hb] and bad == 1  # the command after the garbage byte is not hunted for
    assert split_frames(b"\x01" + hb) == ([], 1)
    assert split_frames(hb[:-1]) == ([], 1)  # cut short
    assert split_frames(b"") == ([], 0)


def test_that_random_garbage_yields_no_more_frames_than_start_markers():
    rng = random.Random(5)
    for _ in range(500):
        data = rng.randbytes(rng.randrange(1, 2000))
        frames, bad = split_frames(data)
        assert all(len(f) <= MAX_FRAME_LEN and f[0] in (0xFD, 0xFE) for f in frames)
        assert sum(map(len, frames)) <= len(data)


def test_that_a_link_counts_bad_crc_as_bad_and_unknown_ids_apart_and_keeps_good_frames():
    hb, cmd = _frames()
    broken = bytearray(cmd)
    broken[-1] ^= 0xFF
    unknown = bytearray(hb)
    unknown[7] = 0xEE  # a message id no dialect here knows
    link = Link("t", 1)
    msgs = link.feed(hb + bytes(broken) + bytes(unknown) + cmd)
    assert [m.get_type() for m in msgs] == ["HEARTBEAT", "COMMAND_LONG"]
    assert link.stats.rx_frames == 2 and link.stats.rx_bad == 1  # the bad CRC
    assert link.stats.rx_unknown == 1  # a legal frame of a message not known here: not bad input (PX4 ignores it)


def test_that_a_64_kB_datagram_of_garbage_costs_little_to_refuse():
    import time
    data = random.Random(1).randbytes(65000)
    link = Link("t", 1)
    t0 = time.perf_counter()
    for _ in range(100):
        link.feed(data)
    per_datagram_s = (time.perf_counter() - t0) / 100
    assert per_datagram_s < 1e-3  # pymavlink's stream parser took 5.7 ms
