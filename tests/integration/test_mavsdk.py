"""MAVSDK (Python ``mavsdk`` >= 4, its C library through ctypes, no mavsdk_server) drives the
real controller over the offboard API link as users run it: MAVSDK listens on
``udpin://0.0.0.0:14540+i``, the vehicle sends there from 14580+i. It reads telemetry,
uploads a two-waypoint mission, arms, starts it and sees ``mission_progress`` reach the end,
with the vehicle at the last waypoint."""
from __future__ import annotations

import asyncio
import math

import pytest
from conftest import free_udp_port

from sitl.geodesy import DEFAULT_HOME, Home, geodetic_to_ned

mavsdk = pytest.importorskip("mavsdk.asyncio", reason="MAVSDK-Python >= 4 (pip install mavsdk, the test extra)")
pytestmark = [pytest.mark.integration, pytest.mark.slow]

HOME = Home(*DEFAULT_HOME)
NORTH_DEG = 0.0002  # ~22 m north of home


async def _fly(instance: int) -> dict:
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    config = mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION)
    out = {}
    async with mavsdk.Mavsdk(config) as sdk:
        await sdk.add_any_connection(f"udpin://0.0.0.0:{14540 + instance}")
        system = await sdk.first_autopilot(timeout_s=20.0)
        assert system is not None, "MAVSDK found no autopilot"
        out["sysid"] = await system.get_system_id()
        telemetry, mission, action = TelemetryAsync(system), MissionAsync(system), ActionAsync(system)
        async for pos in telemetry.subscribe_position():
            if math.isfinite(pos.latitude_deg):
                out["start"] = pos
                break
        items = [MissionItem(HOME.lat_deg, HOME.lon_deg, 5.0, 5.0, True),
                 MissionItem(HOME.lat_deg + NORTH_DEG, HOME.lon_deg, 5.0, 5.0, False)]
        await mission.set_return_to_launch_after_mission(False)
        await mission.upload_mission(MissionPlan(items))
        await action.arm()
        await mission.start_mission()
        progress = []
        async for p in mission.subscribe_mission_progress():
            progress.append((p.current, p.total))
            if p.current == p.total:
                break
        out["progress"] = progress
        out["finished"] = await mission.is_mission_finished()
        # GLOBAL_POSITION_INT comes at 10 Hz of wall time, seconds of flight apart at --speed
        # max: take a few fresh samples after the end (the vehicle holds at the last item)
        samples = 0
        async for pos in telemetry.subscribe_position():
            out["end"] = pos
            samples += 1
            if samples >= 5:
                break
    return out


def test_that_mavsdk_reads_telemetry_and_flies_a_mission(processes, instance):
    processes.mavreact("sitl", "--instance", str(instance), "--speed", "max")
    processes.mavreact("controller", "--instance", str(instance),
                       "--gcs", f"127.0.0.1:{18570 + instance},127.0.0.1:{free_udp_port()}")
    result = asyncio.run(asyncio.wait_for(_fly(instance), 60))
    assert result["sysid"] == 1 + instance % 255
    start = result["start"]
    assert abs(start.latitude_deg - HOME.lat_deg) < 1e-6 and abs(start.relative_altitude_m) < 0.2
    assert result["progress"][-1] == (2, 2) and result["finished"]
    end = result["end"]
    n, e, d = geodetic_to_ned(end.latitude_deg, end.longitude_deg, HOME.alt_m + end.relative_altitude_m, HOME)
    target_n = geodetic_to_ned(HOME.lat_deg + NORTH_DEG, HOME.lon_deg, HOME.alt_m, HOME)[0]
    assert math.hypot(n - target_n, e) < 2.0 and abs(end.relative_altitude_m - 5.0) < 1.0


async def _fly_with_return(instance: int) -> dict:
    """MAVSDK's ``mission`` example's ending: return to launch after the mission (MAVSDK appends
    the NAV_RETURN_TO_LAUNCH item); the mission reads as finished once the return is handed over."""
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
    config = mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION)
    async with mavsdk.Mavsdk(config) as sdk:
        await sdk.add_any_connection(f"udpin://0.0.0.0:{14540 + instance}")
        system = await sdk.first_autopilot(timeout_s=20.0)
        assert system is not None, "MAVSDK found no autopilot"
        mission, action, raw = MissionAsync(system), ActionAsync(system), MissionRawAsync(system)
        items = [MissionItem(HOME.lat_deg, HOME.lon_deg, 5.0, 5.0, True),
                 MissionItem(HOME.lat_deg + NORTH_DEG, HOME.lon_deg, 5.0, 5.0, False)]
        await mission.set_return_to_launch_after_mission(True)
        await mission.upload_mission(MissionPlan(items))
        uploaded = await raw.download_mission()
        await action.arm()
        await mission.start_mission()
        progress = []
        async for p in mission.subscribe_mission_progress():
            progress.append((p.current, p.total))
            if p.current == p.total:
                break
        deadline = asyncio.get_running_loop().time() + 30.0
        while not await mission.is_mission_finished():
            assert asyncio.get_running_loop().time() < deadline, "the mission never read as finished"
            await asyncio.sleep(0.05)
    return {"progress": progress, "commands": [it.command for it in uploaded]}


def test_that_a_mission_returning_to_launch_reads_as_finished(processes, instance):
    processes.mavreact("sitl", "--instance", str(instance), "--speed", "max")
    processes.mavreact("controller", "--instance", str(instance),
                       "--gcs", f"127.0.0.1:{18570 + instance},127.0.0.1:{free_udp_port()}")
    result = asyncio.run(asyncio.wait_for(_fly_with_return(instance), 60))
    assert result["commands"][-1] == 20  # MAVSDK appended NAV_RETURN_TO_LAUNCH
    assert result["progress"][-1] == (2, 2)
