"""The simulator's published contract: where a controller finds simulator instance ``i``.

This is what a simulator ships as its client API (PX4's SITL documents the same numbers): a
controller or a tool imports these instead of writing the numbers again.

- The simulator of instance ``i`` listens on TCP ``127.0.0.1:4560+i`` (PX4's simulator MAVLink
  API port, one per instance).
- Its MAVLink system id is ``1 + i % 255``: ``1 + i`` for instances 0..254; a sysid is one byte,
  so higher instances (test runs use 200..2000) wrap.

Part of sitl's client API (``sitl.CLIENT_API``).
"""
from __future__ import annotations

SIM_HOST = "127.0.0.1"
SIM_PORT_BASE = 4560  # TCP, PX4's simulator MAVLink API
MAX_INSTANCE = 65535 - SIM_PORT_BASE  # the highest instance whose simulator port exists
MAV_AUTOPILOT_INVALID = 8  # pymavlink's mavlink.MAV_AUTOPILOT_INVALID: not an autopilot (ground stations, the simulator)


def sim_port(instance: int) -> int:
    """TCP port of simulator instance ``instance``: ``4560 + instance``."""
    return SIM_PORT_BASE + instance


def vehicle_sysid(instance: int) -> int:
    """MAVLink system id of vehicle ``instance``: ``1 + instance % 255`` (never 0, the broadcast id)."""
    return 1 + instance % 255
