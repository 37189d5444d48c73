"""MAVSDK-Python's flight-mode example flows (offboard, orbit, follow-me, manual control),
written here in our own words, against a real ``mavreact up --no-bus`` vehicle. Each flow
ends landed and disarmed, so the flows of one test share one vehicle process; the outcome is
read from the vehicle's telemetry (position reached, speed capped, orbit radius within 0.5 m,
landed and disarmed).

MAVSDK's waits are wall-clock: the vehicle runs at ``SPEED`` times real time, so every wait
here is on a telemetry condition (with a generous wall-clock timeout), never a fixed sleep.
"""
from __future__ import annotations

import asyncio
import math
import time

import pytest
from conftest import free_udp_port

from sitl.geodesy import DEFAULT_HOME, Home, ned_to_geodetic

mavsdk = pytest.importorskip("mavsdk.asyncio", reason="MAVSDK-Python >= 4 (pip install mavsdk, the test extra)")
pytestmark = [pytest.mark.integration, pytest.mark.slow]

HOME = Home(*DEFAULT_HOME)
SPEED = 10  # sim time runs this many times faster than MAVSDK's wall clock


class Drone:
    """One MAVSDK system and the plugins the flows use."""

    def __init__(self, system) -> None:
        from mavsdk.asyncio.plugins.action import ActionAsync
        from mavsdk.asyncio.plugins.follow_me import FollowMeAsync
        from mavsdk.asyncio.plugins.manual_control import ManualControlAsync
        from mavsdk.asyncio.plugins.offboard import OffboardAsync
        from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
        self.system = system
        self.action, self.offboard = ActionAsync(system), OffboardAsync(system)
        self.telemetry, self.follow_me = TelemetryAsync(system), FollowMeAsync(system)
        self.manual = ManualControlAsync(system)

    async def ned(self):
        pv = await self.telemetry.position_velocity_ned()
        p, v = pv.position, pv.velocity
        return (p.north_m, p.east_m, p.down_m), (v.north_m_s, v.east_m_s, v.down_m_s)

    async def wait_for(self, what: str, predicate, timeout_s: float = 30.0, poll_s: float = 0.02):
        """Poll ``predicate(drone)`` (a coroutine function) until it returns a true value."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            result = await predicate(self)
            if result:
                return result
            await asyncio.sleep(poll_s)
        raise AssertionError(f"timed out waiting for {what}")

    async def at(self, target_ned_m, tol_m: float = 0.3, timeout_s: float = 30.0, still_m_s: float = 0.3):
        async def reached(d):
            p, v = await d.ned()
            return math.dist(p, target_ned_m) < tol_m and math.sqrt(sum(x * x for x in v)) < still_m_s
        await self.wait_for(f"the vehicle at {target_ned_m}", reached, timeout_s)

    async def takeoff(self, alt_m: float):
        await self.action.set_takeoff_altitude(alt_m)
        await self.action.arm()
        await self.action.takeoff()

        async def up(d):
            return abs((await d.telemetry.position()).relative_altitude_m - alt_m) < 0.3 \
                and (await d.telemetry.flight_mode()).name == "HOLD"
        await self.wait_for("the takeoff", up)

    async def land_and_disarm(self):
        await self.action.land()

        async def disarmed(d):  # EXTENDED_SYS_STATE comes at 1 Hz of wall time
            return not await d.telemetry.armed() and (await d.telemetry.landed_state()).name == "ON_GROUND"
        await self.wait_for("landed and disarmed", disarmed, 60.0)
        pos = await self.telemetry.position()
        # the EKF's height on the ground (baro noise and drift over a flight whose sim length
        # follows the wall clock): within a metre of home, where the truth is 0
        assert abs(pos.relative_altitude_m) < 1.0


async def _connect(instance: int):
    config = mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION)
    sdk = mavsdk.Mavsdk(config)
    await sdk.__aenter__()
    await sdk.add_any_connection(f"udpin://0.0.0.0:{14540 + instance}")
    system = await sdk.first_autopilot(timeout_s=20.0)
    assert system is not None, "MAVSDK found no autopilot"
    drone = Drone(system)

    async def ready(d):  # and armable: the EKF's pre-arm checks (GPS good for 10 s) have passed
        h = await d.telemetry.health()
        return h.is_global_position_ok and h.is_home_position_ok and h.is_armable
    await drone.wait_for("a position estimate", ready)
    return sdk, drone


def _start(processes, instance: int) -> None:
    processes.mavreact("up", "--no-bus", "--speed", str(SPEED), "--instance", str(instance),
                       "--gcs-port", str(free_udp_port()), "--log-dir", str(processes.tmp))


# ------------------------------------------------------------------ offboard flows
async def offboard_starts_20_of_20(d: Drone) -> list:
    """MAVSDK's start: one set-point, the mode switch a few ms later (disarmed, on the ground)."""
    from mavsdk.asyncio.plugins.offboard import OffboardError, PositionNedYaw
    here, _ = await d.ned()
    results = []
    for _ in range(20):
        await d.offboard.set_position_ned(PositionNedYaw(*here, 0.0))
        try:
            await d.offboard.start()
            results.append("ok")
        except OffboardError as exc:
            results.append(str(exc))
        await d.offboard.stop()
    return results


async def offboard_position_ned(d: Drone):
    from mavsdk.asyncio.plugins.offboard import PositionGlobalYaw, PositionNedYaw
    (n0, e0, z0), _ = await d.ned()
    await d.action.arm()
    await d.offboard.set_position_ned(PositionNedYaw(n0, e0, z0, 0.0))
    await d.offboard.start()
    for dn, de, dz, yaw in ((0, 0, -5, 0), (5, 0, -5, 90), (5, 5, -5, 180)):
        await d.offboard.set_position_ned(PositionNedYaw(n0 + dn, e0 + de, z0 + dz, yaw))
        await d.at((n0 + dn, e0 + de, z0 + dz))
    heading = (await d.telemetry.heading()).heading_deg
    assert abs((heading - 180.0 + 180.0) % 360.0 - 180.0) < 5.0
    # and back over the start, 3 m above home, as a global set-point (SET_POSITION_TARGET_GLOBAL_INT)
    lat, lon, _ = ned_to_geodetic(n0, e0, 0.0, HOME)
    await d.offboard.set_position_global(PositionGlobalYaw(lat, lon, 3.0, 0.0, PositionGlobalYaw.AltitudeType.REL_HOME))
    await d.at((n0, e0, z0 - 3.0))  # home is where it armed
    await d.offboard.stop()
    await d.land_and_disarm()


async def offboard_velocity_ned(d: Drone):
    from mavsdk.asyncio.plugins.offboard import VelocityNedYaw
    await d.action.arm()
    await d.offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
    await d.offboard.start()
    await d.offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, -2.0, 0.0))

    async def climbed(dr):
        return (await dr.telemetry.position()).relative_altitude_m > 4.0
    await d.wait_for("the climb", climbed)
    await d.offboard.set_velocity_ned(VelocityNedYaw(2.0, -1.0, 0.0, 0.0))

    async def cruising(dr):
        _, v = await dr.ned()
        return math.hypot(v[0] - 2.0, v[1] + 1.0) < 0.15 and abs(v[2]) < 0.15
    await d.wait_for("2 m/s north, 1 m/s west", cruising)
    await d.offboard.stop()
    await d.land_and_disarm()


async def offboard_velocity_body(d: Drone):
    from mavsdk.asyncio.plugins.offboard import VelocityBodyYawspeed
    await d.action.arm()
    await d.offboard.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 0.0))
    await d.offboard.start()
    await d.offboard.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, -2.0, 60.0))  # climb, turning right

    async def climbed(dr):
        return (await dr.telemetry.position()).relative_altitude_m > 4.0
    await d.wait_for("the climb", climbed)
    await d.offboard.set_velocity_body(VelocityBodyYawspeed(3.0, 0.0, 0.0, 0.0))  # straight ahead

    async def along_the_nose(dr):
        _, v = await dr.ned()
        heading = math.radians((await dr.telemetry.heading()).heading_deg)
        speed = math.hypot(v[0], v[1])
        return abs(speed - 3.0) < 0.15 and math.hypot(v[0] / max(speed, 1e-3) - math.cos(heading),
                                                       v[1] / max(speed, 1e-3) - math.sin(heading)) < 0.1
    await d.wait_for("3 m/s along the nose", along_the_nose)
    await d.offboard.stop()
    await d.land_and_disarm()


async def offboard_attitude(d: Drone):
    from mavsdk.asyncio.plugins.offboard import Attitude
    await d.action.arm()
    await d.offboard.set_attitude(Attitude(0.0, 0.0, 0.0, 0.0))
    await d.offboard.start()
    await d.offboard.set_attitude(Attitude(0.0, 0.0, 0.0, 0.6))  # above hover thrust: climbs

    async def climbed(dr):
        return (await dr.telemetry.position()).relative_altitude_m > 3.0
    await d.wait_for("the climb at 60 % thrust", climbed)
    await d.offboard.set_attitude(Attitude(15.0, 0.0, 0.0, 0.55))

    async def rolled(dr):
        e = await dr.telemetry.attitude_euler()
        return abs(e.roll_deg - 15.0) < 1.5 and abs(e.pitch_deg) < 1.5
    await d.wait_for("a 15 degree roll", rolled, 10.0)
    await d.offboard.set_attitude(Attitude(0.0, 0.0, 0.0, 0.5))
    await d.offboard.stop()  # hold where it is
    await d.land_and_disarm()


async def offboard_position_velocity_ned(d: Drone) -> dict:
    """The 50 m step with 1 m/s feed-forward: capped at MPC_XY_VEL_MAX, no altitude swing."""
    from mavsdk.asyncio.plugins.offboard import PositionNedYaw, VelocityNedYaw
    (n0, e0, z0), _ = await d.ned()
    await d.action.arm()
    await d.offboard.set_position_ned(PositionNedYaw(n0, e0, z0, 0.0))
    await d.offboard.start()
    await d.offboard.set_position_velocity_ned(PositionNedYaw(n0, e0, z0 - 10.0, 0.0),
                                               VelocityNedYaw(0.0, 0.0, -1.0, 0.0))
    # PX4's P law with feed-forward rests where MPC_Z_P e cancels it: 1 m above the set-point
    await d.at((n0, e0, z0 - 11.0), tol_m=0.3)
    await d.offboard.set_position_velocity_ned(PositionNedYaw(n0 + 50.0, e0, z0 - 10.0, 0.0),
                                               VelocityNedYaw(1.0, 0.0, 0.0, 0.0))
    peak_v, peak_n, z_lo, z_hi = 0.0, -math.inf, math.inf, -math.inf
    settle_n = n0 + 50.0 + 1.0 / 0.95
    async for pv in d.telemetry.subscribe_position_velocity_ned():
        p, v = pv.position, pv.velocity
        peak_v = max(peak_v, math.hypot(v.north_m_s, v.east_m_s))
        peak_n, z_lo, z_hi = max(peak_n, p.north_m), min(z_lo, p.down_m), max(z_hi, p.down_m)
        if abs(p.north_m - settle_n) < 0.2 and math.hypot(v.north_m_s, v.east_m_s) < 0.2:
            break
    await d.offboard.stop()
    await d.land_and_disarm()
    return {"peak_speed": peak_v, "overshoot": peak_n - settle_n, "altitude_swing": z_hi - z_lo}


async def _offboard_flows(instance: int) -> dict:
    sdk, d = await _connect(instance)
    try:
        out = {"starts": await offboard_starts_20_of_20(d)}
        for flow in (offboard_position_ned, offboard_velocity_ned, offboard_velocity_body, offboard_attitude):
            await flow(d)
        out["step"] = await offboard_position_velocity_ned(d)
        return out
    finally:
        await sdk.__aexit__(None, None, None)


def test_that_mavsdks_offboard_examples_fly_and_land(processes, instance):
    _start(processes, instance)
    out = asyncio.run(asyncio.wait_for(_offboard_flows(instance), 240))
    assert out["starts"] == ["ok"] * 20
    step = out["step"]
    assert step["peak_speed"] <= 12.0 + 0.3, step
    assert step["overshoot"] < 0.3 and step["altitude_swing"] < 1.2, step


# ------------------------------------------------------------------ orbit, follow-me, manual control
async def do_orbit(d: Drone) -> dict:
    from mavsdk.asyncio.plugins.action import OrbitYawBehavior
    await d.takeoff(5.0)
    (n0, e0, z0), _ = await d.ned()
    centre = (n0 + 15.0, e0, z0)
    lat, lon, _ = ned_to_geodetic(centre[0], centre[1], 0.0, HOME)
    home_amsl = (await d.telemetry.home()).absolute_altitude_m
    await d.action.do_orbit(10.0, 2.0, OrbitYawBehavior.HOLD_FRONT_TO_CIRCLE_CENTER, lat, lon, home_amsl + 8.0)
    radii, facing, cruising = [], [], 0
    async for pv in d.telemetry.subscribe_position_velocity_ned():
        p = pv.position
        r = math.hypot(p.north_m - centre[0], p.east_m - centre[1])
        if cruising < 20:  # on the way to the circle (which it reaches at rest), or still ramping up to 2 m/s
            speed = math.hypot(pv.velocity.north_m_s, pv.velocity.east_m_s)
            cruising = cruising + 1 if speed > 1.9 and abs(r - 10.0) < 0.5 else 0
            continue
        radii.append(r)
        heading = math.radians((await d.telemetry.heading()).heading_deg)
        to_centre = math.atan2(centre[1] - p.east_m, centre[0] - p.north_m)
        facing.append(abs((heading - to_centre + math.pi) % (2 * math.pi) - math.pi))
        if len(radii) >= 100:
            break
    alt = (await d.telemetry.position()).relative_altitude_m
    await d.land_and_disarm()
    return {"radius_error": max(abs(r - 10.0) for r in radii), "facing_error_deg": math.degrees(max(facing)),
            "alt": alt}


async def follow_me(d: Drone) -> tuple:
    from mavsdk.asyncio.plugins.follow_me import Config, TargetLocation
    await d.follow_me.set_config(Config(8.0, 5.0, 0.1, Config.FollowAltitudeMode.CONSTANT, 5.0, 180.0))
    await d.takeoff(5.0)
    (n0, e0, _), _ = await d.ned()
    await d.follow_me.start()

    async def active(dr):  # MAVSDK takes the mode from the next HEARTBEAT (the example sleeps 8 s)
        return await dr.follow_me.is_active()
    await d.wait_for("follow-me active", active)
    target = (n0 + 10.0, e0 + 4.0)
    for k in range(4):  # the target walks 2 m north at a time, then stops
        lat, lon, _ = ned_to_geodetic(target[0] + 2.0 * k, target[1], 0.0, HOME)
        await d.follow_me.set_target_location(TargetLocation(lat, lon, HOME.alt_m, 0.0, 0.0, 0.0))
        await asyncio.sleep(0.3)
    final = (target[0] + 6.0 - 5.0, target[1], -8.0)  # 5 m behind (south of) a target moving north, 8 m up
    await d.at(final, tol_m=0.5, timeout_s=40.0)
    heading = (await d.telemetry.heading()).heading_deg
    await d.follow_me.stop()
    await d.land_and_disarm()
    return final, heading


async def manual_control(d: Drone) -> dict:
    out = {}
    sticks = [0.0, 0.0, 0.5, 0.0]

    async def stream():
        while True:
            await d.manual.set_manual_control_input(*sticks)
            await asyncio.sleep(0.05)

    await d.manual.set_manual_control_input(0.0, 0.0, 0.5, 0.0)
    await d.takeoff(5.0)
    sender = asyncio.create_task(stream())
    try:
        await d.manual.set_manual_control_input(*sticks)  # fresh sticks before the switch, as the example
        await d.manual.start_position_control()
        sticks[0] = 0.5  # half stick forward: 10 m/s x expo(0.5): 2.30 m/s

        async def cruising(dr):
            _, v = await dr.ned()
            return abs(math.hypot(v[0], v[1]) - 2.304) < 0.1
        await d.wait_for("half-stick cruise", cruising)
        sticks[0] = 0.0

        async def stopped(dr):
            _, v = await dr.ned()
            return math.sqrt(sum(x * x for x in v)) < 0.05
        await d.wait_for("the stop when the sticks centre", stopped)
        p_stop, _ = await d.ned()
        last = [p_stop]

        async def holding(dr):  # the law settles on the stopped reference (its slow mode is ~3 s)
            await asyncio.sleep(0.3)
            p, _ = await dr.ned()
            moved, last[0] = math.dist(p, last[0]), p
            return moved < 0.02
        await d.wait_for("position mode to hold", holding, 30.0)
        out["drift"] = math.dist(last[0], p_stop)  # from where it stopped to where it holds
        sticks[2] = 1.0  # full throttle: MPC_Z_VEL_MAX_UP

        async def climbing(dr):
            _, v = await dr.ned()
            return abs(v[2] + 3.0) < 0.1
        await d.wait_for("the full-stick climb", climbing)
        sticks[2] = 0.5
        await d.manual.start_altitude_control()

        async def level(dr):  # altitude mode holds the altitude; horizontally it coasts (PX4's)
            _, v = await dr.ned()
            return abs(v[2]) < 0.05
        await d.wait_for("altitude held", level)
        out["mode"] = (await d.telemetry.flight_mode()).name
    finally:
        sender.cancel()
    await d.land_and_disarm()
    return out


async def _mode_flows(instance: int) -> dict:
    sdk, d = await _connect(instance)
    try:
        return {"orbit": await do_orbit(d), "follow": await follow_me(d), "manual": await manual_control(d)}
    finally:
        await sdk.__aexit__(None, None, None)


def test_that_mavsdks_orbit_follow_me_and_manual_control_examples_fly_and_land(processes, instance):
    _start(processes, instance)
    out = asyncio.run(asyncio.wait_for(_mode_flows(instance), 240))
    orbit = out["orbit"]
    # facing: the worst sample of the heading MAVSDK reports, which `up` estimates with its EKF
    # (realistic sensors) and sends on the wall clock at --speed 10
    assert orbit["radius_error"] < 0.5 and orbit["facing_error_deg"] < 15.0, orbit
    assert abs(orbit["alt"] - 8.0) < 0.3, orbit
    _, heading = out["follow"]
    assert abs((heading + 180.0) % 360.0 - 180.0) < 10.0  # facing the target, north
    manual = out["manual"]
    assert manual["drift"] < 1.0 and manual["mode"] == "ALTCTL", manual


# ------------------------------------------------------------------ goto
async def _goto_flow(instance: int) -> dict:
    """MAVSDK's goto example: arm, take off, and 1 s later (still climbing) goto_location to a
    point 20 m above home; the vehicle flies there and holds."""
    sdk, d = await _connect(instance)
    try:
        home_amsl = (await d.telemetry.home()).absolute_altitude_m
        await d.action.arm()
        await d.action.takeoff()
        await asyncio.sleep(1.0 / SPEED)  # the example's 1 s, in sim time
        climbing_m = (await d.telemetry.position()).relative_altitude_m
        target = (30.0, -20.0, -20.0)
        lat, lon, _ = ned_to_geodetic(target[0], target[1], 0.0, HOME)
        await d.action.goto_location(lat, lon, home_amsl + 20.0, 0.0)  # raises unless ACCEPTED
        await d.at(target, tol_m=0.5, timeout_s=60.0)
        mode = (await d.telemetry.flight_mode()).name
        await d.land_and_disarm()
        return {"climbing_m": climbing_m, "mode": mode}
    finally:
        await sdk.__aexit__(None, None, None)


def test_that_mavsdks_goto_example_flies_to_the_point_from_the_takeoff_climb(processes, instance):
    _start(processes, instance)
    out = asyncio.run(asyncio.wait_for(_goto_flow(instance), 180))
    assert out["climbing_m"] < 2.5, out  # the goto came during the takeoff, as in the example
    assert out["mode"] == "HOLD", out
