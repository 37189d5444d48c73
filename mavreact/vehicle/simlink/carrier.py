"""Several vehicles' sim link frames on one connection, controller side (the carrier rule).

A sim link connection may carry several vehicles' frames: MAVLink 2 frames are demultiplexed by
the header's sysid, as on any MAVLink link carrying several systems (the simulator sends with
sysid = 1+instance; the controller's HIL_ACTUATOR_CONTROLS carry the vehicle's sysid). The
simulator sends vehicle k's frames on the connection on which vehicle k's most recent frame
arrived (before any has arrived, on vehicle k's own connection, port 4560+I); all frames for
one connection within one wake-up go out in one ``sendall``. Each vehicle keeps its own
connection for the lost-link rule.

``Demux`` splits what one connection received into each sysid's whole frames (a frame cut by
the read waits for the rest); each vehicle's own ``StateReader`` then parses its bytes, checks
the CRC and counts bad input as it does alone. Bytes that are not a MAVLink 2 frame go to the
connection's own vehicle (whose reader skips them and counts them), as they would alone.
"""
from __future__ import annotations

STX_V2 = 0xFD
HEADER_LEN = 10
CHECKSUM_LEN = 2
SIGNATURE_LEN = 13
INCOMPAT_SIGNED = 0x01
SYSID_OFFSET = 5


class Demux:
    """One connection's frames by sysid; ``owner``: the sysid of the connection's own vehicle."""

    __slots__ = ("buf", "owner")

    def __init__(self, owner: int) -> None:
        self.owner = owner
        self.buf = b""

    def split(self, data: bytes) -> list[tuple[int, bytes]]:
        """``(sysid, bytes)`` runs of whole frames in arrival order (consecutive frames of one
        sysid in one run); what is not a frame goes to ``owner``; a cut frame is kept."""
        if self.buf:
            data = self.buf + data
            self.buf = b""
        out: list[tuple[int, bytes]] = []
        n = len(data)
        i = start = 0
        run = -1  # the sysid of the run data[start:i]
        while i < n:
            if data[i] != STX_V2:  # not a frame here: up to the next STX goes to the owner
                j = data.find(b"\xfd", i + 1)
                j = n if j < 0 else j
                if run != self.owner and i > start:
                    out.append((run, data[start:i]))
                    start = i
                run = self.owner
                i = j
                continue
            if n - i < HEADER_LEN:
                break
            end = i + HEADER_LEN + data[i + 1] + CHECKSUM_LEN + (SIGNATURE_LEN if data[i + 2] & INCOMPAT_SIGNED else 0)
            if end > n:
                break
            sysid = data[i + SYSID_OFFSET]
            if sysid != run:
                if i > start:
                    out.append((run, data[start:i]))
                start = i
                run = sysid
            i = end
        if i > start:
            out.append((run, data[start:i]))
        if i < n:
            self.buf = data[i:]
        return out
