"""The ports and ids every mavreact process agrees on (the contract of docs/architecture.md), in one place.

Vehicle instance ``i`` (the simulator's part comes from :mod:`sitl.contract`):

- simulator: TCP ``127.0.0.1:4560+i``; MAVLink sysid ``1 + i % 255``;
- ground link (QGroundControl, MAVProxy, mavreact's tools): the controller listens on UDP
  ``18570+i`` and sends to UDP ``14550`` (QGroundControl's port), as PX4 SITL does;
- offboard API link (MAVSDK): listens on UDP ``14580+i`` and sends to UDP ``14540+i``;
- the zenoh router: ``tcp/127.0.0.1:7447``.

Ground stations speak as sysid 255 (``GCS_SYSID``) with ``MAV_TYPE_GCS`` heartbeats. This
module imports no pymavlink (the CLI and the dashboard import it early); the MAVLink values
below equal pymavlink's (``tests/unit/test_contract.py`` checks).
"""
from __future__ import annotations

from typing import Any

from sitl.contract import MAV_AUTOPILOT_INVALID, MAX_INSTANCE, SIM_HOST, SIM_PORT_BASE, sim_port, vehicle_sysid

__all__ = [
    "API_PEER_BASE", "API_PORT_BASE", "DEFAULT_GCS_URL", "DEFAULT_ZENOH_ENDPOINT", "GCS_COMPID", "GCS_PEER_PORT",
    "GCS_PORT_BASE", "GCS_SYSID", "LOCALHOST", "MAV_AUTOPILOT_INVALID", "MAV_TYPE_GCS", "MAX_INSTANCE",
    "SIM_HOST", "SIM_PORT_BASE", "ZENOH_PORT", "api_peer_port", "api_port", "gcs_port", "gcs_url",
    "is_vehicle_heartbeat", "sim_port", "vehicle_sysid",
]

LOCALHOST = "127.0.0.1"
GCS_PORT_BASE = 18570  # UDP, the controller listens on GCS_PORT_BASE + i
GCS_PEER_PORT = 14550  # UDP, where the controller sends ground telemetry (QGroundControl listens here)
API_PORT_BASE = 14580  # UDP, the controller's offboard API link listens on API_PORT_BASE + i
API_PEER_BASE = 14540  # UDP, the API link sends to API_PEER_BASE + i (MAVSDK's udpin://:14540)
ZENOH_PORT = 7447  # TCP, zenoh's default router port
DEFAULT_ZENOH_ENDPOINT = f"tcp/{LOCALHOST}:{ZENOH_PORT}"

GCS_SYSID = 255  # the system id ground stations use (QGroundControl, MAVProxy)
GCS_COMPID = 190  # MAV_COMP_ID_MISSIONPLANNER, as ground stations use
MAV_TYPE_GCS = 6  # pymavlink's mavlink.MAV_TYPE_GCS


def gcs_port(instance: int) -> int:
    """UDP port the controller of ``instance`` listens on for ground stations: ``18570 + instance``."""
    return GCS_PORT_BASE + instance


def api_port(instance: int) -> int:
    """UDP port the controller of ``instance`` listens on for the offboard API: ``14580 + instance``."""
    return API_PORT_BASE + instance


def api_peer_port(instance: int) -> int:
    """UDP port the controller of ``instance`` sends its API link to: ``14540 + instance``."""
    return API_PEER_BASE + instance


def gcs_url(instance: int = 0, host: str = LOCALHOST) -> str:
    """pymavlink URL of the ground link of ``instance``: ``udpout:127.0.0.1:18570+instance``."""
    return f"udpout:{host}:{gcs_port(instance)}"


DEFAULT_GCS_URL = gcs_url(0)


def is_vehicle_heartbeat(msg: Any) -> bool:
    """A HEARTBEAT from an autopilot (not from a ground station, nor from a non-autopilot component)."""
    return msg.type != MAV_TYPE_GCS and msg.autopilot != MAV_AUTOPILOT_INVALID
