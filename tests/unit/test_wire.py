"""sitl.wire: the lean MAVLink 2 codec produces and reads exactly what pymavlink does."""
from __future__ import annotations

import random

import pytest
from hypothesis import given, settings, strategies as st
from pymavlink.dialects.v20 import common as mavlink

from sitl.wire import FIELDS_IMU_MAG_BARO, ControlsReader, Encoder


def pymavlink_parse(data: bytes) -> list:
    mav = mavlink.MAVLink(None)
    mav.robust_parsing = True
    return [m for m in (mav.parse_buffer(data) or []) if m.get_type() != "BAD_DATA"]


def pymavlink_controls(t_us: int, controls, mode=128, flags=1, seq=0, signed=False) -> bytes:
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    mav.seq = seq
    if signed:
        mav.signing.secret_key = bytes(range(32))
        mav.signing.link_id = 0
        mav.signing.timestamp = 1
        mav.signing.sign_outgoing = True
    return mav.hil_actuator_controls_encode(t_us, list(controls) + [0.0] * (16 - len(controls)), mode, flags).pack(mav)


def test_that_encoded_frames_are_byte_identical_to_pymavlink():
    enc = Encoder(7, 51)
    mav = mavlink.MAVLink(None, srcSystem=7, srcComponent=51)
    ours = enc.hil_sensor(123456789, (0.1, -0.2, -9.8), (0.01, 0.02, -0.03), (0.21, 0.018, 0.43),
                          955.5, 488.25, 11.8)
    theirs = mav.hil_sensor_encode(123456789, 0.1, -0.2, -9.8, 0.01, 0.02, -0.03, 0.21, 0.018, 0.43,
                                   955.5, 0.0, 488.25, 11.8, FIELDS_IMU_MAG_BARO, 0).pack(mav)
    assert ours == theirs
    mav.seq = enc.seq  # pymavlink's pack() does not advance the sequence, send() does
    ours = enc.hil_gps(4000, 47.397742, 8.545594, 498.123, (1.0, 2.0, -0.5))
    theirs = mav.hil_gps_encode(4000, 3, 473977420, 85455940, 498123, 100, 100, 224, 100, 200, -50,
                                6343, 10, 0, 0).pack(mav)
    assert ours == theirs
    mav.seq = enc.seq
    ours = enc.hil_state_quaternion(8000, (0.9, 0.1, -0.2, 0.3), (0.1, 0.2, 0.3), 47.5, 8.5, 500.0,
                                    (1.0, -2.0, 3.0), (0.0, 0.0, -9.80665))
    theirs = mav.hil_state_quaternion_encode(8000, [0.9, 0.1, -0.2, 0.3], 0.1, 0.2, 0.3, 475000000, 85000000,
                                             500000, 100, -200, 300, 0, 0, 0, 0, -1000).pack(mav)
    assert ours == theirs


def test_that_sequence_numbers_run_and_wrap_and_sysid_compid_are_set():
    enc = Encoder(3, 51)
    frames = [enc.hil_gps(0, 0.0, 0.0, 0.0, (0.0, 0.0, 0.0)) for _ in range(300)]
    msgs = pymavlink_parse(b"".join(frames))
    assert [m.get_seq() for m in msgs] == [i % 256 for i in range(300)]
    assert {(m.get_srcSystem(), m.get_srcComponent()) for m in msgs} == {(3, 51)}


def test_that_out_of_range_values_saturate_instead_of_breaking_the_frame():
    enc = Encoder(1, 51)
    frame = enc.hil_state_quaternion(0, (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 47.0, 8.0, 500.0,
                                     (1e6, float("nan"), -1e6), (1e9, 0.0, -1e9))
    (m,) = pymavlink_parse(frame)
    assert (m.vx, m.vy, m.vz, m.xacc, m.zacc) == (32767, 0, -32768, 32767, -32768)


@pytest.mark.parametrize("signed", [False, True])
def test_that_the_reader_decodes_pymavlink_controls_split_anywhere(signed):
    frames = pymavlink_controls(4000, [0.1, 0.2, 0.3, 0.4], signed=signed) + \
        mavlink.MAVLink(None, 1, 1).heartbeat_encode(6, 12, 0, 0, 0).pack(mavlink.MAVLink(None, 1, 1)) + \
        pymavlink_controls(8000, [1.0, 0.0, 0.5, 0.25], seq=2, signed=signed)
    for cut in range(len(frames) + 1):
        r = ControlsReader()
        got = r.feed(frames[:cut]) + r.feed(frames[cut:])
        assert [c.time_usec for c in got] == [4000, 8000]
        assert got[0].controls[:4] == pytest.approx((0.1, 0.2, 0.3, 0.4))
        assert got[1].controls[:4] == (1.0, 0.0, 0.5, 0.25)
        assert (got[0].mode, got[0].flags) == (128, 1)


def test_that_zero_controls_truncated_to_one_payload_byte_decode_as_zeros():
    frame = pymavlink_controls(0, [0.0] * 16, mode=0, flags=0)
    assert len(frame) == 10 + 1 + 2  # MAVLink 2 truncation keeps one byte
    (c,) = ControlsReader().feed(frame)
    assert c == (0, (0.0,) * 16, 0, 0)


@settings(max_examples=100, deadline=None)
@given(st.binary(max_size=600), st.binary(max_size=600), st.integers(0, 2**40))
def test_that_garbage_around_a_frame_never_hides_it_and_never_raises(before, after, t_us):
    good = pymavlink_controls(t_us, [0.5, 0.5, 0.5, 0.5])
    r = ControlsReader()
    got = r.feed(before) + r.feed(good) + r.feed(after)
    assert any(c.time_usec == t_us and c.controls[:4] == (0.5,) * 4 for c in got)


def test_that_corrupted_frames_are_dropped_and_the_next_good_one_is_read():
    rng = random.Random(1)
    good = pymavlink_controls(4000, [0.7] * 4)
    r = ControlsReader()
    for _ in range(200):
        bad = bytearray(good)
        bad[rng.randrange(1, len(bad))] ^= 1 << rng.randrange(8)
        for c in r.feed(bytes(bad)):
            assert c.time_usec == 4000 and c.controls[:4] == pytest.approx((0.7,) * 4)  # only if the flip was benign
    assert [c.time_usec for c in r.feed(pymavlink_controls(12000, [0.1] * 4))] == [12000]
    assert r.skipped_bytes > 0


def test_that_odometry_is_byte_identical_to_pymavlink():
    enc = Encoder(2, 51)
    mav = mavlink.MAVLink(None, srcSystem=2, srcComponent=51)
    nan_cov = [float("nan")] + [0.0] * 20
    ours = enc.odometry(12000, (1.5, -2.25, -10.125), (0.9, 0.1, -0.2, 0.3), (0.5, 0.25, -1.0), (0.1, -0.2, 0.3))
    theirs = mav.odometry_encode(12000, 1, 1, 1.5, -2.25, -10.125, [0.9, 0.1, -0.2, 0.3], 0.5, 0.25, -1.0,
                                 0.1, -0.2, 0.3, nan_cov, nan_cov, 0, 0, 0).pack(mav)
    assert ours == theirs
