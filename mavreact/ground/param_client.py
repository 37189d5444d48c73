"""Set one vehicle parameter over MAVLink: PARAM_SET, then the PARAM_VALUE that confirms it
(resent a few times, as QGroundControl's and MAVSDK's parameter clients do)."""
from __future__ import annotations

import time

from mavreact.errors import OperationFailed


def set_param(conn, name: str, value: float, integer: bool, timeout_s: float = 3.0, tries: int = 3) -> float:
    """PARAM_SET ``name`` = ``value`` on ``conn.target_system`` and wait for its PARAM_VALUE;
    the value the vehicle reports. ``OperationFailed`` when it never confirms ``value`` (a vehicle
    that refuses a value answers with the value it kept)."""
    from pymavlink.dialects.v20 import common as mavlink

    from mavreact.protocol.param_wire import decode_wire_value, encode_wire_value

    ptype = mavlink.MAV_PARAM_TYPE_INT32 if integer else mavlink.MAV_PARAM_TYPE_REAL32
    said = None
    for _ in range(tries):
        conn.mav.param_set_send(conn.target_system, conn.target_component, name.encode(),
                                encode_wire_value(value, ptype), ptype)
        deadline = time.monotonic() + timeout_s / tries
        while time.monotonic() < deadline:
            msg = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.1)
            if msg is None or str(msg.param_id).split("\x00")[0] != name:
                continue
            said = decode_wire_value(msg.param_value, msg.param_type)
            if abs(said - value) <= 1e-6 * max(1.0, abs(value)):
                return said
    if said is None:
        raise OperationFailed(f"{name}: the vehicle did not answer the PARAM_SET of {value:g}")
    raise OperationFailed(f"{name}: the vehicle kept {said:g}, not {value:g}")
