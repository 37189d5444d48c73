"""The vehicle's one registry of ground-link handlers (mavreact.vehicle.link.registry): every
MAVLink message and command the vehicle answers, each declared once, each reached by dispatch."""
from __future__ import annotations

import importlib
import inspect
import pkgutil

import pytest
from pymavlink.dialects.v20 import common as mavlink

import mavreact.vehicle
from mavreact.protocol.enums import MavResult
from mavreact.vehicle.build import build
from mavreact.vehicle.config import VehicleConfig
from mavreact.vehicle.link import commands, registry
from mavreact.vehicle.link.registry import DuplicateHandler, Entry, Registry
from mavreact.vehicle.link.transport import Link

# What the vehicle answered before the registry (link/handlers.py HANDLERS with the payload's, the
# mission service's, the services' handlers; link/commands.py TABLE with the payload's, the
# mission service's two commands and the services' commands), by pymavlink's names: written out
# here, not read from the code under test, so that nothing is lost in a move.
MESSAGES = {
    "HEARTBEAT", "COMMAND_LONG", "COMMAND_INT", "SET_MODE", "TIMESYNC",
    "PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET",
    "SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT", "SET_ATTITUDE_TARGET",
    "FOLLOW_TARGET", "MANUAL_CONTROL", "GIMBAL_MANAGER_SET_ATTITUDE", "GIMBAL_MANAGER_SET_PITCHYAW",
    "MISSION_REQUEST_LIST", "MISSION_COUNT", "MISSION_ITEM", "MISSION_ITEM_INT", "MISSION_REQUEST",
    "MISSION_REQUEST_INT", "MISSION_ACK", "MISSION_CLEAR_ALL", "MISSION_SET_CURRENT",
    "MISSION_WRITE_PARTIAL_LIST", "MISSION_REQUEST_PARTIAL_LIST",
    "FILE_TRANSFER_PROTOCOL", "LOG_REQUEST_LIST", "LOG_REQUEST_DATA", "LOG_ERASE", "LOG_REQUEST_END",
}
COMMANDS = {
    "COMPONENT_ARM_DISARM", "NAV_TAKEOFF", "NAV_LAND", "NAV_RETURN_TO_LAUNCH", "NAV_LOITER_UNLIM",
    "DO_SET_MODE", "DO_REPOSITION", "MISSION_START", "DO_SET_MISSION_CURRENT", "DO_CHANGE_SPEED", "SET_MESSAGE_INTERVAL",
    "GET_MESSAGE_INTERVAL", "REQUEST_MESSAGE", "REQUEST_AUTOPILOT_CAPABILITIES", "GET_HOME_POSITION",
    "INJECT_FAILURE", "DO_ORBIT", "DO_SET_HOME", "PREFLIGHT_CALIBRATION",
    "IMAGE_START_CAPTURE", "IMAGE_STOP_CAPTURE", "DO_DIGICAM_CONTROL", "DO_DIGICAM_CONFIGURE",
    "DO_SET_CAM_TRIGG_DIST", "DO_SET_CAM_TRIGG_INTERVAL", "DO_TRIGGER_CONTROL", "SET_CAMERA_MODE",
    "RESET_CAMERA_SETTINGS", "VIDEO_START_CAPTURE", "VIDEO_STOP_CAPTURE", "REQUEST_CAMERA_INFORMATION",
    "REQUEST_CAMERA_SETTINGS", "REQUEST_STORAGE_INFORMATION", "REQUEST_CAMERA_CAPTURE_STATUS",
    "DO_GIMBAL_MANAGER_PITCHYAW", "DO_GIMBAL_MANAGER_CONFIGURE", "DO_MOUNT_CONTROL", "DO_MOUNT_CONFIGURE",
    "DO_SET_ROI_LOCATION", "DO_SET_ROI_NONE", "DO_SET_ROI", "DO_SET_ROI_WPNEXT_OFFSET", "DO_SET_SERVO",
    "DO_SET_RELAY", "DO_REPEAT_SERVO", "DO_REPEAT_RELAY", "DO_GRIPPER", "DO_WINCH", "DO_PARACHUTE",
}
MESSAGE_PARAMS = ["ctx", "inbound"]
COMMAND_PARAMS = ["ctx", "cmd", "link"]


class Wire(Link):
    """A ground link whose frames are kept (the vehicle's answers)."""

    def __init__(self) -> None:
        super().__init__("wire", 1)
        self.sent = []

    def send(self, frame: bytes, msg_name: str) -> None:
        self.sent.append(msg_name)


@pytest.fixture
def vehicle():
    # the sim link never connects: only the ground side; logs, FTP, calibration, battery as the controller runs them
    v = build(VehicleConfig(sim=("127.0.0.1", 9)), extra_links=(Wire(),))
    yield v
    v.close()


def _blank(name: str):
    """A message of type ``name`` with no fields set (dispatch reads only its type)."""
    cls = mavlink.mavlink_map[getattr(mavlink, f"MAVLINK_MSG_ID_{name}")]
    msg = cls.__new__(cls)
    mavlink.MAVLink_message.__init__(msg, cls.id, cls.msgname)
    return msg


def _params(fn) -> list[str]:
    return list(inspect.signature(fn).parameters)


def _vehicle_modules():
    for info in pkgutil.walk_packages(mavreact.vehicle.__path__, "mavreact.vehicle."):
        yield importlib.import_module(info.name)


def test_that_the_registry_lists_every_message_and_command_the_vehicle_answered(vehicle):
    messages, commands = vehicle.registry.messages, vehicle.registry.commands
    for name, entry in sorted(messages.items()):
        print(f"{name:32} {entry.owner}: {entry.handler.__qualname__}")
    names = {getattr(mavlink, n): n[len("MAV_CMD_"):] for n in dir(mavlink) if n.startswith("MAV_CMD_")}
    for command, entry in sorted(commands.items()):
        print(f"{names[command]:32} {entry.owner}: {entry.handler.__qualname__}")
    assert all(hasattr(mavlink, f"MAVLINK_MSG_ID_{n}") for n in MESSAGES)  # pymavlink's names, not typos
    assert set(messages) == MESSAGES
    assert {names[c] for c in commands} == COMMANDS
    assert set(commands) == {getattr(mavlink, f"MAV_CMD_{n}") for n in COMMANDS}


def test_that_a_name_declared_twice_is_refused():
    r = Registry()
    r.declare("a", {"HEARTBEAT": print}, {mavlink.MAV_CMD_NAV_LAND: print})
    with pytest.raises(DuplicateHandler, match="HEARTBEAT declared by b is already handled by a"):
        r.declare("b", {"TIMESYNC": print, "HEARTBEAT": print})
    assert "TIMESYNC" not in r.messages  # all of a declaration or none of it
    with pytest.raises(DuplicateHandler, match=f"command {mavlink.MAV_CMD_NAV_LAND} declared by c"):
        r.declare("c", commands={mavlink.MAV_CMD_NAV_LAND: print})
    assert r.messages["HEARTBEAT"].owner == "a" and r.commands[mavlink.MAV_CMD_NAV_LAND].owner == "a"


def test_that_a_service_cannot_take_a_message_or_command_the_core_handles(vehicle):
    class Rogue:
        messages = {"PARAM_SET": lambda ctx, inbound: None}

    class RogueCommand:
        commands = {mavlink.MAV_CMD_COMPONENT_ARM_DISARM: lambda ctx, cmd, link: (MavResult.ACCEPTED, "")}

    with pytest.raises(DuplicateHandler, match="PARAM_SET declared by Rogue"):
        vehicle.services.add(Rogue())
    with pytest.raises(DuplicateHandler, match="declared by RogueCommand"):
        vehicle.services.add(RogueCommand())
    assert vehicle.registry.messages["PARAM_SET"].owner == "mavreact.vehicle.link.handlers"


def test_that_the_core_declarations_do_not_overlap():
    seen: dict = {}
    for name in registry.MODULES:
        module = importlib.import_module(name)
        for key in [*getattr(module, "MESSAGES", {}), *getattr(module, "COMMANDS", {})]:
            assert key not in seen, f"{key} declared by {name} and {seen[key]}"
            seen[key] = name


def test_that_every_declaration_under_vehicle_is_in_the_registry(vehicle):
    """A module declaring MESSAGES / COMMANDS that ``registry.MODULES`` leaves out would never be
    dispatched; a function or a service's method shaped like a handler that no declaration names
    would never be called."""
    modules = {m.__name__: m for m in _vehicle_modules()}
    declaring = {n for n, m in modules.items() if hasattr(m, "MESSAGES") or hasattr(m, "COMMANDS")}
    assert declaring == set(registry.MODULES)
    entries = [*vehicle.registry.messages.values(), *vehicle.registry.commands.values()]
    declared = {getattr(e.handler, "__func__", e.handler) for e in entries}
    undeclared = []
    for name, module in modules.items():
        for fname, fn in vars(module).items():
            if inspect.isfunction(fn) and fn.__module__ == name and fn is not commands.dispatch:
                if _params(fn) in (MESSAGE_PARAMS, COMMAND_PARAMS) and fn not in declared:
                    undeclared.append(f"{name}.{fname}")
            elif inspect.isclass(fn) and fn.__module__ == name:
                for mname, method in vars(fn).items():
                    if inspect.isfunction(method) and _params(method)[1:] in (MESSAGE_PARAMS, COMMAND_PARAMS):
                        if method not in declared:
                            undeclared.append(f"{name}.{fname}.{mname}")
    assert undeclared == []


def test_that_every_handler_has_the_registrys_signature(vehicle):
    for name, entry in vehicle.registry.messages.items():
        assert _params(entry.handler) == MESSAGE_PARAMS, name
    for command, entry in vehicle.registry.commands.items():
        assert _params(entry.handler) == COMMAND_PARAMS, command


def test_that_dispatch_reaches_every_registered_message(vehicle):
    reached = []
    for name, entry in list(vehicle.registry.messages.items()):
        vehicle.registry.messages[name] = Entry(entry.owner, lambda ctx, inbound: reached.append(inbound))
    link = vehicle.links[0]
    for name in sorted(vehicle.registry.messages):
        vehicle.handle(_blank(name), link, ("127.0.0.1", 14550))
    assert [i.name for i in reached] == sorted(vehicle.registry.messages)
    assert all(i.link is link and i.address == ("127.0.0.1", 14550) and i.verdict is None for i in reached)
    vehicle.handle(_blank("ATTITUDE"), link)  # telemetry the vehicle does not take: no handler, nothing done
    assert len(reached) == len(vehicle.registry.messages) and vehicle.rejected == 0


def test_that_dispatch_reaches_every_registered_command_from_command_long_and_int(vehicle):
    reached = []
    for command, entry in list(vehicle.registry.commands.items()):
        vehicle.registry.commands[command] = Entry(
            entry.owner, lambda ctx, cmd, link: reached.append(cmd.command) or (MavResult.ACCEPTED, ""))
    vehicle.sim_alive = lambda: True  # past the "no simulator" refusal of motion commands
    link, sysid = vehicle.links[0], vehicle.sysid
    for command in sorted(vehicle.registry.commands):
        vehicle.handle(mavlink.MAVLink_command_long_message(sysid, 1, command, 0, 0, 0, 0, 0, 0, 0, 0), link)
        vehicle.handle(mavlink.MAVLink_command_int_message(sysid, 1, 0, command, 0, 0, 0, 0, 0, 0, 0, 0, 0), link)
    assert reached == [c for c in sorted(vehicle.registry.commands) for _ in range(2)]
    assert link.sent.count("COMMAND_ACK") == len(reached)  # each answered once, by dispatch
