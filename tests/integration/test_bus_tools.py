"""The ground tools over the zenoh bus: one real vehicle (sitl + ``controller --zenoh``) behind
a real router; ``mavreact arm|disarm``, ``mission upload|download`` and ``dashboard`` run as
users run them, with ``--zenoh ENDPOINT`` instead of ``--connect``, and what they did is
checked on the vehicle's own telemetry read independently over the bus."""
from __future__ import annotations

import subprocess
import sys
import time

import pytest
from bus_helpers import start_router
from conftest import REPO, Processes, allocate_instance
from pymavlink.dialects.v20 import common as mavlink2
from vehicle_helpers import start_pair, sysid_of

from mavreact.bus.ground_link import GroundLink
from mavreact.mission.files import load_mission

pytestmark = [pytest.mark.integration, pytest.mark.slow]


@pytest.fixture(scope="module")
def vehicle_on_bus(tmp_path_factory):
    """(router endpoint, sysid) of one vehicle on the bus; everything stopped at the end."""
    processes = Processes(tmp_path_factory.mktemp("bus-tools"))
    try:
        endpoint, _ = start_router(processes)
        instance = allocate_instance(1)
        start_pair(processes, instance, controller_args=("--zenoh", endpoint))
        sysid = sysid_of(instance)
        with GroundLink.connect(sysid=sysid, endpoint=endpoint) as link:
            assert link.wait_heartbeat(timeout=20) is not None, "the vehicle never spoke on the bus"
            # at --speed max the preflight auto-disarm (10 s of sim time) would beat the checks
            link.mav.param_set_send(sysid, 1, b"COM_DISARM_PRFLT", 600.0, mavlink2.MAV_PARAM_TYPE_REAL32)
            echo = link.recv_match(type="PARAM_VALUE", blocking=True, timeout=5,
                                   condition="PARAM_VALUE.param_id=='COM_DISARM_PRFLT'")
            assert echo is not None and echo.param_value == 600.0
        yield endpoint, sysid
    finally:
        processes.stop_all()


def mavreact(*args: str, timeout: float = 30.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mavreact", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=REPO)


def armed_state(endpoint: str, sysid: int) -> bool:
    """The armed flag of the vehicle's next HEARTBEAT, read over the bus."""
    with GroundLink.connect(sysid=sysid, endpoint=endpoint) as link:
        hb = link.recv_match(type="HEARTBEAT", blocking=True, timeout=5,
                             condition="HEARTBEAT.get_srcComponent()==1")
    assert hb is not None
    return bool(hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)


def test_that_arm_and_disarm_over_the_bus_change_the_vehicle(vehicle_on_bus):
    endpoint, sysid = vehicle_on_bus
    assert not armed_state(endpoint, sysid)
    done = mavreact("arm", "--zenoh", endpoint)  # the only vehicle on the bus: no --sysid needed
    assert done.returncode == 0, done.stderr
    assert f"vehicle {sysid}: COMPONENT_ARM_DISARM: ACCEPTED" in done.stdout
    assert armed_state(endpoint, sysid)
    done = mavreact("disarm", "--zenoh", endpoint, "--sysid", str(sysid))
    assert done.returncode == 0, done.stderr
    assert not armed_state(endpoint, sysid)


def test_that_a_missing_vehicle_or_router_is_one_line_and_nonzero(vehicle_on_bus):
    endpoint, sysid = vehicle_on_bus
    other = 1 + sysid % 255
    done = mavreact("arm", "--zenoh", endpoint, "--sysid", str(other), "--wait", "1")
    assert done.returncode == 1
    assert done.stderr.strip().splitlines() == [
        f"mavreact arm: error: no vehicle with sysid {other} on zenoh {endpoint} within 1 s (there: sysid "
        f"{sysid}); check --sysid"]
    done = mavreact("arm", "--zenoh", endpoint, "--connect", "udpout:127.0.0.1:9")
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1
    assert "Traceback" not in done.stderr


def test_that_a_mission_uploaded_over_the_bus_downloads_back_the_same(vehicle_on_bus, tmp_path):
    endpoint, sysid = vehicle_on_bus
    source = REPO / "mission_files" / "square.waypoints"
    done = mavreact("mission", "upload", str(source), "--zenoh", endpoint)
    assert done.returncode == 0, done.stderr
    assert f"uploaded {len(load_mission(source))} items" in done.stdout
    back = tmp_path / "back.waypoints"
    done = mavreact("mission", "download", str(back), "--zenoh", endpoint, "--sysid", str(sysid))
    assert done.returncode == 0, done.stderr

    def wire(items):
        return [(it.seq, it.frame, it.command, it.autocontinue, *it.to_wire(), it.z, it.param1, it.param2)
                for it in items]
    assert wire(load_mission(back)) == wire(load_mission(source))


def test_that_the_dashboard_over_the_bus_lists_the_vehicle(vehicle_on_bus):
    endpoint, sysid = vehicle_on_bus
    t0 = time.monotonic()
    done = mavreact("dashboard", "--zenoh", endpoint, "--duration", "2.5")
    assert done.returncode == 0, done.stderr
    assert time.monotonic() - t0 < 15
    lines = done.stdout.splitlines()
    assert f"vehicle {sysid} joined the bus" in lines
    status = [line for line in lines if line.startswith(f"V{sysid} ")]
    assert status, done.stdout
    assert " disarmed " in status[-1] and "link=ok" in status[-1]


def test_that_a_drained_ground_link_does_not_stay_readable(vehicle_on_bus):
    # the dashboard select()s on link.fd: once every frame is read it must sleep, not spin
    import select

    from bus_helpers import encoder, heartbeat_frame, wait_until

    from mavreact.bus.vehicle_bus import VehicleBus

    endpoint, sysid = vehicle_on_bus
    quiet = 1 + (sysid + 100) % 255  # a vehicle id nobody else uses on this router
    with VehicleBus.connect(sysid=quiet, endpoint=endpoint) as bus, \
            GroundLink.connect(sysid=quiet, endpoint=endpoint) as link:
        frame = heartbeat_frame(encoder(quiet, 1))

        def heard():
            bus.send(frame, "HEARTBEAT")
            return link.recv_match(type="HEARTBEAT", blocking=True, timeout=0.05)
        wait_until(heard)
        for _ in range(5):
            bus.send(frame, "HEARTBEAT")
        wait_until(lambda: select.select([link.fd], [], [], 0.5)[0])
        time.sleep(0.2)  # all five delivered
        count = 0
        while link.recv_msg() is not None:
            count += 1
        assert count >= 1
        assert select.select([link.fd], [], [], 0.2)[0] == []
