"""MAVLink 2 signing: key files, the frame verifier against pymavlink's signer, replay rules."""
from __future__ import annotations

import hashlib

import pytest
from pymavlink.dialects.v20 import common as mavlink

from mavreact.errors import UserError
from mavreact.protocol.signing import (
    NEW_STREAM_WINDOW_TICKS,
    Verdict,
    Verifier,
    WallClockSigning,
    load_key,
    parse_key,
    sign_outgoing,
    wall_ticks,
)

KEY = bytes(range(32))
NOW = 1.7e9  # a fixed wall clock, s since 1970


def signer(key=KEY, link_id=0, sysid=255, compid=190, timestamp=None):
    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    mav.signing.secret_key = key
    mav.signing.sign_outgoing = True
    mav.signing.link_id = link_id
    mav.signing.timestamp = wall_ticks(NOW) if timestamp is None else timestamp
    return mav


def arm_frame(mav) -> bytes:
    return mav.command_long_encode(1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0).pack(mav)


def test_that_a_passphrase_hashes_as_mavproxy_does(tmp_path):
    from MAVProxy.modules.mavproxy_signing import SigningModule
    f = tmp_path / "k"
    f.write_text("correct horse battery staple\n")
    expected = SigningModule.passphrase_to_key(None, "correct horse battery staple")
    assert load_key(f) == expected == hashlib.sha256(b"correct horse battery staple").digest()


def test_that_raw_and_hex_keys_are_read_as_they_are(tmp_path):
    raw = tmp_path / "raw"
    raw.write_bytes(KEY)
    hexf = tmp_path / "hex"
    hexf.write_text("  " + KEY.hex().upper() + "\n")
    assert load_key(raw) == KEY and load_key(hexf) == KEY


@pytest.mark.parametrize("content, words", [(b"", "empty"), (b"\xff\xfe\x00" * 5, "neither"), (b"a\nb\n", "2 lines")])
def test_that_bad_key_files_are_one_line_errors(content, words):
    with pytest.raises(UserError, match=words):
        parse_key(content, "k")


def test_that_a_missing_key_file_names_itself(tmp_path):
    with pytest.raises(UserError, match="nothere"):
        load_key(tmp_path / "nothere")


def test_that_good_unsigned_bad_and_replayed_frames_are_told_apart():
    v = Verifier(KEY, clock=lambda: NOW)
    mav = signer()
    first = arm_frame(mav)
    assert v.check(first) is Verdict.GOOD
    assert v.check(first) is Verdict.REPLAY  # the same bytes again
    assert v.check(arm_frame(mav)) is Verdict.GOOD  # the next timestamp
    assert v.check(arm_frame(signer(key=bytes(32)))) is Verdict.BAD_SIGNATURE
    plain = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    assert v.check(arm_frame(plain)) is Verdict.UNSIGNED
    tampered = bytearray(arm_frame(mav))
    tampered[14] ^= 1  # payload changed after signing
    assert v.check(bytes(tampered)) is Verdict.BAD_SIGNATURE


def test_that_a_forged_huge_timestamp_cannot_lock_a_ground_station_out():
    """pymavlink's check_signature records the stream timestamp before checking the
    signature; the verifier must not."""
    v = Verifier(KEY, clock=lambda: NOW)
    forged = signer(key=bytes(32), timestamp=2 ** 48 - 2)
    assert v.check(arm_frame(forged)) is Verdict.BAD_SIGNATURE
    assert v.check(arm_frame(signer())) is Verdict.GOOD


def test_that_a_new_stream_more_than_a_minute_old_is_a_replay():
    v = Verifier(KEY, clock=lambda: NOW)
    old = signer(timestamp=wall_ticks(NOW) - NEW_STREAM_WINDOW_TICKS - 10)
    assert v.check(arm_frame(old)) is Verdict.REPLAY
    recent = signer(link_id=1, timestamp=wall_ticks(NOW) - NEW_STREAM_WINDOW_TICKS + 10)
    assert v.check(arm_frame(recent)) is Verdict.GOOD


def test_that_streams_are_separate_per_link_id_and_source():
    v = Verifier(KEY, clock=lambda: NOW)
    a, b = signer(link_id=0), signer(link_id=1)
    fa, fb = arm_frame(a), arm_frame(b)  # same timestamp, different streams
    assert v.check(fa) is Verdict.GOOD and v.check(fb) is Verdict.GOOD


def test_that_wall_clock_signing_never_goes_back_and_follows_the_clock():
    t = [NOW]
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    sign_outgoing(mav, KEY, 2, clock=lambda: t[0])
    assert isinstance(mav.signing, WallClockSigning)
    v = Verifier(KEY, clock=lambda: t[0])
    stamps = []
    for k in range(5):
        frame = mav.heartbeat_encode(2, 12, 0, 0, 0).pack(mav)
        assert v.check(frame) is Verdict.GOOD and frame[-13] == 2
        stamps.append(int.from_bytes(frame[-12:-6], "little"))
        if k == 2:
            t[0] += 10.0
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    assert stamps[-1] >= wall_ticks(NOW + 10.0)
    # a pymavlink parser with the key verifies our frames
    rx = mavlink.MAVLink(None)
    rx.signing.secret_key = KEY
    t[0] += 1.0
    (msg,) = rx.parse_buffer(mav.heartbeat_encode(2, 12, 0, 0, 0).pack(mav))
    assert msg.get_signed()
