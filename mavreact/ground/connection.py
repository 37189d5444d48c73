"""Open a ground-side MAVLink 2 connection and find the vehicle on it.

``connect(url)`` opens a pymavlink ``mavutil`` connection as a ground station (sysid 255,
compid 190 = MAV_COMP_ID_MISSIONPLANNER), announces itself with GCS heartbeats (a vehicle
sends to the addresses it has heard from, so an ``udpout:`` link must speak first) and waits
for the vehicle's HEARTBEAT, then points ``target_system``/``target_component`` at it.

With a signing key (``--signing-key FILE``, see ``mavreact.protocol.signing``) every frame sent is
signed (MAVLink 2), as a vehicle running ``controller --signing-key`` requires for commands and
writes; frames from the vehicle are accepted signed or not.

URLs: ``udpout:HOST:PORT`` (default ``udpout:127.0.0.1:18570``, instance 0's GCS port),
``udpin:HOST:PORT``, ``tcp:HOST:PORT``, and ``zenoh[:ENDPOINT]`` for the fleet bus
(``zenoh:tcp/127.0.0.1:7447``; needs ``--sysid``).
"""
from __future__ import annotations

import math
import os
import time

from mavreact.contract import (
    DEFAULT_GCS_URL,
    GCS_COMPID,
    GCS_PORT_BASE,
    GCS_SYSID,
    MAV_AUTOPILOT_INVALID,
    MAV_TYPE_GCS,
    is_vehicle_heartbeat,
)
from mavreact.errors import OperationFailed, UserError

DEFAULT_URL = DEFAULT_GCS_URL
HEARTBEAT_TIMEOUT_S = 5.0
ANNOUNCE_PERIOD_S = 0.5
AUTOPILOT_COMPID = 1  # MAV_COMP_ID_AUTOPILOT1
# A vehicle is found by its HEARTBEAT (1 Hz), or sooner by the telemetry only an autopilot
# sends (it starts streaming as soon as it has heard our heartbeat).
VEHICLE_SIGNS = ["HEARTBEAT", "ATTITUDE", "ATTITUDE_QUATERNION", "SYS_STATUS", "LOCAL_POSITION_NED",
                 "GLOBAL_POSITION_INT"]
URL_KINDS = ("udpout", "udpin", "udp", "tcp", "tcpin", "zenoh")


def open_link(url: str = DEFAULT_URL, sysid: int | None = None, source_system: int = GCS_SYSID,
              source_component: int = GCS_COMPID):
    """The connection for ``url`` (MAVLink 2), without waiting for anything."""
    kind = url.split(":", 1)[0]
    if kind not in URL_KINDS:
        raise UserError(f"--connect {url!r}: expected udpout:HOST:PORT, udpin:HOST:PORT, tcp:HOST:PORT "
                        "or zenoh[:ENDPOINT]")
    if sysid is not None and not 1 <= sysid <= 255:
        raise UserError(f"--sysid must be in 1..255, got {sysid}")
    if kind != "zenoh":
        check_host_port(url)
    if kind == "zenoh":
        if sysid is None:
            raise UserError("--connect zenoh needs --sysid N: the bus carries a whole fleet")
        from mavreact.bus.ground_link import GroundLink
        endpoint = url.split(":", 1)[1] if ":" in url else None
        return GroundLink.connect(sysid=sysid, endpoint=endpoint, source_system=source_system,
                                  source_component=source_component)
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil
    try:  # a TCP connect is tried once: pymavlink's retries print 'Connection refused sleeping' on stdout
        conn = mavutil.mavlink_connection(url, source_system=source_system, source_component=source_component,
                                          dialect="common", retries=0)
    except ConnectionRefusedError:
        raise OperationFailed(f"--connect {url}: connection refused: is the vehicle running (mavreact up) "
                              "and is --connect right?") from None
    except (OSError, ValueError) as exc:
        raise UserError(f"--connect {url!r}: {exc}") from None
    return conn


def check_host_port(url: str) -> None:
    """A UDP or TCP URL's ``HOST:PORT`` part: a port pymavlink can use (it raises deep in a send
    on 99999); a listening URL (``udpin``, ``udp``, ``tcpin``) may take port 0."""
    kind, _, rest = url.partition(":")
    host, sep, port = rest.rpartition(":")
    lowest = 0 if kind in ("udpin", "udp", "tcpin") else 1
    if not sep or not port.isdigit() or not lowest <= int(port) <= 65535:
        raise UserError(f"--connect {url!r}: expected {kind}:HOST:PORT with a port in {lowest}..65535")


def setup_signing(conn, key: bytes, link_id: int = 0) -> None:
    """Sign everything ``conn`` sends with ``key`` (timestamps from the wall clock, so several
    tools with the same identity never replay one another); accept anything received."""
    from mavreact.protocol.signing import WallClockSigning
    _ensure_mavlink2(conn)
    conn.mav.signing = WallClockSigning()
    conn.setup_signing(bytes(key), sign_outgoing=True, allow_unsigned_callback=lambda _mav, _msg_id: True,
                       link_id=link_id)


def _ensure_mavlink2(conn) -> None:
    """Make a pymavlink connection speak MAVLink 2 now. A MAVLink 1 connection switches by
    itself at the first MAVLink 2 byte it receives, building a new ``conn.mav`` and so
    dropping any signing set up before; signing needs MAVLink 2 from the first frame."""
    if not getattr(conn, "first_byte", False) or conn.mavlink20():
        return
    os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil
    mavutil.set_dialect(mavutil.current_dialect)
    conn.first_byte = False
    conn.mav = mavutil.mavlink.MAVLink(conn, srcSystem=conn.source_system, srcComponent=conn.source_component)
    conn.mav.robust_parsing = conn.robust_parsing
    conn.WIRE_PROTOCOL_VERSION = mavutil.mavlink.WIRE_PROTOCOL_VERSION


def send_gcs_heartbeat(conn) -> None:
    from pymavlink.dialects.v20 import common as mavlink
    conn.mav.heartbeat_send(MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE)


def wait_vehicle(conn, sysid: int | None = None, timeout_s: float = HEARTBEAT_TIMEOUT_S, url: str = "") -> object:
    """Announce ourselves and wait for a vehicle (``sysid`` if given): its HEARTBEAT or its
    autopilot's telemetry, whichever comes first.

    Sets ``conn.target_system``/``target_component`` and returns that message; raises
    ``OperationFailed`` naming what was heard if no matching vehicle answers in time.
    """
    deadline = time.monotonic() + timeout_s
    next_announce = 0.0
    heard: set[int] = set()
    while True:
        now = time.monotonic()
        if now >= deadline:
            break
        if now >= next_announce:
            send_gcs_heartbeat(conn)
            next_announce = now + ANNOUNCE_PERIOD_S
        msg = conn.recv_match(type=VEHICLE_SIGNS, blocking=True, timeout=min(next_announce, deadline) - now)
        if msg is None:
            continue
        if msg.get_type() == "HEARTBEAT" and not is_vehicle_heartbeat(msg):
            continue
        if msg.get_type() != "HEARTBEAT" and msg.get_srcComponent() != AUTOPILOT_COMPID:
            continue
        src = msg.get_srcSystem()
        if sysid is not None and src != sysid:
            heard.add(src)
            continue
        conn.target_system = src
        conn.target_component = msg.get_srcComponent()
        return msg
    where = url or "the link"
    if heard:
        raise OperationFailed(f"no heartbeat from sysid {sysid} on {where} within {timeout_s:g} s "
                              f"(heard sysid {', '.join(map(str, sorted(heard)))}); check --sysid")
    raise OperationFailed(f"no vehicle heartbeat on {where} within {timeout_s:g} s: is the vehicle running "
                          "(mavreact up) and is --connect right?")


def connect(url: str = DEFAULT_URL, sysid: int | None = None, source_system: int = GCS_SYSID,
            timeout_s: float = HEARTBEAT_TIMEOUT_S, signing_key: bytes | None = None, link=None):
    """A connection to the vehicle at ``url`` whose heartbeat has been heard (see module doc);
    ``signing_key``: sign every frame sent; ``link``: an already open connection to use instead
    of opening ``url`` (the bus's ``GroundLink``; ``url`` then only names it in messages)."""
    conn = link if link is not None else open_link(url, sysid, source_system)
    try:
        if signing_key is not None:
            setup_signing(conn, signing_key)
        wait_vehicle(conn, sysid, timeout_s, url)
    except BaseException:
        conn.close()
        raise
    return conn


def add_connect_arguments(parser) -> None:
    """``--connect URL``, ``--sysid N`` and ``--wait S`` for a command that talks to a vehicle."""
    parser.add_argument("--connect", default=DEFAULT_URL, metavar="URL",
                        help=f"MAVLink connection to the vehicle (default {DEFAULT_URL}, instance 0's GCS port; "
                             f"instance i: udpout:127.0.0.1:{GCS_PORT_BASE}+i)")
    parser.add_argument("--sysid", type=int, metavar="N", help="talk to this vehicle (default: the first heard)")
    parser.add_argument("--wait", type=float, default=HEARTBEAT_TIMEOUT_S, metavar="S",
                        help=f"seconds to wait for the vehicle's heartbeat (default {HEARTBEAT_TIMEOUT_S:g})")
    parser.add_argument("--signing-key", metavar="FILE",
                        help="sign every frame with this MAVLink 2 key (a vehicle started with --signing-key "
                             "refuses unsigned commands and writes); FILE: 32 raw bytes, 64 hex digits or a "
                             "passphrase line")
    from mavreact.bus.session import add_bus_arguments
    add_bus_arguments(parser)  # --zenoh [ENDPOINT], --zenoh-config FILE, --fleet NAME: the bus instead of UDP


def connect_from_args(args):
    if not (math.isfinite(args.wait) and args.wait > 0):
        raise UserError(f"--wait must be a finite number of seconds > 0, got {args.wait}")
    key = None
    if getattr(args, "signing_key", None):
        from mavreact.protocol.signing import load_key
        key = load_key(args.signing_key)
    from mavreact.bus.session import bus_requested
    if bus_requested(args):
        if args.connect != DEFAULT_URL:
            raise UserError(f"--connect {args.connect} and --zenoh are two ways to reach a vehicle: give one")
        from mavreact.bus.ground_connect import open_bus_link
        link, where = open_bus_link(args, timeout_s=args.wait)
        return connect(where, link.target_system, timeout_s=args.wait, signing_key=key, link=link)
    return connect(args.connect, args.sysid, timeout_s=args.wait, signing_key=key)
