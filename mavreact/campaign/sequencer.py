"""The vectorised mission sequencer of ``campaign --mode batch`` (:mod:`.batch`), and what batch
mode can take (``param_ok``, ``plan_mission``'s ``PlanError``): it imports nothing of the campaign,
so the spec's check can use it.

The mission sequencer is vectorised over the runs, built from what the vehicle's mission does:

1. :func:`plan_mission` flies the mission file once through the vehicle's own
   ``mission.executor.MissionExecutor`` (its command table, DO_CHANGE_SPEED, acceptance radii,
   the limits of ``Limits.from_params``) with a vehicle that is always where the reference is, and
   records the stages it builds: each ``Goto`` (its ``MinJerkSegment``'s start, end and
   duration, its acceptance radius), ``Hold`` (its length) and landing ``Descend`` (its speed),
   with the items each stage's end reaches. A stage starts where the previous one's reference
   ended, so these do not depend on how the vehicle flies; only when each stage ends does.
2. :class:`Sequencer` runs those stages for N runs at once: a ``Goto`` samples the same
   minimum-jerk quintic (``mission.trajectory.min_jerk_profile``) and is done when its segment
   has ended and the vehicle is within the acceptance radius, a ``Hold`` when its time is up, a
   ``Descend`` sinks along ``mission.stages.descent_profile`` (never more than 1 m below the
   vehicle) and is done at touchdown (below 0.2 m/s for 1 s with the reference 0.5 m below), as
   ``mission.stages`` decide it for one vehicle. A ``Circle`` (NAV_LOITER_TURNS) samples
   ``mission.loiter``'s phase and circle functions and is done when its turns are flown.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

GOTO, HOLD, DESCEND, CIRCLE = 0, 1, 2, 3
PLAN_DT_S = 0.05  # the plan's steps: its stages are the same at 0.01 s (demo, case 1, square), its time 0.1 s later
PLAN_MAX_S = 7200.0
# the parameters a batch run can take: the controllers' gains and the mission's limits
PARAM_PREFIXES = ("SE3_", "RCT_FF_")
PARAMS = ("RCT_KP", "RCT_KD", "RCT_KW", "RCT_ALPHA", "RCT_DELTA", "RCT_KF", "RCT_KE", "RCT_THR_LAW", "RCT_SAT",
          "MPC_XY_CRUISE", "MPC_Z_V_AUTO_UP", "MPC_Z_V_AUTO_DN", "MPC_TKO_SPEED", "MPC_LAND_SPEED", "MPC_ACC_HOR",
          "MPC_JERK_AUTO", "NAV_ACC_RAD", "MPC_XY_VEL_MAX", "MPC_Z_VEL_MAX_UP", "MPC_Z_VEL_MAX_DN")


def param_ok(name: str) -> bool:
    return name in PARAMS or name.startswith(PARAM_PREFIXES)


class PlanError(ValueError):
    """The mission has an item the batch sequencer cannot fly (the message says which)."""


@dataclass(frozen=True)
class Stage:
    kind: int
    start: tuple  # where the reference stands when the stage begins (NED m)
    end: tuple  # where it ends (Goto: the target; Hold: the point; Descend: where it begins)
    duration_s: float  # Goto: the segment's; Hold: its length; Descend: 0
    radius_m: float  # Goto's acceptance radius
    speed_m_s: float  # Descend's
    reached: int  # items reached when the stage ends
    circle: tuple = (0.0,) * 9  # Circle: centre (3), radius, phase at entry, direction, rate, ramp and cruise times


@dataclass(frozen=True)
class Plan:
    stages: tuple[Stage, ...]
    reached_at_start: int  # items passed at once when the mission starts (the home row, DO items)
    items_total: int
    planned_s: float  # the mission's time flown by a vehicle always on its reference


def param_table(parameters: tuple = ()):
    from mavreact.vehicle.services.params import ParamTable
    return ParamTable(defaults=dict(parameters))


def plan_mission(path: str | Path, parameters: tuple = ()) -> Plan:
    """The stages of the mission at ``path`` (see the module doc); PlanError naming the item
    the batch cannot fly."""
    from mavreact.mission.executor import Event, MissionExecutor
    from mavreact.mission.files import read_mission_file
    from mavreact.mission.limits import Limits
    from mavreact.mission.stages import Circle, Descend, Goto, Hold
    from sitl.geodesy import DEFAULT_HOME, Home

    mission = read_mission_file(path)
    ex = MissionExecutor(mission.items, Home(*DEFAULT_HOME), Limits.from_params(param_table(parameters)),
                         command_handler=lambda item: None)
    stages: list[Stage] = []
    current, reached, at_start = None, 0, None
    pos, vel = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    t = 0.0
    for k in range(int(PLAN_MAX_S / PLAN_DT_S)):
        t = k * PLAN_DT_S
        ref = ex.reference(t, pos, vel)
        for e in ex.drain_events():
            if e.event in (Event.ERROR, Event.RETURN):
                raise PlanError(f"item {e.seq}: {e.text or e.event.value}: batch mode flies no "
                                + ("return" if e.event is Event.RETURN else "mission that fails"))
            if e.event is Event.REACHED:
                reached += 1
        if ex.holding:
            raise PlanError(f"item {ex.current_seq}: autocontinue 0 holds for ever: batch mode cannot continue it")
        stage = ex._stage  # noqa: SLF001 - the executor's current stage, read, not changed
        if stage is not current or ref is None:
            if at_start is None:
                at_start = reached
            elif stages:
                stages[-1] = dataclasses.replace(stages[-1], reached=reached)
            reached = 0
            if ref is None:
                break
            current = stage
            seq = ex.current_seq
            if isinstance(stage, Goto):
                seg = stage.segment
                stages.append(Stage(GOTO, seg.p0_ned_m, seg.p1_ned_m, seg.duration_s, stage.radius_m, 0.0, 0))
            elif isinstance(stage, Hold):
                if not math.isfinite(stage.until_s):
                    raise PlanError(f"item {ex.items[seq].seq}: holds for ever (loiter unlimited): batch mode cannot end it")
                stages.append(Stage(HOLD, stage.point_ned_m, stage.point_ned_m, stage.until_s - t, 0.0, 0.0, 0))
            elif isinstance(stage, Circle):
                c = stage.circle
                stages.append(Stage(CIRCLE, c.sample(c.t0_s)[0], c.exit_point_ned_m, c.end_time_s - c.t0_s, 0.0, 0.0, 0,
                                    (*c.centre_ned_m, c.radius_m, c.theta0_rad, float(c.direction), c.rate_rad_s,
                                     c.ramp_s, c.cruise_s)))
            elif isinstance(stage, Descend) and stage.lands and not math.isfinite(stage.max_down_m):
                stages.append(Stage(DESCEND, stage.start_ned_m, stage.start_ned_m, 0.0, 0.0, stage.speed_m_s, 0))
            else:
                item = ex.items[seq]
                raise PlanError(f"item {item.seq} (MAV_CMD {item.command}): flown as a {type(stage).__name__}, "
                                "which batch mode does not fly (it flies waypoints, takeoff, loiters (time, turns), "
                                "delays and land)")
        # a vehicle always on its reference, resting on the ground it cannot sink into
        if ref.pos_ned_m[2] >= 0.0:
            pos, vel = (ref.pos_ned_m[0], ref.pos_ned_m[1], 0.0), (0.0, 0.0, 0.0)
        else:
            pos, vel = tuple(ref.pos_ned_m), tuple(ref.vel_ned_m_s)
    else:
        raise PlanError(f"does not end within {PLAN_MAX_S:g} s of flight")
    if not stages:
        raise PlanError("gives no position to fly to")
    return Plan(tuple(stages), at_start or 0, (at_start or 0) + sum(s.reached for s in stages), t)


class Sequencer:
    """The stages of ``plans`` (one per run) flown by N runs at once (see the module doc)."""

    def __init__(self, plans: list[Plan]) -> None:
        n, m = len(plans), max(len(p.stages) for p in plans)
        self.n = n
        self.count = np.array([len(p.stages) for p in plans])
        pad = [list(p.stages) + [p.stages[-1]] * (m - len(p.stages)) for p in plans]
        self.kind = np.array([[s.kind for s in row] for row in pad])
        self.start = np.array([[s.start for s in row] for row in pad], dtype=float)  # (n, m, 3)
        self.end = np.array([[s.end for s in row] for row in pad], dtype=float)
        self.duration = np.array([[s.duration_s for s in row] for row in pad], dtype=float)
        self.radius = np.array([[s.radius_m for s in row] for row in pad], dtype=float)
        self.speed = np.array([[s.speed_m_s for s in row] for row in pad], dtype=float)
        self.reached_by = np.array([[s.reached for s in row] for row in pad])
        self.circle = np.array([[s.circle for s in row] for row in pad], dtype=float)  # (n, m, 9)
        self.items_reached = np.array([p.reached_at_start for p in plans])
        self.stage = np.zeros(n, dtype=int)
        self.t0 = np.zeros(n)
        self.finished = np.zeros(n, dtype=bool)
        self.finished_s = np.full(n, np.nan)
        self.still_since = np.full(n, np.nan)
        self.floor = np.full(n, np.inf)
        self._rows = np.arange(n)

    def _current(self, table: np.ndarray) -> np.ndarray:
        return table[self._rows, self.stage]

    @property
    def landing(self) -> np.ndarray:
        """Runs descending to touchdown (or landed): the rows fly's tracking figures leave out."""
        return (self._current(self.kind) == DESCEND) | self.finished

    def _descent_down(self, t_s: float) -> tuple:
        from mavreact.mission.stages import descent_profile
        from sitl.mathops import ARRAY
        dz, vz, az = descent_profile(np.maximum(t_s - self.t0, 0.0), self._current(self.speed), ARRAY)
        down = self._current(self.start)[:, 2] + dz
        below = down > self.floor
        return np.where(below, self.floor, down), vz, np.where(below, 0.0, az)

    def _done(self, t_s: float, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
        from mavreact.mission.stages import (
            DESCENT_REF_MAX_BELOW_M,
            TOUCHDOWN_REF_BELOW_M,
            TOUCHDOWN_SPEED_M_S,
            TOUCHDOWN_TIME_S,
        )
        kind = self._current(self.kind)
        ended = t_s >= self.t0 + self._current(self.duration)
        near = np.linalg.norm(pos - self._current(self.end), axis=1) <= self._current(self.radius)
        descending = kind == DESCEND
        self.floor = np.where(descending, pos[:, 2] + DESCENT_REF_MAX_BELOW_M, self.floor)
        ref_down = self._descent_down(t_s)[0]
        still = descending & (np.linalg.norm(vel, axis=1) < TOUCHDOWN_SPEED_M_S) & (
            ref_down - pos[:, 2] >= TOUCHDOWN_REF_BELOW_M)
        self.still_since = np.where(still, np.where(np.isnan(self.still_since), t_s, self.still_since), np.nan)
        touched = still & (t_s - self.still_since >= TOUCHDOWN_TIME_S)
        done = np.where(kind == GOTO, ended & near, np.where((kind == HOLD) | (kind == CIRCLE), ended, touched))
        return done & ~self.finished

    def reference(self, t_s: float, pos: np.ndarray, vel: np.ndarray) -> tuple:
        """The reference (p, v, a, jerk, snap: each (n, 3)) at sim time ``t_s`` for the runs at
        ``pos``, ``vel`` ((n, 3)); stages end (and runs finish) here, as the executor's do."""
        from mavreact.mission.trajectory import min_jerk_jerk_snap, min_jerk_profile
        for _ in range(8):  # stages that end at once (a Goto already within its radius) pass in one step
            done = self._done(t_s, pos, vel)
            if not done.any():
                break
            self.items_reached += np.where(done, self._current(self.reached_by), 0)
            last = done & (self.stage + 1 >= self.count)
            self.finished |= last
            self.finished_s = np.where(last, t_s, self.finished_s)
            self.stage = np.where(done & ~last, self.stage + 1, self.stage)
            self.t0 = np.where(done, t_s, self.t0)
            self.floor = np.where(done, np.inf, self.floor)
            self.still_since = np.where(done, np.nan, self.still_since)
        kind = self._current(self.kind)
        start, end = self._current(self.start), self._current(self.end)
        duration = self._current(self.duration)
        safe = np.where(duration > 0.0, duration, 1.0)
        tau = np.where(duration > 0.0, np.clip((t_s - self.t0) / safe, 0.0, 1.0), 1.0)
        s, ds, dds = min_jerk_profile(tau, safe)
        jerk, snap = min_jerk_jerk_snap(tau, safe)
        inside = (tau > 0.0) & (tau < 1.0)  # the segment's jerk and snap are zero outside it
        jerk, snap = np.where(inside, jerk, 0.0), np.where(inside, snap, 0.0)
        d = end - start
        goto = (kind == GOTO)[:, None]
        p = np.where(goto, start + s[:, None] * d, end)
        v = np.where(goto, ds[:, None] * d, 0.0)
        a = np.where(goto, dds[:, None] * d, 0.0)
        j = np.where(goto, jerk[:, None] * d, 0.0)
        sn = np.where(goto, snap[:, None] * d, 0.0)
        circling = kind == CIRCLE
        if circling.any():
            from mavreact.mission.loiter import circle_jerk_snap, circle_motion, loiter_phase, loiter_phase_d34
            from sitl.mathops import ARRAY
            c = self._current(self.circle)
            centre, r, th0, sign, w, tr, tc = c[:, 0:3].T, c[:, 3], c[:, 4], c[:, 5], c[:, 6], c[:, 7], c[:, 8]
            tr = np.where(circling, tr, 1.0)  # no division by zero on the other runs' rows
            w_safe = np.where(circling, w, 0.0)
            phi, d1, d2 = loiter_phase(t_s - self.t0, w_safe, tr, tc, ARRAY)
            d3, d4 = loiter_phase_d34(t_s - self.t0, w_safe, tr, tc, ARRAY)
            th = th0 + sign * phi
            cp, cv, ca = circle_motion(centre, r, th, sign * d1, sign * d2, np.sin, np.cos)
            cj, cs = circle_jerk_snap(r, th, sign * d1, sign * d2, sign * d3, sign * d4, np.sin, np.cos)
            on = circling[:, None]
            zero = np.zeros(self.n)
            p = np.where(on, np.column_stack(cp), p)
            v = np.where(on, np.column_stack([cv[0], cv[1], zero]), v)
            a = np.where(on, np.column_stack([ca[0], ca[1], zero]), a)
            j = np.where(on, np.column_stack([cj[0], cj[1], zero]), j)
            sn = np.where(on, np.column_stack([cs[0], cs[1], zero]), sn)
        descending = kind == DESCEND
        if descending.any():
            down, vz, az = self._descent_down(t_s)
            p[:, 2] = np.where(descending, down, p[:, 2])
            v[:, 2] = np.where(descending, vz, v[:, 2])
            a[:, 2] = np.where(descending, az, a[:, 2])
        return p, v, a, j, sn
