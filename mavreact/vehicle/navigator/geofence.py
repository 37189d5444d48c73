"""The vehicle's geofence, run as PX4's navigator (``Navigator::geofence_breach_check``) and
commander (``Failsafe::fromGfActParam``) run it for a multicopter.

Every ``CHECK_PERIOD_S`` of sim time the guard tests a point against the fence
(``mavreact.mission.fence``), ``GF_MAX_HOR_DIST`` from home and ``GF_MAX_VER_DIST`` above home.
With ``GF_PREDICT`` 1 (default) the point is where the vehicle would stop: the current position
plus the jerk-limited braking distance along the horizontal velocity (and the vertical one
along the climb rate), so a breach is acted on before it happens and a mission leg that leaves
the fence does not fly through it. With ``GF_PREDICT`` 0 the point is the position itself.

A new breach (the check turning from clear to breached) while armed and in the air takes
``GF_ACTION``: 0 none (no check at all), 1 a warning, 2 hold (brake to a stop inside the
fence, at the point PX4's ``generateLoiterPointForMultirotor`` picks), 3 return
(``RTL_TYPE``), 4 flight termination (motors off, as PX4: the vehicle falls), 5 land. Each
breach and action is a ``STATUSTEXT``. As PX4 does on loading a fence, an area that does not
contain home (or, when flying with an action, the vehicle) is dropped with a warning.

``status()`` feeds ``SYS_STATUS``'s geofence bits, ``FENCE_STATUS`` and the dashboard.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from mavreact.mission.fence import (
    Fence,
    braking_distance_m,
    distance_to_leave_m,
    fence_from_items,
)
from mavreact.vehicle.navigator.plan import Plan, Vec3

if TYPE_CHECKING:
    from mavreact.estimation.state import VehicleState

CHECK_PERIOD_S = 0.2  # PX4's GEOFENCE_CHECK_INTERVAL_US
SEV_CRITICAL, SEV_WARNING = 2, 4
FENCE_BREACH_NONE, FENCE_BREACH_MAXALT, FENCE_BREACH_BOUNDARY = 0, 2, 3
FENCE_MITIGATE_NONE = 1


class Action(enum.IntEnum):
    """``GF_ACTION`` values (PX4's ``geofence_violation_action``)."""

    NONE = 0
    WARN = 1
    HOLD = 2
    RETURN = 3
    TERMINATE = 4
    LAND = 5


ACTION_WORDS = {Action.NONE: "no action", Action.WARN: "warning only", Action.HOLD: "holding",
                Action.RETURN: "returning", Action.TERMINATE: "flight termination: motors off",
                Action.LAND: "landing"}


@dataclass(frozen=True)
class Check:
    """What one check found at the test point."""

    max_dist: bool = False
    max_alt: bool = False
    areas: tuple = ()
    predicted_m: float = 0.0  # how far ahead the test point was (0: the position itself)

    @property
    def breached(self) -> bool:
        return self.max_dist or self.max_alt or bool(self.areas)

    def describe(self) -> str:
        what = []
        if self.areas:
            what += [("inside " if not a.inclusion else "outside ") + a.label for a in self.areas]
        if self.max_dist:
            what.append("beyond GF_MAX_HOR_DIST from home")
        if self.max_alt:
            what.append("above GF_MAX_VER_DIST")
        where = f"breach predicted {self.predicted_m:.1f} m ahead" if self.predicted_m > 0.05 else "breached"
        return f"{where}: " + ", ".join(what)


@dataclass
class FenceStatus:
    """The guard's state for telemetry: ``enabled`` (something to check), ``breached`` now."""

    enabled: bool = False
    breached: bool = False
    breach_count: int = 0
    breach_type: int = FENCE_BREACH_NONE
    breach_time_ms: int = 0
    action: Action = Action.HOLD
    last_event: str = ""
    areas: int = 0


@dataclass
class _Cache:
    key: tuple | None = None
    fence: Fence = field(default_factory=Fence)


class GeofenceGuard:
    """See the module docstring. ``stores`` is the mission service's ``MissionStores``,
    ``origin`` the local NED origin (``sitl.geodesy.Home``)."""

    def __init__(self, stores, origin, params, statustext) -> None:
        self.stores = stores
        self.origin = origin
        self.params = params
        self.statustext = statustext
        self._cache = _Cache()
        self._next_check_s = -math.inf
        self._was_breached = False
        self._status = FenceStatus()
        self.item_position_ned = None  # callable(item) -> NED or None: mission items checked against the fence
        self._checked_mission = None  # (mission generation, fence key) last checked

    # ------------------------------------------------------------------ the fence in use
    def fence(self, home_ned_m=None, pos_ned_m=None, flying: bool = False) -> Fence:
        """The fence (NED) from the stored items, areas failing PX4's load checks dropped."""
        store = self.stores.fence
        key = (store.generation, home_ned_m is not None and tuple(round(v, 1) for v in home_ned_m[:2]))
        if key != self._cache.key:
            fence = fence_from_items(store.items, self.origin)
            drop = []
            if home_ned_m is not None:
                for a in fence.areas:
                    if not a.allows(home_ned_m[0], home_ned_m[1]):
                        drop.append(a)
                        self.statustext(f"geofence invalid, does not contain home: {a.label} ignored", SEV_CRITICAL)
            if flying and pos_ned_m is not None and self.action is not Action.NONE:
                for a in fence.areas:
                    if a not in drop and not a.allows(pos_ned_m[0], pos_ned_m[1]):
                        drop.append(a)
                        self.statustext(f"geofence invalid, does not contain the vehicle: {a.label} ignored",
                                        SEV_CRITICAL)
            self._cache = _Cache(key, fence.without(drop) if drop else fence)
        return self._cache.fence

    @property
    def action(self) -> Action:
        try:
            return Action(int(self.params["GF_ACTION"]))
        except (KeyError, ValueError):
            return Action.HOLD

    def status(self) -> FenceStatus:
        return self._status

    # ------------------------------------------------------------------ the check, every CHECK_PERIOD_S
    def step(self, autopilot, state) -> None:
        """Check (when due) and act on a new breach. ``autopilot`` is the ``Autopilot``."""
        t = state.t_s
        if t < self._next_check_s:
            return
        self._next_check_s = t + CHECK_PERIOD_S
        p = self.params
        action = self.action
        home = autopilot.home_ned_m
        flying = autopilot.armed and autopilot.in_air
        fence = self.fence(home, state.pos_ned_m, flying)
        enabled = action is not Action.NONE and (
            not fence.empty or (home is not None and (p["GF_MAX_HOR_DIST"] > 0 or p["GF_MAX_VER_DIST"] > 0)))
        st = self._status
        st.enabled, st.action, st.areas = enabled, action, len(fence.areas)
        if enabled:
            self._check_mission(fence)
        if not enabled:
            st.breached = self._was_breached = False
            st.breach_type = FENCE_BREACH_NONE
            return
        check, stop = self._check(fence, state, home)
        st.breached = check.breached
        if not check.breached:  # breach_type stays the last breach's (FENCE_STATUS: "last breach type")
            self._was_breached = False
            return
        st.breach_type = FENCE_BREACH_BOUNDARY if (check.areas or check.max_dist) else FENCE_BREACH_MAXALT
        if self._was_breached:
            return
        self._was_breached = True
        st.breach_count += 1
        st.breach_time_ms = int(t * 1000)
        if not flying:
            st.last_event = "geofence " + check.describe()
            return
        st.last_event = f"geofence {check.describe()}; {ACTION_WORDS[action]}"
        self.statustext(st.last_event, SEV_WARNING if action is Action.WARN else SEV_CRITICAL)
        self._act(action, autopilot, state, stop)

    def _check_mission(self, fence: Fence) -> None:
        """Warn once per mission and fence of each mission item outside the fence. (PX4's
        feasibility check refuses to start such a mission; this vehicle flies it and enforces
        the fence, so that a leg leaving the fence is stopped as ``GF_ACTION`` says.)"""
        mission = self.stores.mission
        key = (mission.generation, self._cache.key)
        if key == self._checked_mission or self.item_position_ned is None or fence.empty:
            return
        self._checked_mission = key
        outside = []
        for it in mission.items:
            p = self.item_position_ned(it)
            if p is not None and not fence.contains(p[0], p[1]):
                outside.append(it.seq)
        if outside:
            listed = ", ".join(str(s) for s in outside[:8]) + (" ..." if len(outside) > 8 else "")
            self.statustext(f"geofence: mission item(s) {listed} outside the fence; GF_ACTION "
                            f"{int(self.action)} ({ACTION_WORDS[self.action]}) will act on the way", SEV_WARNING)

    def _check(self, fence: Fence, state, home) -> tuple[Check, tuple]:
        p = self.params
        pn, pe, pd = state.pos_ned_m
        vn, ve, vd = state.vel_ned_m_s
        a, j = p["MPC_ACC_HOR"], p["MPC_JERK_AUTO"]
        speed = math.hypot(vn, ve)
        bearing = math.atan2(ve, vn)
        brake = braking_distance_m(speed, a, a, j) + CHECK_PERIOD_S * speed
        climb = -vd
        v_brake = math.copysign(braking_distance_m(abs(climb), a, a, j) + CHECK_PERIOD_S * abs(climb), climb)
        predict = p["GF_PREDICT"] == 1
        ahead, up = (brake, v_brake) if predict else (0.0, 0.0)
        tn, te = pn + ahead * math.cos(bearing), pe + ahead * math.sin(bearing)
        height = (home[2] - pd + up) if home is not None else None  # above home, m
        max_dist = (home is not None and p["GF_MAX_HOR_DIST"] > 0
                    and math.hypot(tn - home[0], te - home[1]) >= p["GF_MAX_HOR_DIST"])
        max_alt = height is not None and p["GF_MAX_VER_DIST"] > 0 and height >= p["GF_MAX_VER_DIST"]
        areas = tuple(fence.violated_by(tn, te))
        check = Check(max_dist, max_alt, areas, ahead if (predict and speed > 0.05) else 0.0)
        return check, (bearing, speed, brake, v_brake, fence)

    # ------------------------------------------------------------------ the action
    def _act(self, action: Action, autopilot, state, stop) -> None:
        if action is Action.HOLD:
            point = self._loiter_point(state, autopilot.home_ned_m, stop)
            autopilot.geofence_hold(point)
        elif action is Action.RETURN:
            _result, reason = autopilot.return_to_launch()
            if reason:
                self.statustext(reason, SEV_CRITICAL)
        elif action is Action.LAND:
            autopilot.land()
        elif action is Action.TERMINATE:
            autopilot.disarm(True, "geofence flight termination")

    def _loiter_point(self, state, home, stop) -> tuple:
        """Where to stop (NED), as PX4's ``generateLoiterPointForMultirotor``: short of the
        fence by twice the stopping distance from rest, else where braking ends."""
        bearing, speed, brake, v_brake, fence = stop
        p = self.params
        a, j = p["MPC_ACC_HOR"], p["MPC_JERK_AUTO"]
        margin = 2.0 * braking_distance_m(0.0, a, a, j)
        pn, pe, pd = state.pos_ned_m
        cn, se = math.cos(bearing), math.sin(bearing)
        n, e = pn, pe
        if not fence.empty and not fence.contains(pn + brake * cn, pe + brake * se) and fence.contains(pn, pe):
            room = distance_to_leave_m(fence, pn, pe, bearing, brake)
            ahead = min(brake - CHECK_PERIOD_S * speed, max(0.0, room - margin))
            n, e = pn + ahead * cn, pe + ahead * se
        elif home is not None and p["GF_MAX_HOR_DIST"] > 0 and math.hypot(pn + brake * cn - home[0],
                                                                           pe + brake * se - home[1]) >= p["GF_MAX_HOR_DIST"]:
            tn, te = pn + brake * cn - home[0], pe + brake * se - home[1]
            r = math.hypot(tn, te) or 1.0
            keep = max(p["GF_MAX_HOR_DIST"] - margin, 0.0)
            n, e = home[0] + tn / r * keep, home[1] + te / r * keep
            if math.hypot(pn - home[0], pe - home[1]) < keep:  # still inside: stop where braking ends
                ahead = min(brake, max(0.0, keep - math.hypot(pn - home[0], pe - home[1])))
                n, e = pn + ahead * cn, pe + ahead * se
        elif speed > 0.5:
            ahead = brake - CHECK_PERIOD_S * speed
            n, e = pn + ahead * cn, pe + ahead * se
        d = pd
        if home is not None and p["GF_MAX_VER_DIST"] > 0 and home[2] - (pd - v_brake) >= p["GF_MAX_VER_DIST"]:
            ceiling_d = home[2] - p["GF_MAX_VER_DIST"] + 2.0 * braking_distance_m(0.0, a, a, j)
            d = max(pd - v_brake, ceiling_d)
        return (n, e, d)


class BrakePlan(Plan):
    """From ``p0`` moving at ``v0`` to rest at ``p1`` in ``duration_s``: per axis the quintic
    with the start's position and velocity, zero start acceleration, and rest at the end (along
    the velocity with ``duration = 2 d / v`` the speed falls as (1 - τ)²(1 + 2τ), never
    reversing); then it holds ``p1``. ``sample``/``done`` as the other plans."""

    def __init__(self, p0, v0, p1, t0_s: float, duration_s: float) -> None:
        self.p1 = tuple(p1)
        self.t0_s = t0_s
        self.duration_s = duration_s
        T = duration_s
        self._coef = []
        for x0, u0, x1 in zip(p0, v0, p1):
            s = x1 - x0
            self._coef.append((x0, u0, (10 * s - 6 * u0 * T) / T ** 3, (-15 * s + 8 * u0 * T) / T ** 4,
                               (6 * s - 3 * u0 * T) / T ** 5))

    @classmethod
    def stopping(cls, p0, v0, p1, t0_s: float) -> BrakePlan:
        speed = math.sqrt(sum(v * v for v in v0))
        dist = math.sqrt(sum((b - a) ** 2 for a, b in zip(p0, p1)))
        duration = max(1.0, 2.0 * dist / speed if speed > 0.1 else 1.0 + 2.0 * math.sqrt(dist))
        return cls(p0, v0, p1, t0_s, duration)

    def sample(self, t_s: float, state: VehicleState) -> tuple[Vec3, Vec3, Vec3]:
        tau = min(max(0.0, t_s - self.t0_s), self.duration_s)
        pos, vel, acc = [], [], []
        for x0, u0, c3, c4, c5 in self._coef:
            pos.append(x0 + u0 * tau + c3 * tau ** 3 + c4 * tau ** 4 + c5 * tau ** 5)
            vel.append(u0 + 3 * c3 * tau ** 2 + 4 * c4 * tau ** 3 + 5 * c5 * tau ** 4)
            acc.append(6 * c3 * tau + 12 * c4 * tau ** 2 + 20 * c5 * tau ** 3)
        if t_s - self.t0_s >= self.duration_s:
            return self.p1, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        return tuple(pos), tuple(vel), tuple(acc)

    def done(self, t_s: float, state: VehicleState) -> bool:
        return t_s - self.t0_s >= self.duration_s
