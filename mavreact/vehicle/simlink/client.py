"""The sim link, controller side: a TCP client of the simulator (PX4's simulator MAVLink API).

It connects (retrying every ``RETRY_S`` of wall time until the simulator is there, and again
after a disconnect), parses what the simulator sends and answers each ``HIL_STATE_QUATERNION``
with ``HIL_ACTUATOR_CONTROLS`` echoing its ``time_usec`` (lockstep): ``controls[0..3]`` the
normalised motor commands in [0, 1], ``mode`` with the armed flag, ``flags`` bit 0 lockstep.
Both directions go through the sim link's lean codec (``sitl.wire``): the lockstep loop pays
for every microsecond, and pymavlink's generic parser costs more than the control law.
"""
from __future__ import annotations

import errno
import socket
import time

from mavreact.protocol.modes import MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, MAV_MODE_FLAG_SAFETY_ARMED
from sitl.wire import Encoder, StateReader, encode_command_long, encode_param_set

RETRY_S = 0.25
FLAG_LOCKSTEP = 1
MODE_DISARMED = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
MODE_ARMED = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | MAV_MODE_FLAG_SAFETY_ARMED


class SimLink:
    def __init__(self, host: str, port: int, sysid: int, compid: int = 1, clock=time.monotonic) -> None:
        self.addr = (host, port)
        self.clock = clock
        self.sock: socket.socket | None = None
        self.connected = False
        self._connecting = False
        self._next_try = 0.0
        self.encoder = Encoder(sysid, compid)
        self.parser: StateReader | None = None
        self.last_rx_wall = None  # wall time of the last state
        self.bad_frames = 0
        self.connects = 0
        # the carrier rule (``simlink.carrier``): while a group carries this vehicle's controls on
        # another connection, they are appended here and go out in the group's one ``sendall``
        self.held: list | None = None
        self.changes = 0  # bumped whenever the socket or its connecting state changes (a group's wait list)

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
        self.changes += 1
        self._connecting = rc != 0
        if rc == 0:
            self._on_connected()
        return True

    def finish_connect(self) -> None:
        """The socket became writable while connecting: connected, or failed."""
        err = self.sock.getsockopt(socket.SOL_SOCKET, socket.SO_ERROR)
        self._connecting = False
        self.changes += 1
        if err:
            self._drop()
        else:
            self._on_connected()

    def _on_connected(self) -> None:
        self.connected = True
        self.connects += 1
        self.parser = StateReader()
        self.last_rx_wall = self.clock()

    def _drop(self) -> None:
        if self.sock is not None:
            self.sock.close()
        self.changes += 1
        self.sock = None
        self.connected = False
        self._connecting = False
        self._next_try = self.clock() + RETRY_S

    def close(self) -> None:
        if self.sock is not None:
            self.sock.close()
        self.changes += 1
        self.sock = None
        self.connected = False

    # --------------------------------------------------------------- traffic
    def receive(self, data: bytes | None = None) -> tuple[list, bool]:
        """Read what is there (or take ``data``, bytes already read from the socket). Returns
        (messages, lost): lost is True when the connection closed. The messages are
        ``sitl.wire.HilSensor`` / ``HilGps`` / ``Odometry`` / ``HilStateQuaternion`` (pymavlink's
        field names), and the simulator's ``CommandAck`` / ``StatusText``, in arrival order."""
        if data is None:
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
        parser = self.parser
        skipped = parser.skipped_bytes
        msgs = parser.feed(data)
        if parser.skipped_bytes != skipped:  # garbage or a corrupted frame in this read
            self.bad_frames += 1
        return msgs, False

    def send_command(self, command: int, params) -> bool:
        """A ``COMMAND_LONG`` to the simulator (a motor failure to inject: only the plant can);
        False when the sim link is down. The simulator answers with COMMAND_ACK and STATUSTEXT."""
        return self._send_frame(encode_command_long(self.encoder, command, params))

    def send_param(self, name: str, value: float) -> bool:
        """A ``PARAM_SET`` of one of the simulator's parameters (``SIM_WIND_*``); False when the
        sim link is down."""
        return self._send_frame(encode_param_set(self.encoder, name, value))

    def _send_frame(self, frame: bytes) -> bool:
        if not self.connected or self.sock is None:
            return False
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
            return False
        return True

    def send_controls(self, time_usec: int, motors: tuple, armed: bool, aux: tuple | None = None) -> None:
        """``HIL_ACTUATOR_CONTROLS`` answering the state stamped ``time_usec``; ``aux``: the
        auxiliary outputs' controls[4..15] (``payload.actuators``), None when all at rest."""
        mode = MODE_ARMED if armed else MODE_DISARMED
        if aux is None:
            frame = self.encoder.hil_actuator_controls(time_usec, motors[0], motors[1], motors[2], motors[3],
                                                       mode, FLAG_LOCKSTEP)
        else:
            frame = self.encoder.hil_actuator_controls_all(time_usec, tuple(motors) + tuple(aux), mode, FLAG_LOCKSTEP)
        if self.held is not None:
            self.held.append(frame)
        else:
            self._send_frame(frame)

    def send_frames(self, frames: bytes) -> bool:
        """Frames already encoded (a group's controls, a probe) in one ``sendall``; False when the
        link is down."""
        return self._send_frame(frames)
