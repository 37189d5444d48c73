"""A UDP flooder for ``mavreact bench flood`` (and the flood test): a real process on loopback.

``python -m mavreact.bench.flooder --port P [--port P2 ...] --rate N --big-rate M --seconds S
--seed K`` sends, to each port, ``N`` datagrams per second of mixed garbage (random bytes of
1-1400 bytes; frames with a start marker and random rest; MAVLink 2 HEARTBEATs and COMMAND_LONGs
with a broken CRC; truncated frames) and ``M`` per second of 64 kB garbage, from
``--sources`` source ports in turn, for at most ``S`` seconds (and at most ``S * (N + M)``
datagrams per port). It stops by itself, or at SIGTERM/SIGINT, and prints one JSON line: what
it sent and the rates it achieved (on a loaded 2-core machine the flooder may fall short of the
asked rate; the achieved one is what the vehicle withstood).
"""
from __future__ import annotations

import argparse
import json
import random
import signal
import socket
import sys
import time

from pymavlink.dialects.v20 import common as mavlink

BIG_BYTES = 65000
TICK_S = 0.002


def garbage_pool(seed: int, count: int = 512) -> list[bytes]:
    """Seeded small datagrams of the kinds the module doc lists."""
    rng = random.Random(seed)
    mav = mavlink.MAVLink(None, srcSystem=77, srcComponent=190)
    hb = mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(mav)
    cmd = mavlink.MAVLink_command_long_message(0, 0, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(mav)
    pool = []
    for k in range(count):
        kind = k % 4
        if kind == 0:
            data = rng.randbytes(rng.randrange(1, 1400))
        elif kind == 1:
            data = bytes([0xFD]) + rng.randbytes(rng.randrange(1, 300))
        elif kind == 2:
            frame = bytearray(rng.choice((hb, cmd)))
            frame[-1] ^= 0xFF  # a broken CRC: parsed, refused
            data = bytes(frame) * rng.randrange(1, 4)
        else:
            data = rng.choice((hb, cmd))[:rng.randrange(1, 12)]  # cut short
        pool.append(data)
    return pool


def flood(ports: list[int], rate_hz: float, big_rate_hz: float, seconds: float, seed: int, sources: int,
          host: str = "127.0.0.1") -> dict:
    small = garbage_pool(seed)
    rng = random.Random(seed + 1)
    big = [rng.randbytes(BIG_BYTES) for _ in range(4)]
    socks = []
    for _ in range(sources):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind((host, 0))
        s.setblocking(False)
        socks.append(s)
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    sent = dropped = big_sent = 0
    max_small = int(seconds * rate_hz) * len(ports)
    max_big = int(seconds * big_rate_hz) * len(ports)
    t0 = time.monotonic()
    k = 0
    try:
        while not stop:
            now = time.monotonic()
            elapsed = now - t0
            if elapsed >= seconds:
                break
            due_small = min(max_small, int(elapsed * rate_hz) * len(ports))
            due_big = min(max_big, int(elapsed * big_rate_hz) * len(ports))
            while sent + dropped < due_small:
                data = small[k % len(small)]
                sock = socks[k % sources]
                port = ports[k % len(ports)]
                k += 1
                try:
                    sock.sendto(data, (host, port))
                    sent += 1
                except OSError:  # the socket buffer is full: a datagram the flood did not send
                    dropped += 1
            while big_sent < due_big:
                try:
                    socks[big_sent % sources].sendto(big[big_sent % 4], (host, ports[big_sent % len(ports)]))
                except OSError:
                    pass
                big_sent += 1
            time.sleep(TICK_S)
    finally:
        for s in socks:
            s.close()
    wall = max(time.monotonic() - t0, 1e-9)
    return {"ports": ports, "seconds": round(wall, 2), "asked_small_per_s_per_port": rate_hz,
            "asked_big_per_s_per_port": big_rate_hz, "small_sent": sent, "small_not_sent": dropped,
            "big_sent": big_sent,
            "achieved_small_per_s_per_port": round(sent / wall / len(ports), 1),
            "achieved_big_per_s_per_port": round(big_sent / wall / len(ports), 1),
            "sources": sources}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m mavreact.bench.flooder", description=__doc__.splitlines()[0])
    p.add_argument("--port", type=int, action="append", required=True, help="UDP port on 127.0.0.1 (repeatable)")
    p.add_argument("--rate", type=float, default=10000.0, help="small garbage datagrams per second per port")
    p.add_argument("--big-rate", type=float, default=300.0, help="64 kB datagrams per second per port")
    p.add_argument("--seconds", type=float, default=60.0, help="stop after this many seconds (default 60)")
    p.add_argument("--seed", type=int, default=11)
    p.add_argument("--sources", type=int, default=64, help="source ports sent from in turn (default 64)")
    a = p.parse_args(argv)
    if not (a.rate >= 0 and a.big_rate >= 0 and 0 < a.seconds <= 3600 and 1 <= a.sources <= 4096):
        print("flooder: --rate/--big-rate >= 0, --seconds in (0, 3600], --sources in [1, 4096]", file=sys.stderr)
        return 2
    print(json.dumps(flood(a.port, a.rate, a.big_rate, a.seconds, a.seed, a.sources)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
