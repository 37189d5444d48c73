"""A connected UDP socket for each admitted telemetry peer: a flood cannot starve a ground station.

A UDP link listens on one socket; under a flood its kernel buffer fills with garbage, and a
ground station's datagrams wait behind it (or are dropped). So each peer the link admits
(``UdpLink.admit``) gets a socket of its own, bound to the link's address and port
(``SO_REUSEADDR``, set on the link's socket only after it is bound, so that another process
binding the port without it is still refused) and ``connect``-ed to the peer: Linux then
delivers that peer's datagrams to it (a connected socket is the better match), never queued
behind a stranger's. The link reads its peers' sockets first and in full, and can then read
its listening socket, which strangers flood, within a small budget: the kernel drops the rest,
counted through ``SO_MEMINFO`` (``kernel_drops``).

A peer socket that cannot be made (an address family or port the kernel refuses) leaves the peer
on the listening socket, as before.
"""
from __future__ import annotations

import socket
import struct

SO_MEMINFO = 55  # Linux <asm-generic/socket.h>; the 9th u32 of sk_meminfo is SK_MEMINFO_DROPS
_MEMINFO = struct.Struct("9I")


def allow_peer_sockets(sock: socket.socket) -> None:
    """After ``bind``: let this process's peer sockets share the port (see the module doc)."""
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    except OSError:
        pass


def kernel_drops(sock: socket.socket) -> int | None:
    """Datagrams the kernel dropped for a full buffer on ``sock`` (None where not known)."""
    try:
        return _MEMINFO.unpack(sock.getsockopt(socket.SOL_SOCKET, SO_MEMINFO, _MEMINFO.size))[8]
    except (OSError, struct.error):
        return None


class PeerSockets:
    """The connected sockets of one link's admitted peers, by peer address."""

    def __init__(self, bind_addr: tuple[str, int]) -> None:
        self.bind_addr = bind_addr
        self.by_addr: dict[tuple[str, int], socket.socket] = {}

    def open(self, addr: tuple[str, int]) -> None:
        if addr in self.by_addr:
            return
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            s.bind(self.bind_addr)
            s.connect(addr)
            s.setblocking(False)
        except OSError:
            s.close()
            return
        self.by_addr[addr] = s

    def close(self, addr: tuple[str, int]) -> None:
        s = self.by_addr.pop(addr, None)
        if s is not None:
            s.close()

    def close_all(self) -> None:
        for addr in list(self.by_addr):
            self.close(addr)

    def sockets(self) -> list[socket.socket]:
        return list(self.by_addr.values())

    def read(self, buf: bytearray, limit: int, take, max_datagrams: int, refused=None) -> int:
        """Every datagram waiting on the peers' sockets (at most ``max_datagrams``), each handed
        to ``take(n_bytes, addr)`` (``n_bytes`` >= ``limit``: longer than a link takes); returns
        how many were read. A peer whose port refused what the link sent it (ICMP port
        unreachable: a connected socket gets the error) is handed to ``refused(addr)``, which
        may close its socket, unless a datagram from it follows the refusal: the kernel reports
        the error before the datagrams queued, and one read after it is from a peer that
        listens (it closed and opened its port again: MAVSDK between two sessions)."""
        count = 0
        for addr, s in list(self.by_addr.items()):
            refusal = False
            while count < max_datagrams:
                try:
                    n = s.recv_into(buf, limit)
                except (BlockingIOError, InterruptedError):
                    break
                except ConnectionRefusedError:  # nobody listened at the peer's port
                    count += 1
                    refusal = True
                    continue
                except OSError:
                    count += 1
                    continue
                count += 1
                refusal = False
                take(n, addr)
            if refusal and refused is not None:
                refused(addr)
        return count
