"""PX4 custom-mode encoding, checked against pymavlink's own PX4 tables (what MAVProxy and
other ground stations decode with)."""
from __future__ import annotations

import pytest
from pymavlink import mavutil

from mavreact.protocol.modes import (
    MAV_MODE_FLAG_SAFETY_ARMED,
    FlightMode,
    decode_custom_mode,
    encode_custom_mode,
    heartbeat_mode_fields,
    mode_from_px4,
)

PYMAVLINK_NAME = {FlightMode.HOLD: "LOITER", FlightMode.TAKEOFF: "TAKEOFF", FlightMode.LAND: "LAND",
                  FlightMode.RETURN: "RTL", FlightMode.MISSION: "MISSION", FlightMode.OFFBOARD: "OFFBOARD",
                  FlightMode.FOLLOW: "FOLLOWME", FlightMode.ORBIT: "POSCTL", FlightMode.POSITION: "POSCTL",
                  FlightMode.ALTITUDE: "ALTCTL", FlightMode.STABILIZED: "STABILIZED"}
GUIDED = 8  # PX4 adds it in position and orbit (get_mavlink_navigation_mode); pymavlink's table has not


@pytest.mark.parametrize("mode", list(FlightMode))
@pytest.mark.parametrize("armed", [False, True])
def test_that_ground_stations_decode_the_heartbeat_as_the_mode(mode, armed):
    base, custom = heartbeat_mode_fields(mode, armed)
    assert mavutil.interpret_px4_mode(base, custom) == PYMAVLINK_NAME[mode]
    want_base, _, _ = mavutil.px4_map[PYMAVLINK_NAME[mode]]
    if mode in (FlightMode.POSITION, FlightMode.ORBIT):
        assert base & GUIDED
        base &= ~GUIDED
    assert base & ~MAV_MODE_FLAG_SAFETY_ARMED == want_base
    assert bool(base & MAV_MODE_FLAG_SAFETY_ARMED) == armed


@pytest.mark.parametrize("mode", list(FlightMode))
def test_that_the_set_mode_parameters_of_pymavlink_select_the_mode(mode):
    _, main, sub = mavutil.px4_map[PYMAVLINK_NAME[mode]]
    if mode is FlightMode.ORBIT:
        sub = 1  # PX4_CUSTOM_SUB_MODE_POSCTL_ORBIT (pymavlink has no orbit entry)
    assert mode_from_px4(main, sub) is mode


def test_that_the_custom_mode_layout_is_main_in_byte_2_and_sub_in_byte_3():
    assert encode_custom_mode(4, 3) == 0x03040000
    assert decode_custom_mode(0x06060000) == (6, 6)


def test_that_the_stick_modes_decode_as_px4_names_them():
    assert mode_from_px4(3, 0) is FlightMode.POSITION and mode_from_px4(3, 1) is FlightMode.ORBIT
    assert mode_from_px4(2, 0) is FlightMode.ALTITUDE and mode_from_px4(1, 0) is FlightMode.STABILIZED
    assert mode_from_px4(4, 8) is FlightMode.FOLLOW


def test_that_modes_this_vehicle_does_not_fly_are_not_available():
    for main in (5, 8, 9):  # acro, rattitude, simple
        assert mode_from_px4(main, 0) is None
    assert mode_from_px4(4, 99) is None
    assert mode_from_px4(4, 0) is FlightMode.HOLD
