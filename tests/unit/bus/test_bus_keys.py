"""Key expressions of the zenoh bus (docs/architecture.md "Zenoh bus", contract) and the pure
helpers of mavreact.bus: frame splitting, UDP URLs, the callback inbox."""
from __future__ import annotations

import threading

import pytest
import zenoh
from hypothesis import given
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink2

from mavreact.bus import keys
from mavreact.bus.bridge import UdpUrl, parse_udp_url
from mavreact.bus.frames import frame_msgid, split_frames
from mavreact.bus.inbox import Inbox
from mavreact.errors import UserError

fleets = st.from_regex(r"[A-Za-z0-9_.\-]{1,12}", fullmatch=True)
sysids = st.integers(1, 255)
names = st.sampled_from(sorted(m.msgname for m in mavlink2.mavlink_map.values()))


def test_that_the_keys_are_the_contract_ones():
    assert keys.DEFAULT_FLEET == "mavreact"
    assert keys.DEFAULT_ENDPOINT == "tcp/127.0.0.1:7447"
    assert keys.out_key("mavreact", 1, "HEARTBEAT") == "mavreact/1/mav/out/HEARTBEAT"
    assert keys.in_key("mavreact", 1) == "mavreact/1/mav/in"
    assert keys.live_key("mavreact", 1) == "mavreact/@live/1"
    assert keys.FRAME_ENCODING == "application/octet-stream"


@given(fleets, sysids, names)
def test_that_keys_parse_back_and_the_selectors_match_them(fleet, sysid, name):
    out = keys.out_key(fleet, sysid, name)
    assert keys.parse_out_key(out) == (fleet, sysid, name)
    assert keys.parse_live_key(keys.live_key(fleet, sysid)) == (fleet, sysid)
    # zenoh's own matcher agrees: the selectors the subscribers use include the keys.
    assert zenoh.KeyExpr(keys.out_selector(fleet, sysid)).includes(out)
    assert zenoh.KeyExpr(keys.out_selector(fleet)).includes(out)
    assert zenoh.KeyExpr(keys.live_selector(fleet)).includes(keys.live_key(fleet, sysid))
    assert zenoh.KeyExpr(keys.in_selector()).includes(keys.in_key(fleet, sysid))
    assert not zenoh.KeyExpr(keys.out_selector(fleet, sysid)).intersects(keys.in_key(fleet, sysid))


def test_that_one_vehicles_selector_does_not_match_another_vehicle():
    assert not zenoh.KeyExpr(keys.out_selector("mavreact", 1)).intersects(keys.out_key("mavreact", 12, "HEARTBEAT"))
    # Verbatim '@live' chunk: fleet-wide wildcards do not pick up liveliness keys.
    assert not zenoh.KeyExpr("mavreact/**").intersects(keys.live_key("mavreact", 1))


@pytest.mark.parametrize("fleet", ["", "a/b", "a*", "@live", "a b", "$x", "a?b", "a#b"])
def test_that_bad_fleet_names_are_refused(fleet):
    with pytest.raises(ValueError, match="fleet name"):
        keys.in_key(fleet, 1)


@pytest.mark.parametrize("sysid", [0, 256, -1, True, 1.0, "1"])
def test_that_bad_sysids_are_refused(sysid):
    with pytest.raises(ValueError, match="sysid"):
        keys.live_key("mavreact", sysid)


@pytest.mark.parametrize("key", ["mavreact/1/mav/in", "mavreact/01/mav/out/HEARTBEAT", "mavreact/0/mav/out/X",
                                 "mavreact/1/mav/out/heartbeat", "mavreact/1/mav/out/A/B", "x/@live/1"])
def test_that_other_keys_do_not_parse_as_out_keys(key):
    with pytest.raises(ValueError):
        keys.parse_out_key(key)


def test_that_live_keys_reject_others():
    for key in ("mavreact/live/1", "mavreact/@live/0", "mavreact/@live/1/x", "mavreact/@live/abc"):
        with pytest.raises(ValueError):
            keys.parse_live_key(key)


# --- frames ----------------------------------------------------------------------------------

def _frames(signed: bool) -> list[bytes]:
    mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    if signed:
        mav.signing.secret_key = bytes(32)
        mav.signing.sign_outgoing = True
        mav.signing.timestamp = 1
    msgs = [mavlink2.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3),
            mavlink2.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0),
            mavlink2.MAVLink_statustext_message(6, b"hello", 0, 0),
            mavlink2.MAVLink_param_value_message(b"RCT_KP", 1.5, 9, 10, 0)]
    return [bytes(m.pack(mav)) for m in msgs]


@given(st.lists(st.integers(0, 3), max_size=8), st.booleans(), st.binary(max_size=5).filter(lambda b: 0xFD not in b and 0xFE not in b))
def test_that_a_datagram_splits_into_its_frames(order, signed, junk):
    pool = _frames(signed)
    frames = [pool[i] for i in order]
    assert split_frames(junk + b"".join(frames)) == frames
    parser = mavlink2.MAVLink(None)
    for frame in frames:  # each piece is one whole, valid frame (CRC checked by pymavlink)
        (msg,) = parser.parse_buffer(frame)
        assert msg.get_type() != "BAD_DATA" and frame_msgid(frame) == msg.get_msgId()


def test_that_a_cut_off_frame_is_dropped():
    a, b = _frames(False)[:2]
    assert split_frames(a + b[:-1]) == [a]
    assert split_frames(b"\xfd") == []


def test_that_mavlink1_frames_split_too():
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    v1 = bytes(mavlink2.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(mav, force_mavlink1=True))
    assert v1[0] == 0xFE and split_frames(v1 + v1) == [v1, v1] and frame_msgid(v1) == 0


# --- UDP URLs ------------------------------------------------------------------------------------

@pytest.mark.parametrize("url, parsed", [
    ("udpin:0.0.0.0:14560", UdpUrl(True, "0.0.0.0", 14560)),
    ("udp:127.0.0.1:14550", UdpUrl(True, "127.0.0.1", 14550)),
    ("udpout:10.0.0.5:14550", UdpUrl(False, "10.0.0.5", 14550)),
])
def test_that_udp_urls_parse(url, parsed):
    assert parse_udp_url(url) == parsed


@pytest.mark.parametrize("url", ["tcp:1.2.3.4:5", "udpin:14550", "udpout:host:", "udpout:h:0", "udpin:h:70000", "x"])
def test_that_bad_udp_urls_are_refused_in_one_line(url):
    with pytest.raises(UserError, match="--udp"):
        parse_udp_url(url)


# --- inbox -------------------------------------------------------------------------------------

def test_that_the_inbox_keeps_order_drops_oldest_and_wakes_select():
    box: Inbox[int] = Inbox(capacity=3)
    try:
        assert box.wait(0) is False
        for i in range(5):
            box.put(i)
        assert box.dropped == 2 and box.wait(0) is True
        assert box.drain() == [2, 3, 4] and box.pop() is None
        t = threading.Timer(0.05, box.put, args=(9,))
        t.start()
        assert box.wait(2.0) is True and box.pop() == 9
        t.join()
    finally:
        box.close()
    box.put(1)  # after close: ignored, no write to a closed descriptor
    assert box.wait(0) is False
