"""Is anyone listening at a UDP link's default peer? ICMP port unreachable says nobody is.

PX4 streams to its default remote whether or not anything listens there. In a fleet most
vehicles' GCS and API default peers are closed ports, and building and sending the normal
profile's ~290 frames a second to nobody costs about 1.3 % of a core per link
(``docs/performance.md``, "Telemetry to nobody"). A closed UDP port answers a datagram with ICMP
port unreachable; a bound socket never does, even one that only listens (QGroundControl waiting
on 14550, a logger that never sends). So the link turns ``IP_RECVERR`` on (Linux, ip(7)) and
reads those answers from its socket's error queue (``recvmsg(..., MSG_ERRQUEUE)``: a
``sock_extended_err`` in the ancillary data, and in ``msg_name`` the destination of the refused
datagram). A default peer that refused is *absent*: it gets only the HEARTBEAT, about once a
second (the probe), so a ground station that starts later sees the vehicle within a second and
its own heartbeat admits it as today. A probe (or any datagram to it) not refused within
``CONFIRM_S`` makes it *present* again, and the full streams resume. Where no ICMP comes back
(another OS, a firewall that drops it), nothing changes.

With ``IP_RECVERR`` a refusal (or any ICMP error: host unreachable, ...) also makes the socket
readable (``select``) and the next ``recvfrom`` or ``sendto`` on it, whatever its destination,
raise that error (``ECONNREFUSED``): the link reads the error queue then (``read_refusals``),
and sends that datagram again.
"""
from __future__ import annotations

import logging
import math
import socket
import struct

log = logging.getLogger(__name__)

IP_RECVERR = getattr(socket, "IP_RECVERR", 11)  # Linux <linux/in.h>
SO_EE_ORIGIN_ICMP = 2
ICMP_DEST_UNREACH = 3
ICMP_PORT_UNREACH = 3
_EXTENDED_ERR = struct.Struct("=IBBBBII")  # sock_extended_err: errno, origin, type, code, pad, info, data
_ANCILLARY_BYTES = socket.CMSG_SPACE(_EXTENDED_ERR.size + 16)  # and the offender's sockaddr_in
MAX_ERRORS_READ = 256  # per call: a full queue is read over a few loop turns
CONFIRM_S = 0.25  # a probe not refused by then was taken: longer than a ground link's round trip
PROBE = "HEARTBEAT"


def report_refusals(sock: socket.socket) -> bool:
    """Ask the kernel to queue ICMP errors on ``sock`` (``IP_RECVERR``); False where it cannot."""
    try:
        sock.setsockopt(socket.IPPROTO_IP, IP_RECVERR, 1)
    except OSError:
        return False
    return True


def read_refusals(sock: socket.socket) -> tuple[int, list[tuple[str, int]]]:
    """Empty ``sock``'s error queue (up to ``MAX_ERRORS_READ`` entries): (entries read, the
    destinations that answered ICMP port unreachable, one per refused datagram); other errors
    (host unreachable, ...) are read and dropped."""
    out, count = [], 0
    while count < MAX_ERRORS_READ:
        try:
            _, ancillary, _, addr = sock.recvmsg(1, _ANCILLARY_BYTES, socket.MSG_ERRQUEUE)
        except OSError:  # BlockingIOError: the queue is empty
            break
        count += 1
        for level, kind, data in ancillary:
            if level == socket.IPPROTO_IP and kind == IP_RECVERR and len(data) >= _EXTENDED_ERR.size:
                _, origin, icmp_type, icmp_code, _, _, _ = _EXTENDED_ERR.unpack_from(data)
                if (origin, icmp_type, icmp_code) == (SO_EE_ORIGIN_ICMP, ICMP_DEST_UNREACH, ICMP_PORT_UNREACH):
                    out.append(addr)
    return count, out


def numeric(addr: tuple[str, int]) -> tuple[str, int]:
    """``addr`` as the kernel names it in ``msg_name`` (a host name resolved once; as given if not)."""
    try:
        return socket.getaddrinfo(addr[0], addr[1], socket.AF_INET, socket.SOCK_DGRAM)[0][4][:2]
    except (OSError, IndexError):
        return addr


class DefaultPeer:
    """The presence of one link's default peer (the module doc); ``addr`` is numeric."""

    def __init__(self, addr: tuple[str, int], what: str) -> None:
        self.addr = addr
        self.what = what  # "vehicle 1 GCS link", for the log
        self.absent = False
        self.pauses = 0  # times it went absent
        self._refused_s = -math.inf  # when a refusal was last read
        self._sent_s: float | None = None  # while absent: when the last datagram not yet confirmed went

    def refused(self, now_s: float) -> None:
        self._refused_s = now_s
        if not self.absent:
            self.absent = True
            self.pauses += 1
            self._sent_s = None
            log.info("%s: nobody listens at %s:%d (port unreachable); telemetry paused, heartbeat each second",
                     self.what, *self.addr)

    def sent(self, now_s: float) -> None:
        """A datagram went to it while absent (the probe, an answer)."""
        if self.absent and self._sent_s is None:
            self._sent_s = now_s

    def confirm_due(self, now_s: float) -> bool:
        """Absent, and a datagram sent ``CONFIRM_S`` ago waits for its verdict."""
        return self.absent and self._sent_s is not None and now_s - self._sent_s >= CONFIRM_S

    def confirm(self) -> None:
        """After the refusals were read: present if the datagram of ``confirm_due`` was not refused."""
        sent_s, self._sent_s = self._sent_s, None
        if sent_s is not None and self._refused_s < sent_s:
            self.present("listens again")

    def present(self, why: str) -> None:
        if self.absent:
            self.absent = False
            log.info("%s: %s:%d %s; telemetry resumed", self.what, *self.addr, why)
