"""A seeded fuzz corpus blasted at both ground ports of the real controller: random bytes,
truncated and corrupted frames, and well-formed frames with absurd values. Afterwards the
process still runs and answers, its mode, arming, parameters and mission are what they were,
and the bad input was counted (the running totals NAMED_VALUE_INT RX_BAD and RX_DROP)."""
from __future__ import annotations

import math
import random
import socket
import struct
import time

import pytest
from conftest import free_udp_port
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink
from vehicle_helpers import Client, download_items, upload_items

from mavreact.mission.items import NAV_TAKEOFF, NAV_WAYPOINT, MissionItem
from mavreact.vehicle.link import registry

M = mavutil.mavlink
SEED = 20240611
DATAGRAMS = 3000
HOME_E7 = (473977420, 85455940)
ABSURD = (math.nan, math.inf, -math.inf, 1e38, -1e38)
PARAMS = ("RCT_KP", "RCT_ALPHA", "MPC_XY_CRUISE", "MIS_TAKEOFF_ALT", "COM_DL_LOSS_T", "RCT_THR_LAW")
pytestmark = [pytest.mark.integration, pytest.mark.slow]


def _rx_bad(m) -> bool:
    return m.name == "RX_BAD"


def _totals(c, after: tuple[int, int] = (-1, -1)) -> tuple[int, int]:
    """(RX_BAD, RX_DROP) of one NAMED_VALUE_INT burst, RX_BAD above ``after``'s: every bad
    datagram is one or the other (parsed and refused, or dropped unparsed over the budget)."""
    bad = c.wait_type("NAMED_VALUE_INT", 5, lambda m: _rx_bad(m) and m.value > after[0]).value
    return bad, c.wait_type("NAMED_VALUE_INT", 5, lambda m: m.name == "RX_DROP").value


class Corpus:
    """Datagrams and whether each one must be counted as bad input by the vehicle."""

    def __init__(self, seed: int, sysid: int) -> None:
        self.rng = random.Random(seed)
        self.sysid = sysid
        self.mav = mavlink.MAVLink(None, srcSystem=200, srcComponent=190)

    def pack(self, msg) -> bytes:
        self.mav.srcSystem = self.rng.choice([s for s in range(1, 255) if s != self.sysid])
        return msg.pack(self.mav)

    def absurd_frame(self) -> tuple[bytes, bool]:
        r, sid = self.rng, self.sysid
        a = lambda: r.choice(ABSURD)  # noqa: E731
        kind = r.randrange(8)
        if kind == 0:  # NaN/inf (or absurdly far) in a field the set-point uses
            mask, used = r.choice([(0b110111111000, (0, 1, 2)), (0b110111000111, (3, 4, 5)),
                                   (0b100111111000, (0, 1, 2, 9))])
            v = [0.0] * 11
            v[r.choice(used)] = a()
            msg = mavlink.MAVLink_set_position_target_local_ned_message(0, sid, 1, M.MAV_FRAME_LOCAL_NED, mask, *v)
            return self.pack(msg), True
        if kind == 1:  # PARAM_SET with a value no parameter accepts
            name = r.choice(PARAMS)
            return self.pack(mavlink.MAVLink_param_set_message(sid, 1, name.encode(), a(), 9)), True
        if kind == 2:  # PARAM_SET of a parameter that does not exist
            name = "".join(r.choice("ABCXYZ_019") for _ in range(r.randrange(1, 17)))
            return self.pack(mavlink.MAVLink_param_set_message(sid, 1, name.encode(), 1.0, 9)), True
        if kind == 3:  # a mission far over any limit: NO_SPACE, old mission kept
            return self.pack(mavlink.MAVLink_mission_count_message(sid, 1, r.randrange(2001, 65536), 0)), False
        if kind == 4:  # unknown command, LONG or INT: UNSUPPORTED (a legal request, not counted as bad)
            cmd = r.choice([c for c in range(31000, 31100) if c not in registry.core().commands])
            if r.random() < 0.5:
                msg = mavlink.MAVLink_command_long_message(sid, 1, cmd, 0, *[r.uniform(-1e6, 1e6) for _ in range(7)])
            else:
                msg = mavlink.MAVLink_command_int_message(sid, 1, 0, cmd, 0, 0, 1, 2, 3, 4, 5, 6, 7)
            return self.pack(msg), False
        if kind == 5:  # arm with param1 neither 0 nor 1; takeoff to an infinite altitude
            if r.random() < 0.5:
                p1 = r.choice([math.nan, math.inf, 2.0, -1.0, 0.5])
                return self.pack(mavlink.MAVLink_command_long_message(
                    sid, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, p1, 0, 0, 0, 0, 0, 0)), True
            return self.pack(mavlink.MAVLink_command_long_message(
                sid, 1, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0, r.choice([math.inf, -math.inf]))), True
        if kind == 6:  # DO_SET_MODE / SET_MODE with mode numbers PX4 does not have
            main, sub = r.randrange(13, 256), r.randrange(0, 256)
            if r.random() < 0.5:
                return self.pack(mavlink.MAVLink_command_long_message(
                    sid, 1, M.MAV_CMD_DO_SET_MODE, 0, 1, main, sub, 0, 0, 0, 0)), True
            return self.pack(mavlink.MAVLink_set_mode_message(sid, 1, main << 16 | sub << 24)), True
        # a DO_SET_MODE with non-finite numbers
        return self.pack(mavlink.MAVLink_command_long_message(
            sid, 1, M.MAV_CMD_DO_SET_MODE, 0, math.nan, a(), a(), 0, 0, 0, 0)), True

    def datagram(self) -> tuple[bytes, bool]:
        r = self.rng
        kind = r.randrange(5)
        if kind == 0:
            return bytes(r.randrange(256) for _ in range(r.randrange(1, 280))), True
        if kind == 1:  # noise that starts like a frame
            body = bytes(r.randrange(256) for _ in range(r.randrange(0, 60)))
            return bytes([r.choice([0xFD, 0xFE])]) + body, True
        frame, counted = self.absurd_frame()
        if kind == 2:
            return frame[:r.randrange(1, len(frame))], True  # truncated
        if kind == 3:
            b = bytearray(frame)
            for _ in range(r.randrange(1, 4)):
                b[r.randrange(1, len(b))] ^= 1 << r.randrange(8)  # corrupted (STX kept)
            return bytes(b), True
        return frame, counted


def _params(c: Client) -> dict:
    c.drain()
    c.mav.param_request_list_send(c.sysid, 1)
    seen = {}
    while True:
        m = c.wait_type("PARAM_VALUE", 5)
        # the value's 4 bytes: INT32 parameters are sent byte-wise, and -1 reads as a NaN float
        seen[m.param_id] = (m.param_type, struct.pack("<f", m.param_value))
        if len(seen) == m.param_count:
            return seen


def _upload(c: Client, items) -> int:
    return upload_items(c, items)


def _download(c: Client) -> list:
    return [(m.seq, m.command, m.x, m.y, m.z) for m in download_items(c)]


def _snapshot(c: Client) -> dict:
    hb = c.wait_type("HEARTBEAT", 5)
    return {"mode": (hb.base_mode, hb.custom_mode), "params": _params(c), "mission": _download(c)}


def test_that_a_fuzz_corpus_on_both_ports_changes_nothing_and_is_counted(processes, instance):
    i = instance
    processes.mavreact("sitl", "--instance", str(i), "--speed", "max")
    ctl = processes.mavreact("controller", "--instance", str(i), "--gcs", f"127.0.0.1:{18570 + i}",
                             "--api", f"127.0.0.1:{14580 + i},127.0.0.1:{free_udp_port()}")
    c = Client(i)
    blaster = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        c.wait_type("HEARTBEAT", 20, lambda m: m.system_status == M.MAV_STATE_STANDBY)
        items = [MissionItem(0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_TAKEOFF, x=HOME_E7[0], y=HOME_E7[1], z=5.0),
                 MissionItem(1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_WAYPOINT, x=HOME_E7[0] + 900, y=HOME_E7[1],
                             z=5.0)]
        assert _upload(c, items) == M.MAV_MISSION_ACCEPTED
        before = _snapshot(c)
        assert not before["mode"][0] & M.MAV_MODE_FLAG_SAFETY_ARMED
        errors_before = _totals(c)

        corpus = Corpus(SEED, c.sysid)
        counted = 0
        t0 = time.monotonic()
        for k in range(DATAGRAMS):
            data, must_count = corpus.datagram()
            counted += must_count
            blaster.sendto(data, ("127.0.0.1", (18570 if k % 2 else 14580) + i))
            if k % 100 == 99:
                c.drain()
                time.sleep(0.01)  # let the vehicle keep up: a kernel drop is not a test of it
        assert time.monotonic() - t0 < 15
        time.sleep(0.3)

        assert ctl.poll() is None, processes.log(ctl)
        assert c.command(31999) == M.MAV_RESULT_UNSUPPORTED  # still answering
        after = _snapshot(c)
        assert after == before
        errors_after = _totals(c, errors_before)
        errors = sum(errors_after) - sum(errors_before)
        print(f"fuzz: {DATAGRAMS} datagrams, {counted} must count, RX_BAD + RX_DROP +{errors}")
        assert errors >= 0.9 * counted, (errors_after, errors_before, counted)
        start = len(c.log)
        c.since(start, "STATUSTEXT", 7, lambda m: "bad or refused frames" in m.text)
        assert "Traceback" not in processes.log(ctl)
    finally:
        blaster.close()
        c.close()
