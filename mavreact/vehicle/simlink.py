"""The sim link, controller side: a TCP client of the simulator (PX4's simulator MAVLink API).

It connects (retrying every ``RETRY_S`` of wall time until the simulator is there, and again
after a disconnect), parses what the simulator sends and answers each ``HIL_STATE_QUATERNION``
with ``HIL_ACTUATOR_CONTROLS`` echoing its ``time_usec`` (lockstep): ``controls[0..3]`` the
normalised motor commands in [0, 1], ``mode`` with the armed flag, ``flags`` bit 0 lockstep.
"""
from __future__ import annotations

import errno
import socket
import time

from pymavlink.dialects.v20 import common as mavlink

from .modes import MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, MAV_MODE_FLAG_SAFETY_ARMED

RETRY_S = 0.25
FLAG_LOCKSTEP = 1
_ZEROS12 = [0.0] * 12


class SimLink:
    def __init__(self, host: str, port: int, sysid: int, compid: int = 1, clock=time.monotonic) -> None:
        self.addr = (host, port)
        self.clock = clock
        self.sock: socket.socket | None = None
        self.connected = False
        self._connecting = False
        self._next_try = 0.0
        self.encoder = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.parser = None
        self.last_rx_wall = None  # wall time of the last state
        self.bad_frames = 0
        self.connects = 0

    # --------------------------------------------------------------- connection
    def fileno(self) -> int | None:
        return self.sock.fileno() if self.sock is not None else None

    def want_write(self) -> bool:
        return self._connecting

    def poll_connect(self) -> bool:
        """Start a connection attempt if due. Returns True when a new attempt was started."""
        if self.sock is not None or self.clock() < self._next_try:
            return False
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        s.setblocking(False)
        rc = s.connect_ex(self.addr)
        if rc not in (0, errno.EINPROGRESS, errno.EWOULDBLOCK):
            s.close()
            self._next_try = self.clock() + RETRY_S
            return False
        self.sock = s
        self._connecting = rc != 0
        if rc == 0:
            self._on_connected()
        return True

    def finish_connect(self) -> None:
        """The socket became writable while connecting: connected, or failed."""
        err = self.sock.getsockopt(socket.SOL_SOCKET, socket.SO_ERROR)
        self._connecting = False
        if err:
            self._drop()
        else:
            self._on_connected()

    def _on_connected(self) -> None:
        self.connected = True
        self.connects += 1
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True
        self.last_rx_wall = self.clock()

    def _drop(self) -> None:
        if self.sock is not None:
            self.sock.close()
        self.sock = None
        self.connected = False
        self._connecting = False
        self._next_try = self.clock() + RETRY_S

    def close(self) -> None:
        if self.sock is not None:
            self.sock.close()
        self.sock = None
        self.connected = False

    # --------------------------------------------------------------- traffic
    def receive(self) -> tuple[list, bool]:
        """Read what is there. Returns (messages, lost): lost is True when the connection closed."""
        try:
            data = self.sock.recv(65536)
        except (BlockingIOError, InterruptedError):
            return [], False
        except OSError:
            self._drop()
            return [], True
        if not data:
            self._drop()
            return [], True
        try:
            msgs = self.parser.parse_buffer(data) or []
        except Exception:
            self.bad_frames += 1
            self.parser = mavlink.MAVLink(None)
            self.parser.robust_parsing = True
            return [], False
        good = []
        for m in msgs:
            if m.get_type() == "BAD_DATA":
                self.bad_frames += 1
            else:
                good.append(m)
        return good, False

    def send_controls(self, time_usec: int, motors: tuple, armed: bool) -> None:
        """``HIL_ACTUATOR_CONTROLS`` answering the state stamped ``time_usec``."""
        mode = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
        controls = [float(motors[0]), float(motors[1]), float(motors[2]), float(motors[3])] + _ZEROS12
        frame = self.encoder.hil_actuator_controls_encode(time_usec, controls, mode, FLAG_LOCKSTEP).pack(self.encoder)
        try:
            self.sock.sendall(frame)
        except (BlockingIOError, InterruptedError):
            self.sock.setblocking(True)
            try:
                self.sock.sendall(frame)
            finally:
                self.sock.setblocking(False)
        except OSError:
            self._drop()
