"""MAVSDK's own ``mission_raw.import_qgroundcontrol_mission`` of a corpus ``.plan`` with a survey
(MAVSDK's test plan, QGroundControl's survey items inside), uploaded to a real ``mavreact up
--no-bus`` and flown to its end: the survey's generated items, camera items included, load,
fly and are reported done through ``mission_progress``."""
from __future__ import annotations

import asyncio
import os
from pathlib import Path

import pytest
from conftest import REPO, free_udp_port

mavsdk = pytest.importorskip("mavsdk.asyncio", reason="MAVSDK-Python >= 4 (pip install mavsdk, the test extra)")
pytestmark = [pytest.mark.integration, pytest.mark.slow]
# beside the repository in the team's workspace; MAVREACT_MISSIONS_CORPUS names it from a worktree elsewhere
PLAN = (Path(os.environ.get("MAVREACT_MISSIONS_CORPUS", REPO.parent / "shared" / "missions-corpus"))
        / "mavlink__MAVSDK__cpp__src__mavsdk__plugins__mission_raw__test_plans__qgroundcontrol_sample_with_survey.plan")


async def _import_and_fly(instance: int) -> dict:
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
    config = mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION)
    async with mavsdk.Mavsdk(config) as sdk:
        await sdk.add_any_connection(f"udpin://0.0.0.0:{14540 + instance}")
        system = await sdk.first_autopilot(timeout_s=30.0)
        assert system is not None, "MAVSDK found no autopilot"
        mission_raw, action = MissionRawAsync(system), ActionAsync(system)
        imported = await mission_raw.import_qgroundcontrol_mission(str(PLAN))
        await mission_raw.upload_mission(imported.mission_items)
        back = await mission_raw.download_mission()
        from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
        async for health in TelemetryAsync(system).subscribe_health():
            if health.is_armable:
                break
        await action.arm()
        await mission_raw.start_mission()
        progress = []
        async for p in mission_raw.subscribe_mission_progress():
            progress.append((p.current, p.total))
            if p.total and p.current == p.total:
                break
    return {"imported": imported, "back": back, "progress": progress}


@pytest.mark.skipif(not PLAN.is_file(), reason=f"the mission corpus is not here ({PLAN.parent})")
def test_that_mavsdk_imports_a_qgc_survey_plan_and_the_vehicle_flies_it(processes, instance):
    processes.mavreact("up", "--no-bus", "--speed", "max", "--instance", str(instance),
                       "--gcs-port", str(free_udp_port()))
    result = asyncio.run(asyncio.wait_for(_import_and_fly(instance), 240))
    items = result["imported"].mission_items
    assert {it.command for it in items} >= {530, 16, 206}  # camera mode, the survey's waypoints and trigger
    assert [(it.seq, it.command, it.x, it.y) for it in result["back"]] == [(it.seq, it.command, it.x, it.y)
                                                                            for it in items]
    assert result["progress"][-1] == (len(items), len(items))
