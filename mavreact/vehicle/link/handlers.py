"""Ground-link message handlers: MAVLink message type -> what the vehicle does with it.

Every handler is ``handler(ctx, inbound)`` (``mavreact.vehicle.link.registry``), declared in
``MESSAGES``. Messages addressed to another system are
ignored; writes (commands, parameter sets, set-points, mission writes) pass the vehicle's
``write_allowed`` rule first (MAVLink 2 signing, when enabled): a refused command or SET_MODE
is answered ``COMMAND_ACK`` DENIED (PX4 drops such frames silently; an answer tells the user
why), a refused PARAM_SET with the unchanged ``PARAM_VALUE``, a refused mission write with
``MISSION_ACK`` DENIED (the mission service), a refused set-point is dropped. Reads
(parameter and mission downloads) and HEARTBEATs are accepted unsigned. Absurd values
(NaN/inf, unknown commands and parameters, out-of-range modes) are refused and counted
(``ctx.reject()``); they never change the vehicle's state.
"""
from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

from mavreact.protocol.modes import FlightMode, decode_custom_mode, mode_from_px4
from mavreact.protocol.param_wire import decode_param_id, decode_wire_value, encode_wire_value, param_id_bytes
from mavreact.vehicle.commander.state_machine import MavResult
from mavreact.vehicle.link import commands as cmds
from mavreact.vehicle.link.registry import ANSWERED
from mavreact.vehicle.payload.gcs_handlers import COMPONENTS as PAYLOAD_COMPONENTS
from mavreact.vehicle.services.params import SetResult
from mavreact.vehicle.simlink import watch as sim_watch
from mavreact.vehicle.simlink import weather as sim_weather

MAV_COMP_ID_AUTOPILOT1 = 1


def _for_me(ctx, msg) -> bool:
    ts = getattr(msg, "target_system", 0)
    tc = getattr(msg, "target_component", 0)
    return ts in (0, ctx.sysid) and tc in (0, MAV_COMP_ID_AUTOPILOT1)


# As PX4's MavlinkReceiver::evaluate_target_ok: a command must name this system, except these two
# questions, which any system's broadcast may ask (and of any component)
BROADCAST_COMMANDS = frozenset({mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, mavlink.MAV_CMD_REQUEST_PROTOCOL_VERSION})


STRANGER_HEARTBEAT_S = 0.1  # at most this often per link, a heartbeat that did not admit its sender is answered


def heartbeat(ctx, inbound) -> None:
    msg, link, addr = inbound.msg, inbound.link, inbound.address
    if addr is not None and not link.is_peer(addr):
        # not admitted (with signing on: unsigned): answered with our heartbeat alone, so that a
        # tool can find the vehicle and be told why its writes are refused, without telemetry
        now = ctx.wall()
        if now >= link.next_stranger_answer_s:
            link.next_stranger_answer_s = now + STRANGER_HEARTBEAT_S
            ctx.answer(inbound, ctx.message("HEARTBEAT"))
    if msg.type == mavlink.MAV_TYPE_GCS and ctx.admits(inbound):
        # with signing on, only a signed heartbeat says a ground station that may command the
        # vehicle is there (PX4 drops unsigned frames): an unsigned one must not hold off the
        # data-link failsafe of a vehicle whose real ground station is gone
        ctx.heard_ground_station()


def _ack(ctx, msg, link, command: int, result: MavResult, reason: str, compid: int | None = None) -> None:
    """COMMAND_ACK from ``compid`` (None: the autopilot; the camera answers its own)."""
    ctx.send(mavlink.MAVLink_command_ack_message(command, int(result), 0, 0, msg.get_srcSystem(),
                                                 msg.get_srcComponent()), link, compid)
    if reason and result is not MavResult.ACCEPTED:
        ctx.statustext(reason, 4, link)


def _command(ctx, inbound, cmd: cmds.Command) -> None:
    msg, link = inbound.msg, inbound.link
    ts, tc = msg.target_system, msg.target_component
    if cmd.command in BROADCAST_COMMANDS and ts in (0, ctx.sysid):
        ts, tc = ctx.sysid, MAV_COMP_ID_AUTOPILOT1  # the autopilot answers, whichever component was named
    answers = PAYLOAD_COMPONENTS.get(tc)  # the camera's, the winch's
    to_payload = answers is not None and ts in (0, ctx.sysid)
    if not to_payload and not (ts == ctx.sysid and tc in (0, MAV_COMP_ID_AUTOPILOT1)):
        if ts == 0 and tc in (0, MAV_COMP_ID_AUTOPILOT1):
            # a broadcast command (it would arm every vehicle behind a router): PX4 answers FAILED, does nothing
            ctx.reject()
            _ack(ctx, msg, link, cmd.command, MavResult.FAILED, "command refused: it names no system (target_system 0)")
        return
    compid = tc if to_payload else None
    if not ctx.write_allowed(inbound):
        _ack(ctx, msg, link, cmd.command, MavResult.DENIED, "", compid)
        return
    if to_payload and not answers(cmd):  # a fair question (video streams, ...) this component cannot answer
        ctx.unsupported()
        _ack(ctx, msg, link, cmd.command, MavResult.UNSUPPORTED, "", compid)
        return
    if not ctx.sim_alive() and sim_watch.needs_motion(cmd.command, cmd.params):
        _ack(ctx, msg, link, cmd.command, MavResult.TEMPORARILY_REJECTED, sim_watch.REJECTED_REASON)
        return
    answer = cmds.dispatch(ctx, cmd, link)
    if answer is ANSWERED:  # the handler sent its own COMMAND_ACK
        return
    result, reason = answer
    if result is MavResult.UNSUPPORTED:
        # a legal request this vehicle does not support (an unknown command, a message it cannot
        # send: MAVSDK's camera asks for video streams): answered, counted apart, not bad input
        ctx.unsupported()
    _ack(ctx, msg, link, cmd.command, result, reason, compid)


def command_long(ctx, inbound) -> None:
    _command(ctx, inbound, cmds.from_command_long(inbound.msg))


def command_int(ctx, inbound) -> None:
    _command(ctx, inbound, cmds.from_command_int(inbound.msg))


def set_mode(ctx, inbound) -> None:
    """The legacy SET_MODE message (MAVProxy's ``mode`` may still send it)."""
    msg, link = inbound.msg, inbound.link
    if msg.target_system not in (0, ctx.sysid):
        return
    if not ctx.write_allowed(inbound):
        _ack(ctx, msg, link, mavlink.MAV_CMD_DO_SET_MODE, MavResult.DENIED, "")
        return
    mode = mode_from_px4(*decode_custom_mode(msg.custom_mode))
    if mode is not None and mode is not FlightMode.HOLD and not ctx.sim_alive():
        _ack(ctx, msg, link, mavlink.MAV_CMD_DO_SET_MODE, MavResult.TEMPORARILY_REJECTED, sim_watch.REJECTED_REASON)
        return
    if mode is None:
        ctx.reject()
        result, reason = MavResult.DENIED, "set mode: PX4 mode not available"
    else:
        result, reason = ctx.set_mode(mode)
    _ack(ctx, msg, link, mavlink.MAV_CMD_DO_SET_MODE, result, reason)


def timesync(ctx, inbound) -> None:
    """As PX4's MavlinkTimesync: a request (``tc1`` 0) is answered, to its sender, with our time
    in ns (the sim time the telemetry is stamped with; 1 before the first state: 0 would be a
    request) and its ``ts1``, so MAVSDK and MAVROS can estimate the clock offset. Answers to
    requests the vehicle never sent (``tc1`` > 0) are ignored."""
    msg = inbound.msg
    if msg.tc1 != 0:
        return
    state = ctx.state
    now_ns = max(1, int(state.time_usec) * 1000) if state is not None else 1
    ctx.answer(inbound, mavlink.MAVLink_timesync_message(now_ns, msg.ts1))


# ------------------------------------------------------------------ parameters
# As PX4's MavlinkParametersManager: each value announced with its declared type (INT32 byte-wise);
# an unknown name or index is answered PARAM_ERROR DOES_NOT_EXIST (PX4 sends exactly that, and
# MAVSDK reports it as DOES_NOT_EXIST instead of waiting for a TIMEOUT). A PARAM_SET of the wrong
# type or outside the declared range gets PARAM_ERROR TYPE_MISMATCH / VALUE_OUT_OF_RANGE (PX4 has
# the first as a TODO and no range check; MAVSDK reports both clearly), then the unchanged
# PARAM_VALUE (the protocol's rule: every write is answered with the current value) and a
# STATUSTEXT saying why.
MAV_PARAM_ERROR_TYPE_MISMATCH = 7  # common.xml's MAV_PARAM_ERROR; newer than pymavlink 2.4.50's copy
_SET_ERRORS = {SetResult.UNKNOWN: mavlink.MAV_PARAM_ERROR_DOES_NOT_EXIST,
               SetResult.REFUSED: mavlink.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE,
               SetResult.WRONG_TYPE: MAV_PARAM_ERROR_TYPE_MISMATCH}


def param_value(ctx, name: str):
    p = ctx.params
    spec = p.specs[name]
    return mavlink.MAVLink_param_value_message(param_id_bytes(name).encode("ascii"),
                                               encode_wire_value(p[name], spec.param_type),
                                               spec.param_type, len(p), p.index(name))


def _param_error(ctx, msg, link, name: str, index: int, error: int) -> None:
    ctx.send(mavlink.MAVLink_param_error_message(msg.get_srcSystem(), msg.get_srcComponent(),
                                                 param_id_bytes(name).encode("ascii", "replace"), index, error), link)


def param_request_list(ctx, inbound) -> None:
    msg, link = inbound.msg, inbound.link
    if not _for_me(ctx, msg):
        return
    for name in ctx.params.names:
        ctx.send(param_value(ctx, name), link)


def param_request_read(ctx, inbound) -> None:
    msg, link = inbound.msg, inbound.link
    if not _for_me(ctx, msg):
        return
    p = ctx.params
    if msg.param_index >= 0:
        if msg.param_index >= len(p):
            ctx.reject()
            _param_error(ctx, msg, link, "", msg.param_index, mavlink.MAV_PARAM_ERROR_DOES_NOT_EXIST)
            return
        name = p.names[msg.param_index]
    else:
        name = decode_param_id(msg.param_id)
        if name not in p.specs:
            ctx.reject()
            _param_error(ctx, msg, link, name, -1, mavlink.MAV_PARAM_ERROR_DOES_NOT_EXIST)
            ctx.statustext(f"[pm] unknown param: {name[:30]}", 4, link)
            return
    ctx.send(param_value(ctx, name), link)


def param_set(ctx, inbound) -> None:
    msg, link = inbound.msg, inbound.link
    if not _for_me(ctx, msg):
        return
    name = decode_param_id(msg.param_id)
    if not ctx.write_allowed(inbound):
        if name in ctx.params.specs:
            ctx.send(param_value(ctx, name), link)  # the value stands: the set did not happen
        _param_error(ctx, msg, link, name, -1, mavlink.MAV_PARAM_ERROR_PERMISSION_DENIED)
        return
    result, reason = ctx.params.set(name, decode_wire_value(msg.param_value, msg.param_type), msg.param_type)
    if result is SetResult.OK:
        ctx.send(param_value(ctx, name))  # every link: all ground stations see the change
        if name in sim_weather.PARAMS:
            sim_weather.forward(ctx, name)  # the simulator's air: only it can change the weather
        return
    ctx.reject()
    _param_error(ctx, msg, link, name, -1, _SET_ERRORS[result])
    if result is SetResult.UNKNOWN:
        ctx.statustext(f"[pm] unknown param: {name[:30]}", 4, link)
        return
    ctx.statustext(reason, 4, link)
    ctx.send(param_value(ctx, name), link)  # the old value: the set did not happen


MESSAGES = {
    "HEARTBEAT": heartbeat,
    "COMMAND_LONG": command_long,
    "COMMAND_INT": command_int,
    "SET_MODE": set_mode,
    "PARAM_REQUEST_LIST": param_request_list,
    "PARAM_REQUEST_READ": param_request_read,
    "PARAM_SET": param_set,
    "TIMESYNC": timesync,
}
