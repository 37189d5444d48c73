"""MAVSDK-Python's ``offboard_attitude`` example followed by ``land()``, in our own words, against
a real ``mavreact up --no-bus``: hover at 70 % thrust (hover is about 50 %) until the climb is
past 10 m/s (about 3 s), stop offboard (Hold) and land. The vehicle brakes (never climbs past
the apex its climb reaches braked by gravity against the least thrust, ``MPC_THR_MIN``), never
tilts past ``MPC_TILTMAX_AIR``, says no attitude failure, and lands within ``LAND_WITHIN_M`` of
where offboard stopped. It used to turn over, climb to about 310 m and land 100 m away."""
from __future__ import annotations

import asyncio
import math
import time

import pytest
from conftest import free_udp_port

mavsdk = pytest.importorskip("mavsdk.asyncio", reason="MAVSDK-Python >= 4 (pip install mavsdk, the test extra)")
pytestmark = [pytest.mark.integration, pytest.mark.slow]

SPEED = 10  # sim time runs this many times faster than MAVSDK's wall clock
TILT_MAX_DEG = 45.0  # MPC_TILTMAX_AIR
TILT_SLACK_DEG = 5.0
LAND_WITHIN_M = 3.0
G = 9.81
THRUST_MIN_OVER_WEIGHT = 0.12 / 0.504  # MPC_THR_MIN of full thrust, full thrust about twice the weight


async def _wait_for(what: str, predicate, timeout_s: float = 30.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if await predicate():
            return
        await asyncio.sleep(0.02)
    raise AssertionError(f"timed out waiting for {what}")


async def _flow(instance: int) -> dict:
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.offboard import Attitude, OffboardAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
    config = mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION)
    async with mavsdk.Mavsdk(config) as sdk:
        await sdk.add_any_connection(f"udpin://0.0.0.0:{14540 + instance}")
        system = await sdk.first_autopilot(timeout_s=20.0)
        assert system is not None, "MAVSDK found no autopilot"
        telemetry, action, offboard = TelemetryAsync(system), ActionAsync(system), OffboardAsync(system)

        async def armable():
            h = await telemetry.health()
            return h.is_global_position_ok and h.is_home_position_ok and h.is_armable
        await _wait_for("a position estimate", armable)
        out = {"tilt_deg": 0.0, "apex_m": -math.inf, "texts": []}
        done = asyncio.Event()

        async def watch_attitude():
            async for e in telemetry.subscribe_attitude_euler():
                tilt = math.degrees(math.acos(max(-1.0, min(1.0, math.cos(math.radians(e.roll_deg))
                                                              * math.cos(math.radians(e.pitch_deg))))))
                if out.get("stopped_at") is not None:
                    out["tilt_deg"] = max(out["tilt_deg"], tilt)
                if done.is_set():
                    return

        async def watch_texts():
            async for t in telemetry.subscribe_status_text():
                out["texts"].append(t.text)
                if done.is_set():
                    return

        watchers = [asyncio.create_task(watch_attitude()), asyncio.create_task(watch_texts())]
        await action.arm()
        await offboard.set_attitude(Attitude(0.0, 0.0, 0.0, 0.0))
        await offboard.start()
        await offboard.set_attitude(Attitude(0.0, 0.0, 0.0, 0.7))

        async def fast_climb():
            pv = await telemetry.position_velocity_ned()
            return -pv.velocity.down_m_s > 10.0
        await _wait_for("a climb past 10 m/s at 70 % thrust", fast_climb)
        pv = await telemetry.position_velocity_ned()
        out["stopped_at"] = (pv.position.north_m, pv.position.east_m, pv.position.down_m)
        out["climb_m_s"] = -pv.velocity.down_m_s
        await offboard.stop()

        async def out_of_offboard():
            return (await telemetry.flight_mode()).name != "OFFBOARD"
        await _wait_for("Hold", out_of_offboard, 10.0)
        samples = 0
        async for pv in telemetry.subscribe_position_velocity_ned():  # fresh samples: the vehicle brakes
            samples += 1
            if samples == 2:
                out["braking_from"] = (-pv.position.down_m, -pv.velocity.down_m_s)
                break
        await action.land()
        landed_xy = None
        deadline = time.monotonic() + 90.0
        async for pv in telemetry.subscribe_position_velocity_ned():
            out["apex_m"] = max(out["apex_m"], -pv.position.down_m)
            if not await telemetry.armed():
                landed_xy = (pv.position.north_m, pv.position.east_m)
                break
            assert time.monotonic() < deadline, "not landed and disarmed within 90 s"
        out["landed_xy"] = landed_xy
        done.set()
        for w in watchers:
            w.cancel()
    return out


def test_that_land_after_a_fast_offboard_attitude_climb_brakes_upright_and_lands_below(processes, instance):
    processes.mavreact("up", "--no-bus", "--speed", str(SPEED), "--instance", str(instance),
                       "--gcs-port", str(free_udp_port()), "--log-dir", str(processes.tmp))
    out = asyncio.run(asyncio.wait_for(_flow(instance), 180))
    n0, e0, d0 = out["stopped_at"]
    h, v = out["braking_from"]
    v = max(v, 0.0)
    # the climb braked by gravity against the least thrust, after the motors' response (0.15 s)
    apex_bound = h + v * 0.15 + v * v / (2 * G * (1.0 - THRUST_MIN_OVER_WEIGHT)) + 1.0
    print(f"offboard stopped at {-d0:.1f} m climbing {out['climb_m_s']:.1f} m/s, braking from {h:.1f} m at "
          f"{v:.1f} m/s; apex {out['apex_m']:.1f} m "
          f"(bound {apex_bound:.1f}), tilt {out['tilt_deg']:.1f} deg, landed at {out['landed_xy']}")
    assert out["apex_m"] <= apex_bound
    assert out["tilt_deg"] <= TILT_MAX_DEG + TILT_SLACK_DEG
    assert math.dist(out["landed_xy"], (n0, e0)) <= LAND_WITHIN_M
    assert not [t for t in out["texts"] if "Attitude failure" in t], out["texts"]
