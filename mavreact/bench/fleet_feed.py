"""A simulated fleet on the bus for measuring its ground side alone (``bench dashboard --bus``).

``python -m mavreact.bench.fleet_feed --zenoh ENDPOINT --vehicles N [--profile fleet|normal]
[--no-batch] [--seconds S]``: N vehicles (sysids 1..N) on one zenoh session, each with its
liveliness token, publishing what a controller's bus link publishes: the streams of the
profile at their rates (``streams.Scheduler``, 50 Hz ticks), each frame a real MAVLink 2 frame
of the message with plausible values (a vehicle hovering at its spawn point), batched per tick
as the vehicle's bus link batches them (``--no-batch``: one put per frame, as before batching).
Streams without a stand-in here (the IMU's, terrain, ...) are left out. Prints one ready line.
"""
from __future__ import annotations

import argparse
import math
import signal
import sys
import time

from pymavlink.dialects.v20 import common as mavlink

TICK_S = 0.02


def _messages(sysid: int, t_s: float) -> dict:
    """Builders of stand-in messages of vehicle ``sysid`` at wall time ``t_s``."""
    ms = int(t_s * 1000) & 0xFFFFFFFF
    east = 3.0 * (sysid - 1)
    yaw = 0.1 * math.sin(t_s)
    return {
        "HEARTBEAT": lambda: mavlink.MAVLink_heartbeat_message(2, 12, 0x81 | 0x40, 0x04030000, 4, 3),
        "SYS_STATUS": lambda: mavlink.MAVLink_sys_status_message(
            0x3FFFFF, 0x3FFFFF, 0x3FFFFF, 0, 16000, 1000, 90, 0, 0, 0, 0, 0, 0, 0, 0, 0),
        "EXTENDED_SYS_STATE": lambda: mavlink.MAVLink_extended_sys_state_message(0, 2),
        "ATTITUDE": lambda: mavlink.MAVLink_attitude_message(ms, 0.01, -0.01, yaw, 0.0, 0.0, 0.0),
        "ATTITUDE_QUATERNION": lambda: mavlink.MAVLink_attitude_quaternion_message(
            ms, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, [0.0] * 4),
        "LOCAL_POSITION_NED": lambda: mavlink.MAVLink_local_position_ned_message(ms, 1.0, east, -2.0, 0, 0, 0),
        "GLOBAL_POSITION_INT": lambda: mavlink.MAVLink_global_position_int_message(
            ms, 473977420, 85455940 + int(east * 130), 490000, 2000, 0, 0, 0, 0),
        "HOME_POSITION": lambda: mavlink.MAVLink_home_position_message(
            473977420, 85455940, 488000, 0.0, east, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, 0),
        "MISSION_CURRENT": lambda: mavlink.MAVLink_mission_current_message(0, 0, 0, 0),
        "FENCE_STATUS": lambda: mavlink.MAVLink_fence_status_message(0, 0, 0, 0, 0),
        "SERVO_OUTPUT_RAW": lambda: mavlink.MAVLink_servo_output_raw_message(
            ms * 1000 & 0xFFFFFFFF, 0, 1500, 1500, 1500, 1500, 0, 0, 0, 0),
        "NAMED_VALUE_FLOAT": lambda: [mavlink.MAVLink_named_value_float_message(ms, name, 1.0)
                                      for name in (b"RCT_T", b"RCT_TX", b"RCT_TY", b"RCT_TZ", b"RCT_ERR")],
        "POSITION_TARGET_LOCAL_NED": lambda: mavlink.MAVLink_position_target_local_ned_message(
            ms, 1, 0b110000000000, 1.0, east, -2.0, 0, 0, 0, 0, 0, 0, 0, 0),
        "NAV_CONTROLLER_OUTPUT": lambda: mavlink.MAVLink_nav_controller_output_message(0, 0, 0, 0, 0, 0, 0, 0),
        "VFR_HUD": lambda: mavlink.MAVLink_vfr_hud_message(0, 0, 0, 50, 490.0, 0),
        "GPS_RAW_INT": lambda: mavlink.MAVLink_gps_raw_int_message(
            ms * 1000, 3, 473977420, 85455940, 490000, 100, 100, 0, 0, 12),
    }


def run(endpoint: str, vehicles: int, profile: str, batch: bool, seconds: float | None) -> int:
    from mavreact.bus.session import Mode, close_quietly, open_session
    from mavreact.bus.vehicle_bus import VehicleBus
    from mavreact.vehicle.link.streams import Scheduler

    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    session = open_session(Mode.CLIENT, connect=[endpoint])
    buses = [VehicleBus(session, sysid=s) for s in range(1, vehicles + 1)]
    encoders = [mavlink.MAVLink(None, srcSystem=s, srcComponent=1) for s in range(1, vehicles + 1)]
    schedules = [Scheduler.for_profile(profile) for _ in buses]
    print(f"fleet feed: {vehicles} vehicles, profile {profile}, {'batched' if batch else 'one put per frame'}",
          flush=True)
    end = None if seconds is None else time.monotonic() + seconds
    try:
        while not stop and (end is None or time.monotonic() < end):
            now = time.monotonic()
            for k, (bus, enc, sched) in enumerate(zip(buses, encoders, schedules)):
                due = sched.due(now)
                if not due:
                    continue
                builders = _messages(k + 1, now)
                if batch:
                    bus.hold()
                for name in due:
                    build = builders.get(name)
                    if build is None:
                        continue
                    msg = build()
                    for m in msg if isinstance(msg, list) else (msg,):
                        frame = m.pack(enc)
                        enc.seq = (enc.seq + 1) % 256
                        bus.publish(m.get_type(), frame)
                if batch:
                    bus.flush()
            time.sleep(max(0.0, TICK_S - (time.monotonic() - now)))
    finally:
        for bus in buses:
            bus.close()
        close_quietly(session)
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m mavreact.bench.fleet_feed")
    p.add_argument("--zenoh", required=True, metavar="ENDPOINT")
    p.add_argument("--vehicles", type=int, default=10)
    p.add_argument("--profile", choices=("fleet", "normal"), default="fleet")
    p.add_argument("--no-batch", action="store_true")
    p.add_argument("--seconds", type=float)
    a = p.parse_args(argv)
    return run(a.zenoh, a.vehicles, a.profile, not a.no_batch, a.seconds)


if __name__ == "__main__":
    sys.exit(main())
