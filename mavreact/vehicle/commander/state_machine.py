"""The mode state machine: arming, the flight modes and the land detector, on sim time.

Each control step ``step(state)`` returns the ``Reference`` the reactive law tracks, or None
for motors at zero (disarmed, or armed and resting on the ground in a mode that does not take
off). Commands (``arm``, ``set_mode``, ``takeoff``, ...) return a ``MavResult`` and a reason;
they act on the latest state. Ground-link timeouts (offboard stream) use wall time, passed in.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol

from mavreact.control.attitude import AttitudeTarget
from mavreact.control.law import WORLD_GRAVITY_M_S2, Reference
from mavreact.protocol.enums import MavResult
from mavreact.protocol.modes import STICK_MODES, FlightMode, LandedState
from mavreact.vehicle.navigator.offboard import OffboardPlan, accepts
from mavreact.vehicle.navigator.plan import (
    Hold,
    LandPlan,
    Limits,
    Plan,
    SegmentPlan,
    ThenPlan,
    heading_from_yaw,
    return_plan,
    segment,
)
from mavreact.vehicle.periodic import next_tick, periodic_due
from sitl.quaternion import to_euler

if TYPE_CHECKING:
    from mavreact.vehicle.navigator.entry import Entry
    from mavreact.vehicle.navigator.geofence import GeofenceGuard
    from mavreact.vehicle.navigator.return_mode import ReturnPlanner

ZERO3 = (0.0, 0.0, 0.0)
TOUCHDOWN_LAG_M = 0.3  # the reference is this far below a vehicle that does not move: touchdown
TOUCHDOWN_TIME_S = 1.0
AIRBORNE_HEIGHT_M = 0.3  # above the arming point
TAKEOVER_HEIGHT_M = 0.5  # a first state this high above the origin (or moving) is in the air
TAKEOFF_DONE_M = 0.3
LOW_THRUST_FRACTION = 0.5  # attitude set-points: below half the hover thrust and not moving is touchdown
# sim s between the failure detector's samples: PX4's commander calls FailureDetector::update once
# per pass of Commander::run, which sleeps COMMANDER_MONITORING_INTERVAL (10 ms, Commander.hpp)
# after each pass (src/modules/commander/Commander.cpp), so its attitude check runs at 100 Hz
FAILURE_DETECTOR_PERIOD_S = 0.01


TAKES_OFF = frozenset({FlightMode.TAKEOFF, FlightMode.MISSION, FlightMode.OFFBOARD}) | STICK_MODES
# the members the control step compares with, as module names: reading an enum's member off its
# class costs about 0.2 µs in CPython 3.11, and the 250 Hz step reads a dozen
ON_GROUND, IN_AIR, TAKING_OFF, LANDING = LandedState.ON_GROUND, LandedState.IN_AIR, LandedState.TAKEOFF, \
    LandedState.LANDING
MISSION, TAKEOFF, LAND, RETURN = FlightMode.MISSION, FlightMode.TAKEOFF, FlightMode.LAND, FlightMode.RETURN


class Mission(Protocol):
    """What the autopilot flies of the mission in MISSION mode (``link.mission_protocol.MissionService``)."""

    def reference(self, t_s: float, state) -> Reference | None:
        """The mission's reference now (None: the mission is over, or asks for Return)."""
        ...

    def take_return_request(self) -> bool:
        """Did a NAV_RETURN_TO_LAUNCH item end the mission (asked once)?"""
        ...

    def wants_disarm(self) -> bool:
        """Is the mission landing for good (disarm at touchdown)?"""
        ...


ModePlanBuilder = Callable[["Autopilot"], tuple[Plan | None, str]]  # a mode's plan, or None and why not


class Autopilot:
    def __init__(self, params, statustext: Callable[..., None] = lambda text, severity=6: None,
                 mission: Mission | None = None) -> None:
        self.params = params
        self.statustext = statustext
        self.mission = mission
        self.mode = FlightMode.HOLD
        self.armed = False
        self.landed = LandedState.ON_GROUND
        self.state = None  # latest VehicleState
        self.home_ned_m: tuple | None = None
        self.arm_point_ned_m: tuple | None = None
        self.heading: tuple | None = None
        self.plan: Plan | None = None
        self.offboard = OffboardPlan(params)
        self.offboard_wall_s: float | None = None  # wall time of the last offboard set-point
        self.offboard_persistent = False
        self.sticks = None  # manual.Sticks: the last MANUAL_CONTROL (the stick modes need it fresh)
        self.follow_target = None  # follow.TargetTrack: the FOLLOW_TARGET estimate
        from mavreact.vehicle.navigator.registry import mode_plan_builders
        self.mode_plans: dict[FlightMode, ModePlanBuilder] = mode_plan_builders()  # FlightMode -> build(autopilot) -> (plan | None, reason)
        self._still_since: float | None = None
        self._landed_since: float | None = None
        self._armed_at_s: float = 0.0
        self._armed_on_ground_at_s = -math.inf  # when arm() armed it (a take-over in flight: never)
        self._disarm_after_landing = True
        self.preflight_check: Callable[[], str | None] | None = None  # the reason the estimator refuses arming
        self.geofence: GeofenceGuard | None = None  # checked every control step (when due)
        self.returns: ReturnPlanner | None = None  # RTL_TYPE destinations (else straight home)
        self._entry: Entry | None = None  # the offset that started this mode's reference at the state
        self._entry_pending = False
        from mavreact.vehicle.commander.failure_detector import FailureDetector
        self.failure_detector = FailureDetector(params, statustext)
        self._next_failure_check_s = -math.inf  # sim time of the failure detector's next sample

    # ---------------------------------------------------------------- helpers
    @property
    def t_s(self) -> float:
        return self.state.t_s if self.state is not None else 0.0

    def _limits(self) -> Limits:
        return Limits.from_params(self.params)

    def _pos(self) -> tuple:
        return tuple(self.state.pos_ned_m) if self.state is not None else (0.0, 0.0, 0.0)

    def _yaw_hold(self) -> tuple | None:
        if self.params["RCT_YAW_HOLD"] != 1 or self.state is None:
            return None
        return heading_from_yaw(to_euler(self.state.q)[2])

    def _enter(self, mode: FlightMode, plan: Plan | None) -> None:
        if mode is not self.mode:
            self.statustext(f"mode {mode.label}", 6)
        if self.landed == LandedState.TAKEOFF and mode is not FlightMode.TAKEOFF:
            self.landed = LandedState.IN_AIR  # a takeoff cut short: the land detector runs again
        self.mode = mode
        self.plan = plan
        self._still_since = None
        self._entry, self._entry_pending = None, True  # the next reference starts from the state (entry)

    def _hold_here(self) -> Plan:
        plan = Hold(self._pos())
        self._enter(FlightMode.HOLD, plan)
        return plan

    # ---------------------------------------------------------------- state input
    def on_first_state(self, state) -> None:
        """A controller started (or restarted) under a vehicle that may already fly."""
        self.state = state
        self.home_ned_m = tuple(state.pos_ned_m)
        speed = math.sqrt(sum(v * v for v in state.vel_ned_m_s))
        if -state.pos_ned_m[2] > TAKEOVER_HEIGHT_M or speed > 0.5:
            self.armed = True
            self.landed = LandedState.IN_AIR
            self.heading = self._yaw_hold()
            self.home_ned_m = (state.pos_ned_m[0], state.pos_ned_m[1], 0.0)
            self._hold_here()
            self.statustext("took over a vehicle in flight: holding", 4)

    def take_over_in_air(self) -> None:
        """Armed and in the air, holding here (a restart whose storage says the flight goes on)."""
        self.armed = True
        self.landed = LandedState.IN_AIR
        self.heading = self._yaw_hold()
        self._hold_here()

    def on_new_simulation(self) -> None:
        """The simulator restarted under the controller (``sim_watch``): forget the old flight
        (disarmed, hold, no plan, no offboard stream). The new flight's first state then goes to
        ``on_first_state`` (a new home where the vehicle now is; a vehicle the new simulation
        puts in the air is taken over)."""
        self.armed = False
        self.landed = LandedState.ON_GROUND
        self.plan = None
        self._still_since = self._landed_since = None
        self.arm_point_ned_m = None
        if self.mode is not FlightMode.HOLD:
            self._enter(FlightMode.HOLD, None)

    # ---------------------------------------------------------------- commands
    def arm(self, force: bool, sim_alive: bool) -> tuple[MavResult, str]:
        if self.armed:
            return MavResult.ACCEPTED, ""
        if not force and (not sim_alive or self.state is None):
            return MavResult.DENIED, "arming denied: no fresh state from the sim link"
        if not force and self.preflight_check is not None:
            reason = self.preflight_check()
            if reason is not None:
                return MavResult.DENIED, reason
        self.armed = True
        self._armed_at_s = self._armed_on_ground_at_s = self.t_s
        self.arm_point_ned_m = self._pos()
        self.home_ned_m = self._pos()
        self.heading = self._yaw_hold()
        self.landed = LandedState.ON_GROUND if self.landed != LandedState.IN_AIR else self.landed
        if self.mode is FlightMode.TAKEOFF:
            self._start_takeoff(self._takeoff_alt_m)
        elif self.mode is FlightMode.HOLD:
            self.plan = Hold(self._pos())
        self.statustext("armed" + (" (forced)" if force else ""), 6)
        return MavResult.ACCEPTED, ""

    def disarm(self, force: bool, reason: str = "") -> tuple[MavResult, str]:
        if not self.armed:
            return MavResult.ACCEPTED, ""
        if self.landed == LandedState.IN_AIR and not force:
            return MavResult.DENIED, "disarm denied: in the air (use force)"
        self.armed = False
        if self.landed != LandedState.IN_AIR:
            self.landed = LandedState.ON_GROUND
        self.statustext("disarmed" + (f": {reason}" if reason else ""), 6)
        if self.mode is not FlightMode.HOLD:
            self._hold_here()
        return MavResult.ACCEPTED, ""

    def set_mode(self, mode: FlightMode, wall_s: float) -> tuple[MavResult, str]:
        if mode is FlightMode.HOLD:
            self._hold_here()
        elif mode is FlightMode.TAKEOFF:
            return self.takeoff(None)
        elif mode is FlightMode.LAND:
            return self.land()
        elif mode is FlightMode.RETURN:
            return self.return_to_launch()
        elif mode is FlightMode.MISSION:
            self._enter(FlightMode.MISSION, Hold(self._pos()) if self.mission is None else None)
        elif mode is FlightMode.OFFBOARD:
            if not self.offboard_stream_ok(wall_s):
                return MavResult.DENIED, "offboard denied: no set-point in the last COM_OF_LOSS_T"
            if self.mode is not FlightMode.OFFBOARD:
                self.offboard.restart()
            self._enter(FlightMode.OFFBOARD, self.offboard)
        elif mode in self.mode_plans:
            return self.enter_mode_plan(mode, wall_s)
        else:
            return MavResult.DENIED, f"mode {mode.label} is not available"
        return MavResult.ACCEPTED, ""

    def enter_mode_plan(self, mode: FlightMode, wall_s: float, plan: Plan | None = None) -> tuple[MavResult, str]:
        """Enter a mode whose plan another module builds (orbit, follow-me, the stick modes)."""
        if mode in STICK_MODES and not self.sticks_fresh(wall_s):
            return MavResult.DENIED, f"{mode.label} mode denied: no manual control input (MANUAL_CONTROL)"
        if plan is None:
            plan, reason = self.mode_plans[mode](self)
            if plan is None:
                return MavResult.DENIED, reason
        self._enter(mode, plan)
        return MavResult.ACCEPTED, ""

    def sticks_fresh(self, wall_s: float) -> bool:
        return self.sticks is not None and self.sticks.fresh(wall_s, self.params["COM_RC_LOSS_T"])

    _takeoff_alt_m: float = 2.5

    def takeoff(self, alt_above_home_m: float | None) -> tuple[MavResult, str]:
        if alt_above_home_m is None or not math.isfinite(alt_above_home_m):
            alt_above_home_m = self.params["MIS_TAKEOFF_ALT"]
        if not 0.0 < alt_above_home_m <= 1000.0:
            return MavResult.DENIED, f"takeoff denied: altitude {alt_above_home_m:g} m above home is out of range"
        if self.landed == LandedState.IN_AIR and self.armed:
            return MavResult.DENIED, "takeoff denied: already in the air"
        self._takeoff_alt_m = alt_above_home_m
        self._enter(FlightMode.TAKEOFF, Hold(self._pos()))
        if self.armed:
            self._start_takeoff(alt_above_home_m)
        return MavResult.ACCEPTED, ""

    def _start_takeoff(self, alt_above_home_m: float) -> None:
        p0 = self._pos()
        home_z = self.home_ned_m[2] if self.home_ned_m is not None else p0[2]
        target = (p0[0], p0[1], home_z - alt_above_home_m)
        seg = segment(p0, target, self.t_s, self._limits(), self.params["MPC_TKO_SPEED"])
        self.plan = SegmentPlan([seg])
        self.landed = LandedState.TAKEOFF
        self.statustext(f"takeoff to {alt_above_home_m:.1f} m", 6)

    def land(self) -> tuple[MavResult, str]:
        self._enter(FlightMode.LAND, LandPlan(self._pos(), self.t_s, self._limits().land_speed_m_s))
        return MavResult.ACCEPTED, ""

    def return_to_launch(self) -> tuple[MavResult, str]:
        if self.returns is not None:
            return self.returns.start(self)
        if self.home_ned_m is None:
            return MavResult.DENIED, "return denied: no home position"
        limits = self._limits()
        plan = return_plan(self._pos(), self.home_ned_m, self.t_s, self.params["RTL_RETURN_ALT"], limits,
                           limits.land_speed_m_s)
        self._enter(FlightMode.RETURN, plan)
        return MavResult.ACCEPTED, ""

    def geofence_hold(self, point_ned_m) -> None:
        """Hold mode, braking to a stop at ``point_ned_m`` (a geofence breach)."""
        from mavreact.vehicle.navigator.geofence import BrakePlan
        state = self.state
        vel = tuple(state.vel_ned_m_s) if state is not None else (0.0, 0.0, 0.0)
        self._enter(FlightMode.HOLD, BrakePlan.stopping(self._pos(), vel, point_ned_m, self.t_s))

    def reposition(self, target_ned_m, speed_m_s: float | None, yaw_rad: float | None) -> tuple[MavResult, str]:
        if not self.armed or self.landed != LandedState.IN_AIR:
            return MavResult.DENIED, "reposition denied: not flying"
        p0 = self._pos()
        self._enter(FlightMode.HOLD, SegmentPlan([segment(p0, target_ned_m, self.t_s, self._limits(), speed_m_s)]))
        if yaw_rad is not None and self.params["RCT_YAW_HOLD"] == 1:
            self.heading = heading_from_yaw(yaw_rad)
        return MavResult.ACCEPTED, ""

    def fly_setpoint(self, pos_ned_m) -> None:
        """Arm now and track a constant set-point with no yaw control (the paper's case 1)."""
        self.armed = True
        self.heading = None
        self.offboard.update(tuple(pos_ned_m), None, None)
        self.offboard.fixed = True
        self.offboard_persistent = True
        self.landed = LandedState.IN_AIR
        self._enter(FlightMode.OFFBOARD, self.offboard)

    # ---------------------------------------------------------------- offboard stream
    def offboard_setpoint(self, pos, vel, acc, yaw_rad, wall_s: float, yaw_rate_rad_s: float | None = None) -> None:
        """A SET_POSITION_TARGET_LOCAL_NED, already in local NED (``offboard.to_local``)."""
        self.offboard.update(pos, vel, acc, yaw_rad, yaw_rate_rad_s)
        if yaw_rad is not None and self.params["RCT_YAW_HOLD"] == 1 and self.mode is FlightMode.OFFBOARD:
            self.heading = heading_from_yaw(yaw_rad)
        self.offboard_wall_s = wall_s

    def offboard_attitude(self, target, wall_s: float) -> None:
        """A SET_ATTITUDE_TARGET (``control.attitude.AttitudeTarget``)."""
        self.offboard.update_attitude(target)
        self.offboard_wall_s = wall_s

    def offboard_stream_ok(self, wall_s: float) -> bool:
        return accepts(self.offboard_wall_s, wall_s, self.params["COM_OF_LOSS_T"])

    def tick_wall(self, wall_s: float) -> None:
        if self.mode is FlightMode.OFFBOARD and not self.offboard_persistent:
            if not self.offboard_stream_ok(wall_s):
                self.statustext("offboard set-points lost: holding", 4)
                self._hold_here()
        elif self.mode in STICK_MODES and self.armed and not self.sticks_fresh(wall_s):
            self._sticks_lost()

    def _sticks_lost(self) -> None:
        """PX4's manual-control loss failsafe in a stick mode (``NAV_RCL_ACT``)."""
        action = int(self.params["NAV_RCL_ACT"])
        if action == 0:
            return
        self.statustext("manual control lost", 4)
        if action == 3 or self.landed != LandedState.IN_AIR:
            self.land()
        elif action == 2 and self.home_ned_m is not None:
            self.return_to_launch()
        else:
            self._hold_here()

    # ---------------------------------------------------------------- control step
    def step(self, state) -> Reference | AttitudeTarget | None:
        """The law's reference (a position one, or attitude set-points), or None: motors off."""
        first = self.state is None
        self.state = state
        if first:
            self.on_first_state(state)
        if self.geofence is not None:
            self.geofence.step(self, state)
        if not self.armed:
            self.failure_detector.reset()
            return None
        t = state.t_s
        if periodic_due(self._next_failure_check_s, t, FAILURE_DETECTOR_PERIOD_S):  # at PX4's commander rate
            self._next_failure_check_s = next_tick(self._next_failure_check_s, t, FAILURE_DETECTOR_PERIOD_S)
            if self.failure_detector.step(t, state.q):
                self._on_attitude_failure()
                if not self.armed:
                    return None
        plan = self.plan
        if self.mode is MISSION and self.mission is not None:
            ref = self._mission_reference(t, self._plan_state(state))
            if ref is not None:
                ref = self._from_state(t, state, ref)
                self._land_detector(t, state, ref)
                return self._idle_on_ground(ref)
            plan = self.plan
        if plan is None:
            plan = self._hold_here()
        target = plan.attitude_target(t, state)
        if target is not None:
            self._entry, self._entry_pending = None, False  # an attitude set-point is flown as it is
            self._attitude_land_detector(t, state, target)
            return target if self.landed != ON_GROUND or self.mode in TAKES_OFF else None
        plan_state = self._plan_state(state)
        pos, vel, acc = plan.sample(t, plan_state)
        jerk, snap = plan.jerk_snap(t, plan_state)  # plans that give none (sticks, braking): zero
        heading, yaw_rate = self.heading, 0.0
        yaw = plan.yaw_reference(t, state)
        if yaw is not None:
            heading, yaw_rate = yaw
        ref = self._from_state(t, state, Reference(pos, vel, acc, heading, yaw_rate, jerk, snap))
        if self.mode is TAKEOFF and self.landed != ON_GROUND and plan.done(t, state):
            if abs(state.pos_ned_m[2] - pos[2]) < TAKEOFF_DONE_M:
                self.landed = IN_AIR
                self._enter(FlightMode.HOLD, Hold(pos))
        self._land_detector(t, state, ref)
        return self._idle_on_ground(ref)

    def _plan_state(self, state):
        """The state as the mode's plan sees it: minus the entry's offset (``entry.Entry``)."""
        return state if self._entry is None else self._entry.plan_state(state)

    def _from_state(self, t: float, state, ref: Reference) -> Reference:
        """``ref`` started from the present state when the mode was just entered (``entry``)."""
        if self._entry_pending:
            self._entry_pending = False
            if self.landed != ON_GROUND:
                from mavreact.vehicle.navigator.entry import Entry
                self._entry = Entry.start(state, ref, t, self.params)
        entry = self._entry
        if entry is None:
            return ref
        ref = entry.apply(t, ref)
        if entry.done:
            self._entry = None
        return ref

    def _on_attitude_failure(self) -> None:
        """PX4's answer to an attitude failure (``failsafe.cpp``): disarm in the first
        COM_SPOOLUP_TIME + 3 s after arming, flight termination when CBRK_FLIGHTTERM is not
        121212, else a warning only (PX4's default)."""
        action = self.failure_detector.action(self._armed_since_s())
        if action != "warn":
            self.disarm(True, "attitude failure" + (" (flight termination)" if action == "terminate" else ""))

    def _armed_since_s(self) -> float:
        return self.t_s - self._armed_on_ground_at_s

    def _mission_reference(self, t, state) -> Reference | None:
        mission = self.mission
        assert mission is not None  # MISSION mode with a mission service (``step``)
        ref = mission.reference(t, state)
        if ref is None:
            if mission.take_return_request():
                # a NAV_RETURN_TO_LAUNCH item: Return mode, as PX4's commander switches to AUTO_RTL
                result, reason = self.return_to_launch()
                if self.mode is FlightMode.RETURN:
                    return None
                self.statustext(f"mission return item: {reason}; holding", 4)
            else:
                self.statustext("mission finished: holding", 6)
            self._hold_here()
        return ref

    def _idle_on_ground(self, ref: Reference) -> Reference | None:
        if self.landed == ON_GROUND and self.mode not in TAKES_OFF:
            return None
        return ref

    def _descent_commanded(self, t: float, state, ref: Reference) -> bool:
        """Is the vehicle being asked to go down (so that not moving means touchdown)?"""
        if self.mode in (LAND, RETURN) and self.plan is not None:
            steady = self.plan.descending_steadily(t)
            if steady is not None:
                return steady
        # As PX4's land detector: only a descending *velocity* set-point counts. A position
        # set-point below the vehicle is not a descent (it is what an overshoot above a hold
        # point looks like, and treating it as one cut the motors of a vehicle taken over in
        # flight at the top of its climb).
        return ref.vel_ned_m_s[2] > 0.05

    def _land_detector(self, t: float, state, ref: Reference) -> None:
        pz, vz = state.pos_ned_m[2], state.vel_ned_m_s[2]
        if self.landed == ON_GROUND:
            base = self.arm_point_ned_m[2] if self.arm_point_ned_m is not None else 0.0
            if self.mode in TAKES_OFF and base - pz > AIRBORNE_HEIGHT_M:
                self.landed = TAKING_OFF if self.mode is TAKEOFF else IN_AIR
            else:
                self._auto_disarm(t)
                return
        if self.landed == TAKING_OFF:
            return
        descending = self._descent_commanded(t, state, ref) and self._entry is None  # not while braking
        if self.landed == IN_AIR and self.mode in (LAND, RETURN) and descending:
            self.landed = LANDING
        # the reference's lag first: the parameter is read only when it is below the vehicle (landing)
        still = ref.pos_ned_m[2] - pz > TOUCHDOWN_LAG_M and abs(vz) < self.params["LNDMC_Z_VEL_MAX"]
        if descending and still:
            if self._still_since is None:
                self._still_since = t
            elif t - self._still_since >= TOUCHDOWN_TIME_S:
                self._touchdown(t)
        else:
            self._still_since = None

    def _attitude_land_detector(self, t: float, state, target) -> None:
        """Attitude and body-rate set-points: airborne once above the arming point, touchdown
        when the thrust is below half the hover thrust and the vehicle does not move."""
        base = self.arm_point_ned_m[2] if self.arm_point_ned_m is not None else 0.0
        if self.landed == ON_GROUND:
            if base - state.pos_ned_m[2] > AIRBORNE_HEIGHT_M:
                self.landed = IN_AIR
            else:
                self._auto_disarm(t)
            return
        hover_n = self.params.mass_kg * WORLD_GRAVITY_M_S2
        still = abs(state.vel_ned_m_s[2]) < self.params["LNDMC_Z_VEL_MAX"]
        if target.thrust_n < LOW_THRUST_FRACTION * hover_n and still:
            if self._still_since is None:
                self._still_since = t
            elif t - self._still_since >= TOUCHDOWN_TIME_S:
                self._touchdown(t)
        else:
            self._still_since = None

    def _touchdown(self, t: float) -> None:
        self.landed = LandedState.ON_GROUND
        self._landed_since = t
        self._still_since = None
        self._disarm_after_landing = True
        if self.mode is FlightMode.MISSION and self.mission is not None:
            self._disarm_after_landing = bool(self.mission.wants_disarm())
        self.statustext("landed", 6)

    def _auto_disarm(self, t: float) -> None:
        if self._landed_since is not None:
            if self._disarm_after_landing and t - self._landed_since >= self.params["COM_DISARM_LAND"]:
                self._landed_since = None
                self.disarm(False, "landed")
        elif t - self._armed_at_s >= self.params["COM_DISARM_PRFLT"] and self.mode not in TAKES_OFF:
            self.disarm(False, "not taken off")

    # ---------------------------------------------------------------- reports
    def landing_phase(self) -> bool:
        """Descending to touchdown (LAND, RETURN's landing, a mission's LAND/RTL item) or on
        the ground: the reference is then allowed below the vehicle, out of its reach."""
        if self.landed in (LANDING, ON_GROUND):
            return True
        if self.mode is LAND:
            return True
        if self.mode is RETURN:
            return isinstance(self.plan, ThenPlan) and isinstance(self.plan.second, LandPlan)
        if self.mode is MISSION and self.mission is not None:
            return bool(self.mission.wants_disarm())
        return False

    @property
    def in_air(self) -> bool:
        return self.landed != ON_GROUND
