"""A CPU hog for ``mavreact bench flood --compare``: the flooder's CPU cost without its datagrams.

``python -m mavreact.bench.hog --percent P --seconds S`` spins for ``P`` % of every 10 ms slice
and sleeps the rest, for at most ``S`` seconds (or until SIGTERM/SIGINT), then prints one JSON
line with the CPU share it achieved. An unflooded flight beside it separates the flood's cost in
the controller (parsing, reading, waking) from plain contention for the machine's cores.
"""
from __future__ import annotations

import argparse
import json
import signal
import sys
import time

SLICE_S = 0.01


def hog(percent: float, seconds: float) -> dict:
    stop: list[int] = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    busy_s = SLICE_S * percent / 100.0
    t0 = time.monotonic()
    c0 = time.process_time()
    while not stop and time.monotonic() - t0 < seconds:
        start = time.monotonic()
        while time.monotonic() - start < busy_s:
            pass
        rest = SLICE_S - (time.monotonic() - start)
        if rest > 0:
            time.sleep(rest)
    wall = max(time.monotonic() - t0, 1e-9)
    return {"asked_pct": percent, "seconds": round(wall, 2),
            "achieved_pct": round(100.0 * (time.process_time() - c0) / wall, 1)}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m mavreact.bench.hog", description=__doc__.splitlines()[0])
    p.add_argument("--percent", type=float, required=True, help="share of one core to burn, 0-100")
    p.add_argument("--seconds", type=float, default=60.0, help="stop after this many seconds (default 60)")
    a = p.parse_args(argv)
    if not (0.0 <= a.percent <= 100.0 and 0.0 < a.seconds <= 3600.0):
        print("hog: --percent in [0, 100], --seconds in (0, 3600]", file=sys.stderr)
        return 2
    print(json.dumps(hog(a.percent, a.seconds)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
