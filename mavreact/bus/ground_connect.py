"""The ground tools' bus connection: ``--zenoh [ENDPOINT]`` instead of ``--connect URL``.

``mavreact mission ...``, ``arm``, ``takeoff``, ``start``, ``land``, ``rtl``, ``mode`` take a
connection and do not care what carries it; this module is the factory for the bus: it opens
a client session (endpoint and/or ``--zenoh-config``), picks the vehicle (``--sysid``, or the
only one whose liveliness token is on the bus) and returns a :class:`GroundLink` to it. The
caller then announces itself and waits for the vehicle's heartbeat exactly as on UDP
(``mavreact.ground.connection.connect``), signing included.
"""
from __future__ import annotations

import argparse
import time

from mavreact.errors import OperationFailed, UserError

from .discovery import DiscoveryIncomplete, list_vehicles
from .ground_link import GroundLink
from .keys import DEFAULT_FLEET, check_fleet
from .session import close_quietly, session_from_args

LIST_STEP_S = 0.5


def describe_bus(args: argparse.Namespace) -> str:
    """Where the bus is, for messages: ``zenoh tcp/127.0.0.1:7447`` (plus the config file)."""
    parts = [f"zenoh {args.zenoh}"] if getattr(args, "zenoh", None) else ["zenoh"]
    if getattr(args, "zenoh_config", None):
        parts.append(f"(config {args.zenoh_config})")
    fleet = getattr(args, "fleet", DEFAULT_FLEET)
    if fleet != DEFAULT_FLEET:
        parts.append(f"fleet {fleet}")
    return " ".join(parts)


def pick_vehicle(session, fleet: str, sysid: int | None, timeout_s: float, where: str) -> int:
    """Vehicle ``sysid`` once its liveliness token is on the bus, or (``sysid`` None) the only
    vehicle of ``fleet`` there, waiting up to ``timeout_s`` seconds for it to appear.

    :raises UserError: several vehicles and no ``--sysid``.
    :raises OperationFailed: no (such) vehicle within ``timeout_s``.
    """
    deadline = time.monotonic() + timeout_s
    unanswered: DiscoveryIncomplete | None = None
    while True:
        remaining = deadline - time.monotonic()
        try:
            found = list_vehicles(session, fleet, timeout_s=max(0.05, min(LIST_STEP_S, remaining)))
            unanswered = None
        except DiscoveryIncomplete as exc:
            # A partial list must not pick "the only vehicle": ask again.
            found, unanswered = [], exc
            if sysid is not None and sysid in exc.partial:
                return sysid
        if sysid is not None and sysid in found:
            return sysid
        if sysid is None and len(found) == 1:
            return found[0]
        if sysid is None and found:
            raise UserError(f"{len(found)} vehicles on {where} (sysid {', '.join(map(str, found))}): "
                            "pick one with --sysid N")
        if time.monotonic() >= deadline:
            break
        time.sleep(0.05)
    if unanswered is not None:
        raise OperationFailed(f"{unanswered} on {where} within {timeout_s:g} s: is the router overloaded?")
    if sysid is not None and found:
        raise OperationFailed(f"no vehicle with sysid {sysid} on {where} within {timeout_s:g} s "
                              f"(there: sysid {', '.join(map(str, found))}); check --sysid")
    what = "no vehicle" if sysid is None else f"no vehicle with sysid {sysid}"
    raise OperationFailed(f"{what} on {where} within {timeout_s:g} s: is a controller running with "
                          "--zenoh on this router (mavreact up), and is --fleet right?")


def open_bus_link(args: argparse.Namespace, timeout_s: float) -> tuple[GroundLink, str]:
    """A :class:`GroundLink` to the vehicle the arguments name, and the bus's description.

    :param args: parsed arguments with ``--zenoh``/``--zenoh-config``/``--fleet`` (added by
        ``mavreact.bus.session.add_bus_arguments``) and ``--sysid``.
    :param timeout_s: how long to wait for a vehicle to appear when ``--sysid`` is not given.
    :raises UserError: bad bus arguments, no router reachable, several vehicles and no sysid.
    :raises OperationFailed: no vehicle on the bus in time.
    """
    fleet = getattr(args, "fleet", DEFAULT_FLEET)
    try:
        check_fleet(fleet)
    except ValueError as exc:
        raise UserError(f"--fleet: {exc}") from None
    sysid = getattr(args, "sysid", None)
    if sysid is not None and not 1 <= sysid <= 255:
        raise UserError(f"--sysid must be in 1..255, got {sysid}")
    where = describe_bus(args)
    session = session_from_args(args)
    try:
        chosen = pick_vehicle(session, fleet, sysid, timeout_s, where)
        return GroundLink(session, sysid=chosen, fleet=fleet, owns_session=True), where
    except BaseException:
        close_quietly(session)
        raise
