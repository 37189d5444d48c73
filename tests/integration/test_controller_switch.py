"""RCT_CTRL switches the flying controller live over the parameter protocol, the vehicle says
which flies (STATUSTEXT with its bounds), and its law.csv logs it row by row; --controller
starts it with another one."""
from __future__ import annotations

import math

import pytest
from conftest import allocate_instance
from pymavlink import mavutil
from vehicle_helpers import Client, start_pair

M = mavutil.mavlink
pytestmark = [pytest.mark.integration]


def _int32_wire(value: int) -> float:
    """An INT32 parameter value as PARAM_SET carries it (bytewise in the float, as PX4)."""
    import struct
    return struct.unpack("<f", struct.pack("<i", value))[0]


def test_that_rct_ctrl_switches_the_controller_in_flight_and_the_log_says_which(processes, tmp_path):
    from mavreact.flightlog.flight import load_law
    from mavreact.protocol.param_wire import decode_wire_value

    i = allocate_instance()
    law_csv = tmp_path / "law.csv"
    start_pair(processes, i, controller_args=("--controller", "reactive-ff", "--law-csv", str(law_csv)))
    c = Client(i)
    try:
        c.connect()
        c.wait_type("HEARTBEAT", 10, lambda m: m.system_status == M.MAV_STATE_STANDBY)
        home = c.wait_type("HOME_POSITION", 10)
        assert c.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan,
                         home.altitude / 1000.0 + 5.0) == M.MAV_RESULT_ACCEPTED
        assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
        c.wait_type("STATUSTEXT", 20, lambda m: m.text.startswith("controller reactive-ff |w|<=2.16"))
        c.wait_type("LOCAL_POSITION_NED", 30, lambda m: m.z < -4.0)
        start = len(c.log)
        c.mav.param_set_send(c.sysid, 1, b"RCT_CTRL", _int32_wire(2), M.MAV_PARAM_TYPE_INT32)
        c.since(start, "STATUSTEXT", 10, lambda m: m.text == "controller se3 (no proven bounds)")
        start = len(c.log)
        c.mav.param_set_send(c.sysid, 1, b"RCT_CTRL", _int32_wire(7), M.MAV_PARAM_TYPE_INT32)  # not one: refused
        bad = c.since(start, "PARAM_VALUE", 5, lambda m: m.param_id == "RCT_CTRL")
        c.wait_type("LOCAL_POSITION_NED", 30, lambda m: abs(m.z + 5.0) < 0.1 and abs(m.vz) < 0.05)
    finally:
        c.close()
    assert decode_wire_value(bad.param_value, bad.param_type) == 2.0  # the refused 7 left it at se3
    processes.stop_all()  # SIGTERM: the controller closes its law log
    law = load_law(law_csv)
    # the log's ctrl column: reactive-ff first, then se3, never anything else
    codes = [int(v) for v in law["ctrl"]]
    assert codes[0] == 1 and codes[-1] == 2
    switch = codes.index(2)
    assert set(codes[:switch]) == {1} and set(codes[switch:]) == {2}
