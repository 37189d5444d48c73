"""Helpers for tests that fly a real ``mavreact sitl`` + ``mavreact controller`` pair over
loopback and talk to the controller with pymavlink, as a ground station does."""
from __future__ import annotations

import math
import time

from pymavlink import mavutil

GCS_HEARTBEAT_S = 0.5


def sysid_of(instance: int) -> int:
    return 1 + instance % 255


def start_pair(processes, instance: int, sitl_args=(), controller_args=(), gcs_peer: int | None = None):
    """Start sitl (--speed max) and the controller of ``instance``; the GCS link listens on
    127.0.0.1:18570+i and sends to ``gcs_peer`` (none by default: tests never touch 14550)."""
    sim = processes.mavreact("sitl", "--instance", str(instance), "--speed", "max", *sitl_args)
    gcs = f"127.0.0.1:{18570 + instance}" + (f",127.0.0.1:{gcs_peer}" if gcs_peer else "")
    ctl = processes.mavreact("controller", "--instance", str(instance), "--gcs", gcs, "--api", "none",
                             *controller_args)
    return sim, ctl


class Client:
    """A pymavlink ground station sending to the vehicle's GCS port (``udpout``)."""

    def __init__(self, instance: int, port: int | None = None, source_system: int = 245) -> None:
        self.instance = instance
        self.sysid = sysid_of(instance)
        self.conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port or 18570 + instance}",
                                               source_system=source_system, source_component=190)
        self.conn.target_system = self.sysid
        self.conn.target_component = 1
        self.last = {}
        self.log: list = []
        self._next_hb = 0.0

    @property
    def mav(self):
        return self.conn.mav

    def pump(self, timeout: float = 0.05):
        """Send our heartbeat when due; return the next message from the vehicle (or None)."""
        now = time.monotonic()
        if now >= self._next_hb:
            self.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            self._next_hb = now + GCS_HEARTBEAT_S
        msg = self.conn.recv_match(blocking=True, timeout=timeout)
        if msg is None or msg.get_type() == "BAD_DATA" or msg.get_srcSystem() != self.sysid:
            return None
        self._keep(msg)
        return msg

    def _keep(self, msg) -> None:
        """The latest message of each type; a HEARTBEAT only from the autopilot (the vehicle's
        camera component beats too, and its heartbeat says nothing of mode or arming)."""
        if msg.get_type() != "HEARTBEAT" or msg.get_srcComponent() == 1:
            self.last[msg.get_type()] = msg
        self.log.append(msg)

    def drain(self, limit: int = 5000) -> None:
        """Read what is queued. A client that has not read for a while has a full socket
        buffer (a few hundred telemetry datagrams on loopback), and the answer to its next
        request would be dropped by the kernel while it catches up."""
        for _ in range(limit):
            msg = self.conn.recv_match(blocking=False)
            if msg is None:
                return
            if msg.get_type() != "BAD_DATA" and msg.get_srcSystem() == self.sysid:
                self._keep(msg)

    def wait(self, pred, timeout: float, what: str):
        """Pump until ``pred(msg)`` is true for a message; returns it or fails naming ``what``."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            msg = self.pump()
            if msg is not None and pred(msg):
                return msg
        raise AssertionError(f"timed out after {timeout} s waiting for {what}")

    def wait_type(self, name: str, timeout: float = 10.0, pred=lambda m: True, component: int | None = None):
        """The next ``name`` message with ``pred`` from ``component`` (any if None); a HEARTBEAT
        by default only from the autopilot (compid 1: the camera component's heartbeat says
        nothing of mode or arming)."""
        if component is None and name == "HEARTBEAT":
            component = 1
        return self.wait(lambda m: m.get_type() == name and (component is None or m.get_srcComponent() == component)
                         and pred(m), timeout, name)

    def since(self, start: int, name: str, timeout: float = 5.0, pred=lambda m: True):
        """A ``name`` message received after ``self.log[start]`` (already, or waited for)."""
        for m in self.log[start:]:
            if m.get_type() == name and pred(m):
                return m
        return self.wait_type(name, timeout, pred)

    def connect(self, timeout: float = 20.0):
        return self.wait_type("HEARTBEAT", timeout)

    def command(self, command: int, *params, timeout: float = 5.0) -> int:
        p = list(params) + [0.0] * (7 - len(params))
        self.drain()
        self.mav.command_long_send(self.sysid, 1, command, 0, *p)
        ack = self.wait_type("COMMAND_ACK", timeout, lambda m: m.command == command)
        return ack.result

    def command_int(self, command: int, frame: int, p1=0.0, p2=0.0, p3=0.0, p4=0.0, x=0, y=0, z=0.0,
                    timeout: float = 5.0) -> int:
        self.drain()
        self.mav.command_int_send(self.sysid, 1, frame, command, 0, 0, p1, p2, p3, p4, x, y, z)
        return self.wait_type("COMMAND_ACK", timeout, lambda m: m.command == command).result

    def mode(self) -> str:
        hb = self.last.get("HEARTBEAT")
        return mavutil.mode_string_v10(hb) if hb is not None else "?"

    def armed(self) -> bool:
        hb = self.last.get("HEARTBEAT")
        return bool(hb is not None and hb.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED)

    def set_mode(self, name: str) -> int:
        base, main, sub = mavutil.px4_map[name]
        return self.command(mavutil.mavlink.MAV_CMD_DO_SET_MODE, base, main, sub)

    def set_param(self, name: str, value: float, param_type: int | None = None):
        """PARAM_SET with the declared type (INT32 byte-wise) unless ``param_type`` is given;
        the PARAM_VALUE answer, its ``param_value`` decoded."""
        from mavreact.protocol.param_wire import MAV_PARAM_TYPE_REAL32, decode_wire_value, encode_wire_value
        from mavreact.vehicle.services.params import SPECS
        if param_type is None:
            spec = next((s for s in SPECS if s.name == name), None)
            param_type = spec.param_type if spec is not None else MAV_PARAM_TYPE_REAL32
        self.drain()
        self.mav.param_set_send(self.sysid, 1, name.encode(), encode_wire_value(value, param_type), param_type)
        m = self.wait_type("PARAM_VALUE", 5.0, lambda m: m.param_id == name)
        m.param_value = decode_wire_value(m.param_value, m.param_type)
        return m

    def close(self) -> None:
        self.conn.close()


def upload_items(c: Client, items) -> int:
    """Upload ``items`` (MissionItem) by the mission protocol; the vehicle's MISSION_ACK type.
    Only answers addressed to this client count (other clients may share the GCS link)."""
    from mavreact.mission.wire import item_to_message

    me = c.conn.mav.srcSystem
    c.drain()
    c.mav.mission_count_send(c.sysid, 1, len(items), 0)
    while True:
        m = c.wait(lambda m: m.get_type() in ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK")
                   and m.target_system == me, 10, "upload")
        if m.get_type() == "MISSION_ACK":
            return m.type
        c.mav.send(item_to_message(items[m.seq], c.sysid, 1))


def download_items(c: Client) -> list:
    """The vehicle's mission as MISSION_ITEM_INT messages, in order."""
    c.drain()
    c.mav.mission_request_list_send(c.sysid, 1, 0)
    count = c.wait_type("MISSION_COUNT", 5).count
    got = []
    for seq in range(count):
        c.mav.mission_request_int_send(c.sysid, 1, seq, 0)
        got.append(c.wait_type("MISSION_ITEM_INT", 5, lambda m, s=seq: m.seq == s))
    c.mav.mission_ack_send(c.sysid, 1, 0, 0)
    return got


def euler_of(q) -> tuple:
    """Roll, pitch, yaw of a body->NED quaternion, written independently of sitl.quaternion:
    from the rotation matrix R = [[...]] entries."""
    w, x, y, z = q
    r20 = 2 * (x * z - w * y)
    r21 = 2 * (y * z + w * x)
    r22 = 1 - 2 * (x * x + y * y)
    r10 = 2 * (x * y + w * z)
    r00 = 1 - 2 * (y * y + z * z)
    return math.atan2(r21, r22), -math.asin(max(-1.0, min(1.0, r20))), math.atan2(r10, r00)


def standby_vehicle(tmp_path_factory, name: str):
    """The body of a module fixture: one sitl + controller pair, a connected ``Client`` once the
    vehicle says STANDBY (yielded), the pair stopped at the end."""
    from conftest import Processes, allocate_instance
    procs = Processes(tmp_path_factory.mktemp(name))
    i = allocate_instance()
    start_pair(procs, i)
    c = Client(i)
    try:
        c.connect()
        c.wait_type("HEARTBEAT", 10, lambda m: m.system_status == mavutil.mavlink.MAV_STATE_STANDBY)
        yield c
    finally:
        c.close()
        procs.stop_all()

