"""sitl.wire: the lean MAVLink 2 codec produces and reads exactly what pymavlink does."""
from __future__ import annotations

import math
import random
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink

from sitl import units
from sitl.wire import (
    FIELDS_IMU_MAG_BARO,
    ControlsReader,
    Encoder,
    HilGps,
    HilSensor,
    HilStateQuaternion,
    Odometry,
    StateReader,
    encode_command_long,
)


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


_VALUES = st.one_of(st.floats(-1e3, 1e3), st.floats(allow_nan=True, allow_infinity=True, width=32),
                   st.sampled_from((0.0, -0.0, 0.2, 2.5, -2.5, 255.0 * 9.80665e-3, 1.0 * 9.80665e-3, 1e12)))


@settings(max_examples=150, deadline=None)
@given(st.lists(_VALUES, min_size=16, max_size=16), st.integers(0, 2**64 - 1), st.integers(0, 255),
       st.sampled_from((0, 1, 10, 255)))
def test_that_the_whole_frame_packs_are_the_general_framing_and_pymavlink(v, t_us, seq, satellites):
    """The hot frames packed whole (header, payload as truncated, CRC_EXTRA in one ``struct``) are
    the bytes of ``Encoder.frame`` over the payload and pymavlink's, whatever the values: NaN,
    saturation, an acceleration whose mG has a zero high byte (a truncated HIL_STATE_QUATERNION),
    no satellites (a truncated HIL_GPS)."""
    enc, ref = Encoder(9, 51), Encoder(9, 51)
    enc.seq = ref.seq = seq
    lat, lon = max(-90.0, min(90.0, v[7] if math.isfinite(v[7]) else 0.0)), v[8]
    got = enc.hil_state_quaternion(t_us, v[0:4], v[4:7], lat, lon, v[9], v[10:13], v[13:16])
    want = ref.frame(115, struct.pack("<QfffffffiiihhhHHhhh", t_us, *v[0:7], *units.geodetic_to_e7_e7_mm(lat, lon, v[9]),
                                      *units.m_s_to_cm_s_3(v[10:13]), 0, 0,
                                      *(units.saturate_int(a / 9.80665e-3, -32768, 32767) for a in v[13:16])))
    assert got == want
    got = enc.hil_sensor(t_us, v[0:3], v[3:6], v[6:9], v[9], v[10], v[11])
    want = ref.frame(107, struct.pack("<QfffffffffffffIB", t_us, *v[0:10], 0.0, v[10], v[11], FIELDS_IMU_MAG_BARO, 0))
    assert got == want
    got = enc.hil_gps(t_us, lat, lon, v[9], v[10:13], 120, 180, satellites, 3)
    assert (enc.seq, len(pymavlink_parse(got))) == ((seq + 3) & 0xFF, 1)
    ref.seq = (ref.seq + 1) & 0xFF
    mav = mavlink.MAVLink(None, srcSystem=9, srcComponent=51)
    mav.seq = (seq + 2) & 0xFF
    vn, ve, vd = v[10:13]
    speed = math.hypot(vn, ve)
    cog = 65535 if not speed > 0.01 else units.saturate_int(math.degrees(math.atan2(ve, vn)) % 360.0 * 100.0, 0, 65535) % 36000
    theirs = mav.hil_gps_encode(t_us, 3, *units.geodetic_to_e7_e7_mm(lat, lon, v[9]), 120, 180,
                                units.saturate_int(speed * 100.0, 0, 65535), *units.m_s_to_cm_s_3(v[10:13]), cog,
                                satellites, 0, 0).pack(mav)
    assert got == theirs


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


# ---------------------------------------------------------------- the controller's end


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**64 - 1), st.integers(0, 2**64 - 1), st.lists(st.floats(width=32), min_size=4, max_size=4),
       st.sampled_from([0, 1, 129]), st.integers(0, 255))
def test_that_the_controls_encoder_is_byte_identical_to_pymavlink(t_us, flags, u, mode, seq):
    enc = Encoder(9, 1)
    enc.seq = seq
    mav = mavlink.MAVLink(None, srcSystem=9, srcComponent=1)
    mav.seq = seq
    ours = enc.hil_actuator_controls(t_us, u[0], u[1], u[2], u[3], mode, flags)
    assert ours == mav.hil_actuator_controls_encode(t_us, u + [0.0] * 12, mode, flags).pack(mav)
    assert enc.seq == (seq + 1) % 256


def _f32(rng) -> float:
    """A random float32 value, sometimes a special one."""
    return rng.choice([rng.uniform(-1e3, 1e3), 0.0, -0.0, float("inf"), float("nan"), 1e-40])


def _random_state_frames(rng, mav):
    """(frame bytes, pymavlink's message) for a random HIL_STATE_QUATERNION / ODOMETRY / HIL_SENSOR / HIL_GPS."""
    kind = rng.randrange(4)
    i32, i16, u16 = (lambda: rng.randint(-2**31, 2**31 - 1)), (lambda: rng.randint(-2**15, 2**15 - 1)), \
        (lambda: rng.randint(0, 2**16 - 1))
    t = rng.choice([0, rng.randrange(2**64)])
    zero = rng.random() < 0.3  # trailing fields zero: a truncated payload
    if kind == 0:
        msg = mav.hil_state_quaternion_encode(t, [_f32(rng) for _ in range(4)], _f32(rng), _f32(rng), _f32(rng),
                                              i32(), i32(), i32(), i16(), i16(), i16(), u16(), u16(),
                                              *((0, 0, 0) if zero else (i16(), i16(), i16())))
    elif kind == 1:
        msg = mav.odometry_encode(t, rng.randrange(256), rng.randrange(256), *[_f32(rng) for _ in range(3)],
                                  [_f32(rng) for _ in range(4)], *[_f32(rng) for _ in range(6)],
                                  [_f32(rng) for _ in range(21)], [_f32(rng) for _ in range(21)],
                                  *((0, 0, 0) if zero else (rng.randrange(256), rng.randrange(256),
                                                            rng.randint(-128, 127))))
    elif kind == 2:
        msg = mav.hil_sensor_encode(t, *[_f32(rng) for _ in range(13)], rng.randrange(2**32), 0)
    else:
        msg = mav.hil_gps_encode(t, 3, i32(), i32(), i32(), u16(), u16(), u16(), i16(), i16(), i16(), u16(), 10, 0, 0)
    frame = msg.pack(mav)
    mav.seq = (mav.seq + 1) % 256
    return frame


def _same(a, b) -> bool:
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return a == b and type(a) is type(b)


def _assert_decoded_like_pymavlink(ours: list, data: bytes) -> None:
    theirs = [m for m in pymavlink_parse(data)
              if m.get_type() in ("HIL_STATE_QUATERNION", "ODOMETRY", "HIL_SENSOR", "HIL_GPS")]
    assert [m.get_type() for m in ours] == [m.get_type() for m in theirs]
    for o, t in zip(ours, theirs):
        for name in t.get_fieldnames():
            assert _same(getattr(t, name), getattr(o, name)), (t.get_type(), name)
        assert o._fields == tuple(t.get_fieldnames())


@pytest.mark.parametrize("seed", range(8))
def test_that_state_frames_decode_as_pymavlink_decodes_them(seed):
    rng = random.Random(seed)
    mav = mavlink.MAVLink(None, srcSystem=2, srcComponent=51)
    data = b"".join(_random_state_frames(rng, mav) for _ in range(40))
    _assert_decoded_like_pymavlink(StateReader().feed(data), data)


def test_that_state_frames_split_anywhere_decode_the_same():
    enc = Encoder(2, 51)
    data = enc.hil_sensor(4000, (0, 0, -9.8), (0, 0, 0), (0.2, 0, 0.4), 1000.0, 488.0, 20.0) + \
        enc.hil_gps(4000, 47.3, 8.5, 488.0, (1.0, 0.0, 0.0)) + \
        enc.odometry(4000, (1.0, 2.0, -3.0), (1.0, 0.0, 0.0, 0.0), (0.1, 0.2, 0.3), (0.0, 0.0, 0.1)) + \
        enc.hil_state_quaternion(4000, (1, 0, 0, 0), (0, 0, 0.1), 47.3, 8.5, 488.0, (0.1, 0.2, 0.3), (0, 0, -9.8))
    whole = StateReader().feed(data)
    assert [type(m) for m in whole] == [HilSensor, HilGps, Odometry, HilStateQuaternion]
    _assert_decoded_like_pymavlink(whole, data)
    for cut in range(len(data) + 1):
        r = StateReader()
        assert _same(r.feed(data[:cut]) + r.feed(data[cut:]), whole)
        assert r.skipped_bytes == 0 and r.frames == 4


@settings(max_examples=100, deadline=None)
@given(st.binary(max_size=400), st.binary(max_size=400), st.integers(0, 2**40))
def test_that_garbage_around_a_state_never_hides_it_and_never_raises(before, after, t_us):
    good = Encoder(2, 51).hil_state_quaternion(t_us, (1, 0, 0, 0), (0, 0, 0), 47.3, 8.5, 488.0, (0, 0, 0), (0, 0, -9.8))
    r = StateReader()
    got = r.feed(before) + r.feed(good) + r.feed(after)
    assert any(type(m) is HilStateQuaternion and m.time_usec == t_us and m.lat == 473000000 for m in got)


def test_that_corrupted_and_truncated_state_frames_are_dropped_and_the_reader_resynchronises():
    rng = random.Random(3)
    enc = Encoder(2, 51)
    good = enc.hil_state_quaternion(4000, (1, 0, 0, 0), (0, 0, 0), 47.3, 8.5, 488.0, (1, 2, 3), (0, 0, -9.8))
    r = StateReader()
    for _ in range(200):
        bad = bytearray(good)
        bad[rng.randrange(1, len(bad))] ^= 1 << rng.randrange(8)
        for m in r.feed(bytes(bad)):
            assert m.time_usec == 4000 and (m.vx, m.vy, m.vz) == (100, 200, 300)  # only if the flip was benign
    r.feed(good[:30])  # a frame cut short, then the link carries on
    nxt = enc.hil_state_quaternion(8000, (1, 0, 0, 0), (0, 0, 0), 47.3, 8.5, 488.0, (0, 0, 0), (0, 0, -9.8))
    assert [m.time_usec for m in r.feed(nxt)] == [8000]
    assert r.skipped_bytes > 0
    assert StateReader().feed(struct.pack("<4B", 0xFD, 0xFF, 0, 0)) == []  # a lone header claiming 255 bytes


def test_that_a_garbage_header_claiming_an_unknown_frame_does_not_swallow_a_state():
    # hypothesis found it: a garbage STX whose claimed frame of an unknown id (no CRC to check)
    # ends exactly where the data ends, with a valid state inside it
    good = Encoder(2, 51).hil_state_quaternion(0, (1, 0, 0, 0), (0, 0, 0), 47.3, 8.5, 488.0, (0, 0, 0), (0, 0, -9.8))
    r = StateReader()
    got = r.feed(b"\xfd:\x01\x00\x00\x00\x00") + r.feed(good)
    assert [type(m) for m in got] == [HilStateQuaternion] and got[0].lat == 473000000


def test_that_the_routed_readers_pair_each_message_with_its_frames_sysid():
    """A sim link connection carrying several vehicles: each message with the header's sysid, in
    the lockstep shape (whole frames) and split across reads alike."""
    a, b = Encoder(21, 51), Encoder(22, 51)
    states = (a.hil_state_quaternion(4000, (1, 0, 0, 0), (0, 0, 0), 47.3, 8.5, 488.0, (0, 0, 0), (0, 0, -9.8))
              + b.hil_state_quaternion(8000, (1, 0, 0, 0), (0, 0, 0), 47.3, 8.5, 489.0, (0, 0, 0), (0, 0, -9.8)))
    whole = StateReader().feed_routed(states)
    assert [(s, m.time_usec) for s, m in whole] == [(21, 4000), (22, 8000)]
    r = StateReader()
    split = r.feed_routed(states[:7]) + r.feed_routed(states[7:40]) + r.feed_routed(states[40:])
    assert [(s, m.time_usec) for s, m in split] == [(21, 4000), (22, 8000)]
    ca, cb = Encoder(21, 1), Encoder(22, 1)
    one = ca.hil_actuator_controls(4000, 0.5, 0.5, 0.5, 0.5, 128, 1)
    assert [(s, m.time_usec) for s, m in ControlsReader().feed_routed(one)] == [(21, 4000)]
    two = one + cb.hil_actuator_controls(8000, 0.5, 0.5, 0.5, 0.5, 128, 1)
    assert [(s, m.time_usec) for s, m in ControlsReader().feed_routed(two)] == [(21, 4000), (22, 8000)]
    assert [m.time_usec for m in ControlsReader().feed(two)] == [4000, 8000]  # feed: messages alone, as before


def test_that_a_carrier_connections_frames_walked_in_place_decode_as_the_general_scan():
    """``ControlsReader`` walks a read of whole controls frames back to back in place (a
    connection carrying a block of vehicles); from a command, a truncated payload, a signed or
    corrupted frame, garbage or a partial frame on it takes the general scan: the messages, their
    sysids and the reader's counters are those of the scan alone, however the bytes are cut."""
    rng = random.Random(3)
    encs = [Encoder(20 + i, 1) for i in range(6)]
    for trial in range(200):
        parts = []
        for _ in range(rng.randint(1, 12)):
            e = rng.choice(encs)
            kind = rng.random()
            if kind < 0.7:
                u = [rng.choice((0.0, rng.random())) for _ in range(4)]
                parts.append(e.hil_actuator_controls(rng.randrange(1 << 40), *u, rng.choice((0, 128)), 1))
            elif kind < 0.8:
                parts.append(encode_command_long(e, 400, (1.0,)))
            elif kind < 0.9:
                f = bytearray(e.hil_actuator_controls(4000, 0.5, 0.5, 0.5, 0.5, 128, 1))
                f[rng.randrange(1, len(f))] ^= 0x40  # corrupted
                parts.append(bytes(f))
            else:
                parts.append(bytes(rng.randrange(256) for _ in range(rng.randint(1, 9))))  # garbage
        data = b"".join(parts)
        cut = rng.randrange(len(data) + 1)
        reads = [data] if trial % 2 else [data[:cut], data[cut:]]
        walked, scanned = ControlsReader(), ControlsReader()
        got = [m for chunk in reads for m in walked.feed_routed(chunk)]
        want = [m for chunk in reads for m in scanned._scan(chunk, True)]
        assert got == want
        assert (walked.frames, walked.skipped_bytes, bytes(walked.buf)) == \
            (scanned.frames, scanned.skipped_bytes, bytes(scanned.buf))
