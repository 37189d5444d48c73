"""How each mission command is flown: the ``fly`` and ``run`` entries of the command table.

``fly(ex, item)`` returns the item's stages as factories ``(t_s, p0_ned_m) -> stage``, built one
after the other as the previous ends (``mavreact.mission.stages``); ``run(ex, item)`` does an
item that takes no time and returns the next item's number (None: the one after it). ``ex`` is
the ``MissionExecutor`` flying the mission: its ``limits``, ``target(item, p0)``, heading and
jump counters. The behaviour follows PX4's multicopter navigator (``mission_block.cpp``,
``mission.cpp``) where PX4 flies the command; ArduCopter's where only ArduPilot does.
"""
from __future__ import annotations

import dataclasses
import math

from . import geo
from . import spline as spline_maths
from .checks import MAX_SPEED_M_S
from .items import JUMP_TAG, MissionItem
from .loiter import LoiterCircle, circle_point, clockwise, entry_phase_rad
from .stages import Circle, Descend, Goto, Hold, Turn

MAV_CMD_DO_GRIPPER = 211
GRIPPER_RELEASE = 0


# ----------------------------------------------------------------------- navigation
def _set_yaw(ex, item: MissionItem) -> None:
    if not math.isnan(item.param4):
        ex.set_heading_rad(math.radians(item.param4))


def waypoint(ex, item: MissionItem) -> list:
    _set_yaw(ex, item)
    radius, hold_s = ex.radius(item), item.param1
    steps = [lambda t, p0: Goto(p0, ex.target(item, p0), t, ex.limits, radius)]
    if hold_s > 0:
        steps.append(lambda t, p0: Hold(p0, t + hold_s))
    return steps


def takeoff(ex, item: MissionItem) -> list:
    _set_yaw(ex, item)
    lim = dataclasses.replace(ex.limits, climb_speed_m_s=min(ex.limits.climb_speed_m_s, ex.limits.takeoff_speed_m_s))
    return [lambda t, p0: Goto(p0, ex.target(item, p0), t, lim, ex.limits.acceptance_radius_m)]


def loiter_time(ex, item: MissionItem) -> list:
    hold_s = item.param1
    steps = [lambda t, p0: Goto(p0, ex.target(item, p0), t, ex.limits, ex.limits.acceptance_radius_m)]
    if hold_s > 0:
        steps.append(lambda t, p0: Hold(p0, t + hold_s))
    return steps


def loiter_unlim(ex, item: MissionItem) -> list:
    """PX4: fly there and loiter until the mission is moved on (a new current item)."""
    _set_yaw(ex, item)
    return [lambda t, p0: Goto(p0, ex.target(item, p0), t, ex.limits, ex.limits.acceptance_radius_m),
            lambda t, p0: Hold(p0, math.inf)]


def loiter_to_alt(ex, item: MissionItem) -> list:
    """Fly to the point at the present altitude, then climb or descend there to the item's."""
    def over(t, p0):
        n, e, _ = ex.target(item, p0)
        return Goto(p0, (n, e, p0[2]), t, ex.limits, ex.limits.acceptance_radius_m)

    def change(t, p0):
        return Goto(p0, ex.target(item, p0), t, ex.limits, ex.limits.acceptance_radius_m)
    return [over, change]


def loiter_turns(ex, item: MissionItem) -> list:
    radius = abs(item.param3)
    direction = -1 if clockwise(item.param3) else 1
    geom = {}

    def entry(t, p0):
        centre = ex.target(item, p0)
        theta0 = entry_phase_rad(centre, p0)
        geom.update(centre=centre, theta0=theta0)
        return Goto(p0, circle_point(centre, radius, theta0), t, ex.limits, ex.limits.acceptance_radius_m)

    def circle(t, p0):
        lim = ex.limits
        return Circle(LoiterCircle(geom["centre"], radius, item.param1, t, lim.cruise_speed_m_s, lim.accel_m_s2,
                                   geom["theta0"], direction))
    return [entry, circle]


def land(ex, item: MissionItem) -> list:
    _set_yaw(ex, item)
    steps = []
    if geo.has_horizontal(item):
        def over(t, p0):
            n, e, _ = ex.target(item, p0)
            return Goto(p0, (n, e, p0[2]), t, ex.limits, ex.limits.acceptance_radius_m)
        steps.append(over)
    steps.append(ex.descend_then_disarm)
    return steps


def rtl(ex, item: MissionItem) -> list:
    """NAV_RETURN_TO_LAUNCH. On the vehicle (``ex.returns_by_mode``) the mission hands over to
    Return mode, as PX4's navigator issues the item as a ``vehicle_command`` that commander
    turns into AUTO_RTL (so ``RTL_TYPE`` picks the destination: home, a rally point, the
    mission landing from its DO_LAND_START, ...); no stages. Return's own flight along the
    mission (``ex.flying_return``) passes the item, as PX4's mission-based return skips every
    item without a position. Elsewhere (an in-process run): climb, fly home, land."""
    if ex.returns_by_mode:
        if not ex.flying_return:
            ex.request_return(item.seq)
        return []
    lim = ex.limits
    hn, he, hd = ex.home_ned()

    def climb(t, p0):
        return Goto(p0, (p0[0], p0[1], min(p0[2], hd - lim.rtl_altitude_m)), t, lim, lim.acceptance_radius_m)

    def home(t, p0):
        return Goto(p0, (hn, he, p0[2]), t, lim, lim.acceptance_radius_m)
    return [climb, home, ex.descend_then_disarm]


def delay(ex, item: MissionItem) -> list:
    """NAV_DELAY: hold where the reference stands for param1 s (param1 < 0: until the UTC time
    of day param2:param3:param4, counted on sim time)."""
    seconds = item.param1
    if seconds < 0:
        seconds = ex.seconds_until_time_of_day(item.param2, item.param3, item.param4)
    return [lambda t, p0: Hold(p0, t + max(seconds, 0.0))]


def condition_yaw(ex, item: MissionItem) -> list:
    """Turn where the vehicle is to the heading (absolute, or by the angle when param4 = 1
    in the sense of param3), at param2 deg/s (0: the yaw law's own pace); then go on."""
    current = ex.heading_rad()
    angle = math.radians(item.param1)
    if item.param4 == 1:
        sense = -1.0 if item.param3 == -1 else 1.0
        target = current + sense * angle
    else:
        target = angle
    rate = math.radians(item.param2) if math.isfinite(item.param2) and item.param2 > 0 else math.radians(60.0)
    ex.set_heading_rad(target)
    turn_s = abs(math.atan2(math.sin(target - current), math.cos(target - current))) / rate
    return [lambda t, p0: Turn(p0, t + turn_s)]


def spline(ex, item: MissionItem) -> list:
    """NAV_SPLINE_WAYPOINT: a quintic Hermite leg in time, passing through the point with the
    Catmull-Rom tangent (towards the next spline point) when the next position item is a
    spline point too, else coming to rest there."""
    hold_s = item.param1

    def leg(t, p0):
        p1 = ex.target(item, p0)
        nxt = ex.next_position_item(item.seq)
        p2 = ex.target(nxt, p1) if spline_maths.flown_through(item, nxt) else None
        return spline_maths.leg(p0, ex.ref_vel, p1, p2, t, ex.limits)
    steps = [leg]
    if hold_s > 0:
        steps.append(lambda t, p0: Hold(p0, t + hold_s))
    return steps


def payload_place(ex, item: MissionItem) -> list:
    """ArduCopter's payload place: over the point, descend (at most param1 m; 0: no limit) until
    touchdown, release the gripper, climb back to where the descent began."""
    max_descent = item.param1 if item.param1 > 0 else math.inf
    start = {}

    def over(t, p0):
        target = ex.target(item, p0)
        return Goto(p0, target, t, ex.limits, ex.limits.acceptance_radius_m)

    def descend(t, p0):
        start["p"] = p0
        return Descend(p0, t, ex.limits.land_speed_m_s, floor_down_m=p0[2] + max_descent, lands=False)

    def release_and_climb(t, p0):
        ex.hand_over(MissionItem(item.seq, 2, MAV_CMD_DO_GRIPPER, param1=1.0, param2=GRIPPER_RELEASE))
        return Goto(p0, start["p"], t, ex.limits, ex.limits.acceptance_radius_m)
    return [over, descend, release_and_climb]


# ----------------------------------------------------------------------- at once
def nothing(ex, item: MissionItem):
    return None


def hand_over(ex, item: MissionItem):
    ex.hand_over(item)
    return None


def change_speed(ex, item: MissionItem):
    kind, speed = int(item.param1), item.param2
    name = {0: "cruise_speed_m_s", 1: "cruise_speed_m_s", 2: "climb_speed_m_s", 3: "descent_speed_m_s"}[kind]
    cap = {0: "max_xy_m_s", 1: "max_xy_m_s", 2: "max_up_m_s", 3: "max_down_m_s"}[kind]
    if speed != -1.0:  # a faster ask is flown at the vehicle's speed cap (PX4 clamps it there)
        value = getattr(ex.default_limits, name) if speed == -2.0 else min(speed, MAX_SPEED_M_S,
                                                                           getattr(ex.limits, cap))
        ex.limits = dataclasses.replace(ex.limits, **{name: value})
    return None


def jump(ex, item: MissionItem):
    left = ex.jumps_left.setdefault(item.seq, int(item.param2))
    if left == 0:
        ex.jumps_left.pop(item.seq)  # an outer loop coming back here repeats it again
        return item.seq + 1
    if left > 0:
        ex.jumps_left[item.seq] = left - 1
    return int(item.param1)


def jump_tag(ex, item: MissionItem):
    target = next(it.seq for it in ex.items if it.command == JUMP_TAG and int(it.param1) == int(item.param1))
    left = ex.jumps_left.setdefault(item.seq, int(item.param2))
    if left == 0:
        ex.jumps_left.pop(item.seq)
        return item.seq + 1
    if left > 0:
        ex.jumps_left[item.seq] = left - 1
    return target


def condition_delay(ex, item: MissionItem):
    """The DO items after it wait param1 s (``mavreact.mission.gates``); the mission flies on."""
    return ex.defer(item, delay_s=max(item.param1, 0.0))


def condition_distance(ex, item: MissionItem):
    """The DO items after it wait until within param1 m of the next waypoint."""
    return ex.defer(item, distance_m=item.param1)


def set_mission_current(ex, item: MissionItem):
    if item.param2 == 1:
        ex.jumps_left.clear()
    target = int(item.param1)
    return item.seq + 1 if target == -1 else target


