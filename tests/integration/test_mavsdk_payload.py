"""MAVSDK's camera and gimbal plugins (Python ``mavsdk`` >= 4, the C library, as
MAVSDK-Python's camera and gimbal examples use them) against the real controller: MAVSDK
finds the camera component (compid 100) from its heartbeat and CAMERA_INFORMATION, takes a
photo and reports its geotag (CaptureInfo); it finds the gimbal manager (protocol v2) from
GIMBAL_MANAGER_INFORMATION, takes control, sets angles and reads them back from
GIMBAL_DEVICE_ATTITUDE_STATUS. Its gripper plugin releases and its winch plugin pays out line,
read back from WINCH_STATUS."""
from __future__ import annotations

import asyncio
import math

import pytest
from conftest import free_udp_port

from sitl.geodesy import DEFAULT_HOME

mavsdk = pytest.importorskip("mavsdk.asyncio", reason="MAVSDK-Python >= 4 (pip install mavsdk, the test extra)")
pytestmark = [pytest.mark.integration, pytest.mark.slow]


async def _first(agen, pred, what: str, timeout_s: float = 60.0):
    async def scan():
        async for item in agen:
            if pred(item):
                return item
    try:
        return await asyncio.wait_for(scan(), timeout_s)
    except TimeoutError:
        raise AssertionError(f"MAVSDK: no {what} within {timeout_s} s") from None


async def _flows(instance: int) -> dict:
    from mavsdk.asyncio.plugins.camera import CameraAsync
    from mavsdk.asyncio.plugins.gimbal import (
        ControlMode,
        GimbalAsync,
        GimbalMode,
        SendMode,
    )

    out = {}
    config = mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION)
    async with mavsdk.Mavsdk(config) as sdk:
        await sdk.add_any_connection(f"udpin://0.0.0.0:{14540 + instance}")
        system = await sdk.first_autopilot(timeout_s=30.0)
        assert system is not None, "MAVSDK found no autopilot"
        camera, gimbal = CameraAsync(system), GimbalAsync(system)

        cameras = await _first(camera.subscribe_camera_list(), lambda cl: len(cl.cameras) > 0, "camera")
        cam = cameras.cameras[0]
        out["camera"] = (cam.component_id, cam.model_name, cam.horizontal_resolution_px)
        captures = camera.subscribe_capture_info()
        waiting = asyncio.ensure_future(_first(captures, lambda c: True, "capture info"))
        await asyncio.sleep(0.2)
        await camera.take_photo(cam.component_id)
        info = await waiting
        out["capture"] = (info.component_id, info.index, info.is_success, info.position.latitude_deg,
                          info.position.longitude_deg)

        gimbals = await _first(gimbal.subscribe_gimbal_list(), lambda gl: len(gl.gimbals) > 0, "gimbal")
        gid = gimbals.gimbals[0].gimbal_id
        out["gimbal"] = (gid, gimbals.gimbals[0].gimbal_manager_component_id)
        await gimbal.take_control(gid, ControlMode.PRIMARY)
        await gimbal.set_angles(gid, 0.0, -30.0, 20.0, GimbalMode.YAW_FOLLOW, SendMode.ONCE)
        att = await _first(gimbal.subscribe_attitude(),
                           lambda a: abs(a.euler_angle_forward.pitch_deg + 30.0) < 0.5
                           and abs(a.euler_angle_forward.yaw_deg - 20.0) < 0.5, "gimbal at -30/20 deg")
        out["attitude"] = (att.euler_angle_forward.pitch_deg, att.euler_angle_forward.yaw_deg)
        status = await _first(gimbal.subscribe_control_status(), lambda s: int(s.control_mode) == 1,
                              "primary control (GIMBAL_MANAGER_STATUS)")
        out["control"] = int(status.control_mode)

        from mavsdk.asyncio.plugins.gripper import GripperAsync
        from mavsdk.asyncio.plugins.winch import WinchAsync
        gripper, winch = GripperAsync(system), WinchAsync(system)
        await gripper.release(1)
        await winch.relative_length_control(1, 2.0, 0.5)  # 2 m of line at 0.5 m/s
        st = await _first(winch.subscribe_status(), lambda s: abs(s.line_length_m - 2.0) < 1e-3, "winch at 2 m")
        out["winch"] = st.line_length_m
    return out


def test_that_mavsdk_takes_a_photo_and_points_the_gimbal(processes, instance):
    processes.mavreact("sitl", "--instance", str(instance), "--speed", "max")
    processes.mavreact("controller", "--instance", str(instance),
                       "--gcs", f"127.0.0.1:{18570 + instance},127.0.0.1:{free_udp_port()}")
    out = asyncio.run(asyncio.wait_for(_flows(instance), 240))
    assert out["camera"] == (100, "sim-camera-20mp", 5472)
    comp, index, ok, lat, lon = out["capture"]
    assert (comp, index, ok) == (100, 0, True)
    assert lat == pytest.approx(DEFAULT_HOME[0], abs=1e-6) and lon == pytest.approx(DEFAULT_HOME[1], abs=1e-6)
    assert out["gimbal"] == (1, 1)
    assert out["attitude"] == pytest.approx((-30.0, 20.0), abs=0.5)
    assert out["control"] == 1  # MAVSDK holds primary control (GIMBAL_MANAGER_STATUS)
    assert out["winch"] == pytest.approx(2.0)
    assert math.isfinite(lat)


async def _mission_with_payload(instance: int) -> dict:
    """MAVSDK's mission plugin with gimbal and camera actions (as MAVSDK 4.x's mission example
    writes them): it emits DO_GIMBAL_MANAGER_CONFIGURE / PITCHYAW and DO_SET_CAM_TRIGG_DIST items."""
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.camera import CameraAsync
    from mavsdk.asyncio.plugins.gimbal import GimbalAsync
    from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan

    lat, lon = DEFAULT_HOME[0], DEFAULT_HOME[1]
    north_30m = 30.0 / 111_195.0
    nan = float("nan")
    out = {"captures": []}
    config = mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION)
    async with mavsdk.Mavsdk(config) as sdk:
        await sdk.add_any_connection(f"udpin://0.0.0.0:{14540 + instance}")
        system = await sdk.first_autopilot(timeout_s=30.0)
        mission, action = MissionAsync(system), ActionAsync(system)
        camera, gimbal = CameraAsync(system), GimbalAsync(system)
        await _first(camera.subscribe_camera_list(), lambda cl: len(cl.cameras) > 0, "camera")

        async def collect():
            async for info in camera.subscribe_capture_info():
                out["captures"].append(info.index)
        collector = asyncio.ensure_future(collect())
        start = MissionItem(lat, lon, 10.0, 5.0, False, -45.0, 0.0, MissionItem.CameraAction.START_PHOTO_DISTANCE,
                            nan, nan, nan, nan, 5.0, MissionItem.VehicleAction.NONE)
        end = MissionItem(lat + north_30m, lon, 10.0, 5.0, False, nan, nan, MissionItem.CameraAction.STOP_PHOTO_DISTANCE,
                          nan, nan, nan, nan, nan, MissionItem.VehicleAction.NONE)
        await mission.set_return_to_launch_after_mission(False)
        await mission.upload_mission(MissionPlan([start, end]))
        await action.arm()
        await mission.start_mission()
        await _first(mission.subscribe_mission_progress(), lambda p: p.current == p.total, "mission end", 240)
        att = await _first(gimbal.subscribe_attitude(), lambda a: True, "gimbal attitude")
        out["pitch"] = att.euler_angle_forward.pitch_deg
        await asyncio.sleep(1.0)
        collector.cancel()
    return out


def test_that_a_mavsdk_mission_with_gimbal_and_camera_actions_is_flown_with_them(processes, instance):
    processes.mavreact("sitl", "--instance", str(instance), "--speed", "max")
    processes.mavreact("controller", "--instance", str(instance),
                       "--gcs", f"127.0.0.1:{18570 + instance},127.0.0.1:{free_udp_port()}")
    out = asyncio.run(asyncio.wait_for(_mission_with_payload(instance), 300))
    assert out["pitch"] == pytest.approx(-45.0, abs=0.5)
    caps = sorted(set(out["captures"]))
    assert caps == list(range(len(caps))) and 30 / 5 - 1 <= len(caps) <= 30 / 5 + 2  # one per 5 m over 30 m
