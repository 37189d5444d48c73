"""Helpers shared by the zenoh bus integration tests: start a real router process, wait
for a line in a process's log, encode MAVLink frames as a vehicle or ground station would."""
from __future__ import annotations

import socket
import subprocess
import time

from pymavlink.dialects.v20 import common as mavlink2

from mavreact.bus.discovery import DiscoveryIncomplete, list_vehicles

READY = "zenoh router listening on"


def free_tcp_port() -> int:
    """A loopback TCP port nobody listens on right now (never 7447)."""
    while True:
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        s.close()
        if port != 7447:
            return port


def wait_for_log(processes, proc: subprocess.Popen, text: str, timeout_s: float = 15.0) -> str:
    """Wait until ``text`` appears in ``proc``'s log; fail with the log if it exits or times out."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        log = processes.log(proc)
        if text in log:
            return log
        if proc.poll() is not None:
            raise AssertionError(f"process exited ({proc.returncode}) before printing {text!r}:\n{log}")
        time.sleep(0.05)
    raise AssertionError(f"{text!r} not printed within {timeout_s} s:\n{processes.log(proc)}")


def start_router(processes, *args: str, port: int | None = None, cwd=None,
                 scheme: str = "tcp") -> tuple[str, subprocess.Popen]:
    """Start ``mavreact router`` listening on a free loopback TCP port (``scheme`` tcp or tls);
    returns (endpoint, process)."""
    port = port or free_tcp_port()
    endpoint = f"{scheme}/127.0.0.1:{port}"
    kw = {"cwd": cwd} if cwd else {}
    proc = processes.mavreact("router", "--listen", endpoint, *args, **kw)
    wait_for_log(processes, proc, READY)
    return endpoint, proc


def encoder(sysid: int, compid: int) -> mavlink2.MAVLink:
    """A MAVLink 2 encoder that only packs (``msg.pack(encoder)`` gives the frame bytes)."""
    return mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)


def heartbeat_frame(mav: mavlink2.MAVLink) -> bytes:
    """A PX4 quadrotor HEARTBEAT frame as the vehicle sends it."""
    msg = mavlink2.MAVLink_heartbeat_message(mavlink2.MAV_TYPE_QUADROTOR, mavlink2.MAV_AUTOPILOT_PX4,
                                             mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 0,
                                             mavlink2.MAV_STATE_STANDBY, 3)
    return bytes(msg.pack(mav))


def parse_frames(frames: list[bytes]) -> list:
    """Decode frames with a fresh MAVLink 2 parser (CRC checked); BAD_DATA kept out."""
    parser = mavlink2.MAVLink(None)
    out = []
    for frame in frames:
        out.extend(m for m in parser.parse_buffer(frame) or [] if m.get_type() != "BAD_DATA")
    return out


def wait_until(predicate, timeout_s: float = 15.0, step_s: float = 0.02, what=None):
    """Poll ``predicate()`` until it returns something truthy; returns it, or fails, saying
    ``what`` (a string, or a callable giving one at the failure: what was seen). The wall
    limit is for a loaded machine (zenoh's router-to-router links and liveliness take a few
    seconds there, against well under one alone)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(step_s)
    said = what() if callable(what) else what
    raise AssertionError(f"{said or 'condition'} not met within {timeout_s} s")


def answered_list(session, timeout_s: float = 15.0) -> list[int]:
    """``list_vehicles``' complete answer, asking again while a loaded router's answer comes
    back incomplete (:class:`DiscoveryIncomplete`); fails if none is complete in ``timeout_s``."""
    def ask():
        try:
            return (list_vehicles(session),)
        except DiscoveryIncomplete:
            return None
    return wait_until(ask, timeout_s)[0]
