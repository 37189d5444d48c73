"""The zenoh fleet plane end to end: a real ``mavreact router`` process, a VehicleBus, a
GroundLink and the bridge, all on loopback."""
from __future__ import annotations

import signal
import socket
import sys
import textwrap
import time

import pytest
import zenoh
from bus_helpers import (
    answered_list,
    encoder,
    free_tcp_port,
    heartbeat_frame,
    parse_frames,
    start_router,
    wait_for_log,
    wait_until,
)
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink2

from mavreact.bus.discovery import DiscoveryIncomplete, FleetWatcher, VehicleEvent, list_vehicles
from mavreact.bus.ground_link import GroundLink
from mavreact.bus.keys import FRAME_ENCODING
from mavreact.bus.session import Mode, bus_session
from mavreact.bus.vehicle_bus import VehicleBus

pytestmark = pytest.mark.integration


@pytest.fixture
def router(processes):
    endpoint, _ = start_router(processes)
    return endpoint


def pump_heartbeats(bus: VehicleBus, mav, until, timeout_s: float = 5.0):
    """Publish a heartbeat every 20 ms until ``until()`` is truthy (as a vehicle would)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        bus.send(heartbeat_frame(mav), "HEARTBEAT")
        value = until()
        if value:
            return value
        time.sleep(0.02)
    raise AssertionError("no answer while the vehicle published heartbeats")


def test_that_vehicle_frames_reach_the_ground_link_and_commands_come_back(router):
    mav = encoder(1, 1)
    with VehicleBus.connect(sysid=1, endpoint=router) as bus, GroundLink.connect(sysid=1, endpoint=router) as link:
        hb = pump_heartbeats(bus, mav, lambda: link.recv_match(type="HEARTBEAT", blocking=True, timeout=0.05))
        assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 1)
        assert hb.type == mavlink2.MAV_TYPE_QUADROTOR and hb.autopilot == mavlink2.MAV_AUTOPILOT_PX4
        assert link.target_system == 1 and link.messages["HEARTBEAT"] is hb

        link.mav.command_long_send(link.target_system, link.target_component,
                                   mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        frames = wait_until(bus.drain)
        (cmd,) = parse_frames(frames)
        assert cmd.get_type() == "COMMAND_LONG"
        assert (cmd.get_srcSystem(), cmd.get_srcComponent()) == (255, 190)
        assert (cmd.target_system, cmd.target_component, cmd.command, cmd.param1) == (1, 1, 400, 1.0)


def test_that_frames_are_published_raw_on_the_contract_keys(router):
    received = []
    with bus_session(Mode.CLIENT, connect=[router]) as session:
        sub = session.declare_subscriber("mavreact/*/mav/out/*", zenoh.handlers.FifoChannel(64))
        with VehicleBus(session, sysid=7) as bus:
            frame = heartbeat_frame(encoder(7, 1))
            wait_until(lambda: bus.per_message)  # the matching status: someone listens on a per-message key
            bus.publish("HEARTBEAT", frame)
            sample = sub.recv()
            received.append((str(sample.key_expr), str(sample.encoding), sample.payload.to_bytes()))
        sub.undeclare()
    assert received == [("mavreact/7/mav/out/HEARTBEAT", FRAME_ENCODING, frame)]


def test_that_a_tick_goes_out_in_one_batch_and_per_message_keys_only_while_someone_listens(router):
    mav = encoder(7, 1)
    frames = [heartbeat_frame(mav) for _ in range(3)]
    with bus_session(Mode.CLIENT, connect=[router]) as session:
        batches = session.declare_subscriber("mavreact/*/mav/out", zenoh.handlers.FifoChannel(64))
        with VehicleBus(session, sysid=7) as bus:
            time.sleep(0.3)  # the router learns the subscription
            assert not bus.per_message  # nobody on mavreact/7/mav/out/<MSG_NAME>
            bus.hold()
            for frame in frames:
                bus.publish("HEARTBEAT", frame)
            bus.flush()
            sample = batches.recv()
            assert (str(sample.key_expr), sample.payload.to_bytes()) == ("mavreact/7/mav/out", b"".join(frames))
            assert (bus.batches, bus.published) == (1, 3)
            assert bus._publishers == {}  # no per-message publication while nobody listens there
            one = session.declare_subscriber("mavreact/7/mav/out/ATTITUDE", zenoh.handlers.FifoChannel(64))
            wait_until(lambda: bus.per_message)
            one.undeclare()
            wait_until(lambda: not bus.per_message)
        batches.undeclare()


def test_that_a_ground_link_commands_only_its_own_vehicle(router):
    with bus_session(Mode.CLIENT, connect=[router]) as session, \
            VehicleBus(session, sysid=1) as bus1, VehicleBus(session, sysid=2) as bus2, \
            GroundLink.connect(sysid=2, endpoint=router) as link:
        time.sleep(0.2)
        for i in range(3):
            link.mav.command_long_send(2, 1, mavlink2.MAV_CMD_NAV_TAKEOFF, i, 0, 0, 0, 0, 0, 0, 10)
        msgs = parse_frames(wait_until(lambda: bus2.drain() if len(bus2._inbox) >= 3 else None))
        assert [m.confirmation for m in msgs] == [0, 1, 2]  # in order, none lost
        time.sleep(0.2)
        assert bus1.drain() == []


def test_that_a_fleet_ground_link_follows_several_vehicles(router):
    with bus_session(Mode.CLIENT, connect=[router]) as session, \
            VehicleBus(session, sysid=3) as bus3, VehicleBus(session, sysid=4) as bus4, \
            GroundLink.connect(sysid=None, endpoint=router) as link:
        seen = set()

        def both():
            bus3.send(heartbeat_frame(encoder(3, 1)), "HEARTBEAT")
            bus4.send(heartbeat_frame(encoder(4, 1)), "HEARTBEAT")
            m = link.recv_match(type="HEARTBEAT", blocking=True, timeout=0.05)
            if m:
                seen.add(m.get_srcSystem())
            return seen == {3, 4}

        wait_until(both)
        link.target_system = 4
        link.mav.command_long_send(4, 1, mavlink2.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0, 0)
        (cmd,) = parse_frames(wait_until(bus4.drain))
        assert cmd.command == mavlink2.MAV_CMD_NAV_LAND
        assert bus3.drain() == []


def test_that_liveliness_follows_a_vehicle_that_closes(router):
    with bus_session(Mode.CLIENT, connect=[router]) as ground:
        with FleetWatcher(ground) as watcher:
            early = VehicleBus.connect(sysid=5, endpoint=router)
            try:
                assert wait_until(lambda: watcher.poll()) == [VehicleEvent(5, True)]
                with VehicleBus.connect(sysid=6, endpoint=router):
                    assert wait_until(lambda: watcher.poll()) == [VehicleEvent(6, True)]
                    assert watcher.vehicles() == [5, 6]
                    assert answered_list(ground) == [5, 6]
                assert wait_until(lambda: watcher.poll()) == [VehicleEvent(6, False)]
                assert answered_list(ground) == [5]
            finally:
                early.close()
            assert wait_until(lambda: watcher.poll()) == [VehicleEvent(5, False)]
            assert answered_list(ground) == []
        # A watcher opened later reports the vehicles already alive (history).
        with VehicleBus.connect(sysid=9, endpoint=router), FleetWatcher(ground) as late:
            assert wait_until(lambda: late.poll()) == [VehicleEvent(9, True)]


def test_that_an_unanswered_vehicle_list_is_not_taken_for_an_empty_or_short_one(processes):
    """A router too slow to answer (here: stopped) ends zenoh's liveliness query on a Timeout
    reply. That is not "no vehicle": list_vehicles says so, and picking "the only vehicle"
    waits for a complete answer rather than taking the first one heard."""
    from mavreact.bus.ground_connect import pick_vehicle
    from mavreact.errors import OperationFailed

    endpoint, router_proc = start_router(processes)
    with bus_session(Mode.CLIENT, connect=[endpoint]) as ground, \
            VehicleBus.connect(sysid=5, endpoint=endpoint), VehicleBus.connect(sysid=6, endpoint=endpoint):
        assert wait_until(lambda: answered_list(ground) == [5, 6])
        router_proc.send_signal(signal.SIGSTOP)
        try:
            with pytest.raises(DiscoveryIncomplete, match="Timeout"):
                list_vehicles(ground, timeout_s=0.3)
            with pytest.raises(OperationFailed, match="did not answer the vehicle list"):
                pick_vehicle(ground, "mavreact", None, timeout_s=1.0, where="zenoh")
        finally:
            router_proc.send_signal(signal.SIGCONT)
        with pytest.raises(Exception, match="2 vehicles"):
            pick_vehicle(ground, "mavreact", None, timeout_s=5.0, where="zenoh")


VEHICLE_SCRIPT = textwrap.dedent("""
    import sys, time
    from mavreact.bus.vehicle_bus import VehicleBus
    bus = VehicleBus.connect(sysid=int(sys.argv[1]), endpoint=sys.argv[2])
    print("vehicle up", flush=True)
    time.sleep(60)
""")


def test_that_liveliness_disappears_when_the_vehicle_process_dies(router, processes):
    proc = processes.start(sys.executable, "-c", VEHICLE_SCRIPT, "11", router, name="vehicle")
    with bus_session(Mode.CLIENT, connect=[router]) as ground, FleetWatcher(ground) as watcher:
        wait_for_log(processes, proc, "vehicle up")
        assert wait_until(lambda: watcher.poll()) == [VehicleEvent(11, True)]
        proc.send_signal(signal.SIGKILL)  # no close, no goodbye: the router sees the link drop
        proc.wait(5)
        assert wait_until(lambda: watcher.poll(), timeout_s=5) == [VehicleEvent(11, False)]
        assert answered_list(ground) == []


def test_that_the_bridge_exposes_one_vehicle_over_udp(router, processes):
    port = free_udp_port()
    with VehicleBus.connect(sysid=1, endpoint=router) as bus:
        proc = processes.mavreact("bridge", "--zenoh", router, "--udp", f"udpin:127.0.0.1:{port}")
        wait_for_log(processes, proc, "bridge: vehicle 1")
        gcs = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190)
        gcs.mav = mavlink2.MAVLink(gcs, srcSystem=255, srcComponent=190)
        try:
            def heard():
                gcs.mav.heartbeat_send(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                return gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=0.05)
            hb = pump_heartbeats(bus, encoder(1, 1), heard)
            assert hb.get_srcSystem() == 1 and hb.type == mavlink2.MAV_TYPE_QUADROTOR

            # A signed frame crosses the bridge byte for byte (signing holds end to end).
            signer = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
            signer.signing.secret_key = bytes(range(32))
            signer.signing.sign_outgoing = True
            signer.signing.link_id = 1
            signer.signing.timestamp = 1_000_000
            cmd = mavlink2.MAVLink_command_long_message(1, 1, mavlink2.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0, 0)
            signed = bytes(cmd.pack(signer))
            hb_frame = heartbeat_frame(encoder(255, 190))
            gcs.write(hb_frame + signed)  # two frames in one datagram: split at the boundary

            def got_signed():
                return signed in [f for f in bus.drain() if f != hb_frame] and True
            wait_until(got_signed)
            verifier = mavlink2.MAVLink(None)
            verifier.signing.secret_key = bytes(range(32))
            (msg,) = verifier.parse_buffer(signed)
            assert msg.get_signed() and msg.command == mavlink2.MAV_CMD_NAV_LAND
        finally:
            gcs.close()


def test_that_the_bridge_asks_for_a_gcs_links_rates_and_gives_the_defaults_back(router, processes):
    """The bus link streams the fleet profile; a ground station on the bridge's UDP side expects
    a PX4 GCS link's rates: the bridge asks for them (SET_MESSAGE_INTERVAL, from component 240)
    and, when it stops, gives the link's defaults back (interval 0)."""
    port = free_udp_port()
    with VehicleBus.connect(sysid=1, endpoint=router) as bus:
        proc = processes.mavreact("bridge", "--zenoh", router, "--udp", f"udpin:127.0.0.1:{port}", "--sysid", "1")
        wait_for_log(processes, proc, "bridge: vehicle 1")
        asked: dict[int, list[float]] = {}

        def commands(count):
            for m in parse_frames(bus.drain()):
                if m.get_type() == "COMMAND_LONG" and m.command == mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL:
                    assert (m.get_srcSystem(), m.get_srcComponent(), m.target_system) == (255, 240, 1)
                    asked.setdefault(int(m.param1), []).append(m.param2)
            return sum(map(len, asked.values())) >= count
        wait_until(lambda: commands(1) and asked.get(mavlink2.MAVLINK_MSG_ID_ATTITUDE))
        assert asked[mavlink2.MAVLINK_MSG_ID_ATTITUDE] == [20_000.0]  # the GCS link's 50 Hz
        assert mavlink2.MAVLINK_MSG_ID_HEARTBEAT not in asked
        first = sum(map(len, asked.values()))
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=10)
        wait_until(lambda: commands(2 * first))
        assert all(intervals[-1] == 0 for intervals in asked.values())  # the defaults back


def test_that_the_bridge_refuses_to_guess_among_several_vehicles(router, processes):
    with VehicleBus.connect(sysid=1, endpoint=router), VehicleBus.connect(sysid=2, endpoint=router):
        proc = processes.mavreact("bridge", "--zenoh", router, "--udp", f"udpin:127.0.0.1:{free_udp_port()}")
        proc.wait(15)
    assert proc.returncode == 2
    log = processes.log(proc).strip()
    assert log == "mavreact bridge: error: several vehicles on fleet 'mavreact' (1, 2): pick one with --sysid"


@pytest.mark.parametrize("args, message", [
    (["--listen", "nonsense"], "zenoh endpoint 'nonsense' must look like tcp/HOST:PORT"),
    (["--config", "/nonexistent/router.json5"], "zenoh config /nonexistent/router.json5: no such file"),
])
def test_that_the_router_rejects_bad_input_in_one_line(processes, args, message):
    proc = processes.mavreact("router", *args)
    proc.wait(15)
    log = processes.log(proc).strip()
    assert proc.returncode == 2 and len(log.splitlines()) == 1 and message in log


def test_that_a_client_without_a_router_gets_one_line(processes):
    port = free_tcp_port()
    proc = processes.mavreact("bridge", "--zenoh", f"tcp/127.0.0.1:{port}", "--udp", "udpin:127.0.0.1:0")
    proc.wait(15)
    log = processes.log(proc).strip()
    assert proc.returncode == 2 and len(log.splitlines()) == 1
    assert f"cannot reach a zenoh router at tcp/127.0.0.1:{port}" in log


def free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def test_that_signing_holds_end_to_end_over_the_bus(router):
    key = bytes(range(1, 33))
    with VehicleBus.connect(sysid=1, endpoint=router) as bus, GroundLink.connect(sysid=1, endpoint=router) as link:
        link.setup_signing(key, sign_outgoing=True, link_id=3)
        time.sleep(0.2)
        link.mav.command_long_send(1, 1, mavlink2.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0, 0)
        (frame,) = wait_until(bus.drain)
    good = mavlink2.MAVLink(None)
    good.signing.secret_key = key
    (msg,) = good.parse_buffer(frame)
    assert msg.get_type() == "COMMAND_LONG" and msg.get_signed() and msg.get_link_id() == 3
    wrong = mavlink2.MAVLink(None)
    wrong.signing.secret_key = bytes(32)
    with pytest.raises(mavlink2.MAVError, match="Invalid signature"):
        wrong.parse_buffer(frame)


@pytest.mark.slow
def test_that_a_real_controller_flies_over_the_bus(router, processes, instance):
    """sitl + controller with the bus link: heartbeat, arm and the ack travel over zenoh only."""
    # Real time: the vehicle disarms itself a few sim seconds after arming on the ground,
    # which at --speed max could pass before the next (1 Hz, wall clock) heartbeat.
    processes.mavreact("sitl", "--instance", str(instance), "--speed", "1")
    gcs_port = free_udp_port()
    ctl = processes.mavreact("controller", "--instance", str(instance), "--gcs", f"127.0.0.1:{gcs_port}",
                             "--api", "none", "--zenoh", router)
    sysid = 1 + instance % 255
    wait_for_log(processes, ctl, f"controller instance {instance} sysid {sysid}")
    with GroundLink.connect(sysid=sysid, endpoint=router) as link, FleetWatcher(link.session) as watcher:
        assert wait_until(watcher.poll, timeout_s=10) == [VehicleEvent(sysid, True)]
        hb = link.wait_heartbeat(timeout=10)
        assert hb is not None and hb.get_srcSystem() == sysid and hb.autopilot == mavlink2.MAV_AUTOPILOT_PX4
        wait_until(lambda: link.recv_match(type="ATTITUDE", blocking=True, timeout=0.1), timeout_s=10)

        def armed():
            link.mav.command_long_send(sysid, 1, mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
            ack = link.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.5)
            return ack if ack is not None and ack.result == mavlink2.MAV_RESULT_ACCEPTED else None
        ack = wait_until(armed, timeout_s=10)
        assert ack.command == mavlink2.MAV_CMD_COMPONENT_ARM_DISARM
        hb = wait_until(lambda: (m := link.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5))
                        and m.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED and m, timeout_s=10)
        assert hb.get_srcSystem() == sysid

        ctl.send_signal(signal.SIGTERM)  # a clean stop drops the token
        assert ctl.wait(15) == 0
        assert wait_until(watcher.poll, timeout_s=10) == [VehicleEvent(sysid, False)]
