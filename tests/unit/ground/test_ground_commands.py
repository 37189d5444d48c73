"""Ground-side encodings: PX4 mode numbers against pymavlink's own PX4 table, result words."""
from __future__ import annotations

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from mavreact.errors import UserError
from mavreact.ground.command_client import WORDS as COMMAND_WORDS
from mavreact.ground.command_client import CommandResult, parse_mode
from mavreact.ground.mission_client import WORDS as MISSION_WORDS
from mavreact.ground.mission_client import MissionResult, describe


@pytest.mark.parametrize("ours, theirs", [("hold", "LOITER"), ("loiter", "LOITER"), ("mission", "MISSION"),
                                          ("rtl", "RTL"), ("return", "RTL"), ("land", "LAND"),
                                          ("takeoff", "TAKEOFF"), ("offboard", "OFFBOARD"), ("posctl", "POSCTL"),
                                          ("manual", "MANUAL"), ("altctl", "ALTCTL"), ("acro", "ACRO")])
def test_that_mode_names_encode_as_pymavlinks_px4_table(ours, theirs):
    _, main, sub = mavutil.px4_map[theirs]
    assert parse_mode(ours) == (main, sub)
    assert parse_mode(ours.upper()) == (main, sub)


def test_that_an_unknown_mode_is_a_user_error_listing_the_names():
    with pytest.raises(UserError, match="unknown mode 'bogus'; modes are: hold"):
        parse_mode("bogus")


def test_that_every_mav_mission_result_has_a_name_and_words():
    for value, entry in mavlink.enums["MAV_MISSION_RESULT"].items():
        if entry.name.endswith("ENUM_END"):
            continue
        result = MissionResult.from_wire(value)
        assert result.name == entry.name.removeprefix("MAV_MISSION_").removeprefix("MAV_")
        assert MISSION_WORDS[result] and describe(result).startswith(result.name + ": ")
    assert MissionResult.TIMEOUT in MISSION_WORDS


def test_that_every_mav_result_has_words():
    for value, entry in mavlink.enums["MAV_RESULT"].items():
        if entry.name.endswith("ENUM_END"):
            continue
        assert COMMAND_WORDS[CommandResult.from_wire(value)]
