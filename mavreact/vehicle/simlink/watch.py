"""What the controller does about its simulator: a lost sim link, and a new simulation.

- **Sim link down** (no frame from the simulator for ``SIM_LOSS_S`` of wall time; a simulator
  held by its sim-time gate, ``sitl.gate``, sends no state but a HEARTBEAT every 0.15 s, so it is
  alive, held, while a killed one goes silent and is lost): commands that need the vehicle
  to move (``MOVING_COMMANDS``, a mode change to anything but hold) are answered
  ``MAV_RESULT_TEMPORARILY_REJECTED``, as PX4 answers what it cannot carry out now; disarming
  stays possible. The streams that report the vehicle's state (``STATE_STREAMS``) stop, so a
  ground station never sees a stale position as fresh (HEARTBEAT says ``MAV_STATE_CRITICAL``
  and SYS_STATUS clears the sensor health bits meanwhile).
- **A new simulation** (``new_simulation``): sim time went backwards, or the simulator's own
  position (``HIL_STATE_QUATERNION``'s, ``simulator_position_m``) jumped further than the vehicle
  can fly between two states. Never the estimate's: an EKF that diverges (a stuck gyro) or resets
  onto GPS moves further than that and is still the same flight. The simulator was restarted
  under the controller: the vehicle is treated as a new vehicle on the ground (disarmed, a new home
  where it now is, hold), the mission kept but not flown until started again, so nothing is
  flown towards a target of the old simulation. Until the new simulation's first state (an EKF
  aligns again for about a second) the streams of ``NEW_SIMULATION_HELD`` stay silent: the old
  simulation's position, speed, GPS fix and home are never sent as fresh.
"""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from sitl.geodesy import metres_per_degree
from sitl.units import DEG_E7_PER_DEG, e7_to_deg, mm_to_m

MAX_SPEED_M_S = 100.0  # no multicopter here moves faster between two states
JUMP_SLACK_M = 5.0

MOVING_COMMANDS = frozenset({
    mavlink.MAV_CMD_COMPONENT_ARM_DISARM,  # arming only (param1 = 1), see needs_motion
    mavlink.MAV_CMD_NAV_TAKEOFF, mavlink.MAV_CMD_NAV_LAND, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH,
    mavlink.MAV_CMD_NAV_LOITER_UNLIM, mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_CMD_DO_REPOSITION,
    mavlink.MAV_CMD_MISSION_START, mavlink.MAV_CMD_DO_ORBIT, mavlink.MAV_CMD_DO_CHANGE_SPEED,
    mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, mavlink.MAV_CMD_DO_FOLLOW,
})

STATE_STREAMS = frozenset({
    "ATTITUDE", "ATTITUDE_QUATERNION", "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT", "GPS_RAW_INT", "VFR_HUD",
    "POSITION_TARGET_LOCAL_NED", "NAV_CONTROLLER_OUTPUT", "NAMED_VALUE_FLOAT", "HIGHRES_IMU", "SCALED_IMU",
    "RAW_IMU", "ODOMETRY", "ESTIMATOR_STATUS", "ORBIT_EXECUTION_STATUS", "GIMBAL_DEVICE_ATTITUDE_STATUS",
})

# From a new simulation's detection until its first state (the EKF aligns again for about a
# second), the old simulation's state, GPS fix and home are not sent as the vehicle's.
NEW_SIMULATION_HELD = STATE_STREAMS | {"HOME_POSITION"}

REJECTED_REASON = "sim link down: no vehicle state, cannot move now"


def needs_motion(command: int, params: tuple) -> bool:
    """Does this MAV_CMD need the vehicle to move (so that it cannot be carried out without a
    simulator)? Disarming does not."""
    if command not in MOVING_COMMANDS:
        return False
    if command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
        return params[0] == 1
    if command == mavlink.MAV_CMD_DO_SET_MODE:
        from mavreact.protocol.modes import FlightMode, mode_from_px4
        try:
            return mode_from_px4(int(params[1]), int(params[2])) is not FlightMode.HOLD
        except (ValueError, OverflowError):  # NaN or inf: the command table refuses it
            return False
    return True


def simulator_position_m(lat_e7: int, lon_e7: int, alt_mm: int, scale: tuple[float, float]) -> tuple:
    """The simulator's position in ``HIL_STATE_QUATERNION``'s integers as north, east, down
    metres on a plane scaled at the home's latitude (``sitl.geodesy.metres_per_degree``): differences between
    two states are their distance to well under a metre at any range a jump test looks at."""
    m_lat, m_lon = scale
    return (e7_to_deg(lat_e7) * m_lat, e7_to_deg(lon_e7) * m_lon, -mm_to_m(alt_mm))


def new_simulation(last_usec: int | None, last_pos_ned_m, time_usec: int, pos_ned_m) -> str | None:
    """Why the state at ``time_usec``/``pos_ned_m`` belongs to a new simulation rather than the
    one of the last state, or None (pure)."""
    if last_usec is None or last_pos_ned_m is None:
        return None
    if time_usec < last_usec:
        return f"sim time went back from {last_usec / 1e6:.2f} s to {time_usec / 1e6:.2f} s"
    dt_s = (time_usec - last_usec) / 1e6
    jump_m = math.dist(last_pos_ned_m, pos_ned_m)
    if jump_m > JUMP_SLACK_M + MAX_SPEED_M_S * dt_s:
        return f"the position jumped {jump_m:.1f} m in {dt_s:.3f} s of sim time"
    return None


class SimulationWatch:
    """``new_simulation`` over the states as they come: the simulator's position on a plane
    scaled at the origin's latitude, and the last state's sim time and position."""

    def __init__(self, origin_lat_deg: float) -> None:
        m_lat, m_lon = metres_per_degree(origin_lat_deg)
        self._m_per_e7 = (m_lat / DEG_E7_PER_DEG, m_lon / DEG_E7_PER_DEG)  # metres per degE7 unit
        self._last_usec: int | None = None
        self._last_pos_m: tuple | None = None

    def check(self, msg) -> str | None:
        """Why ``msg`` (a ``HIL_STATE_QUATERNION``) belongs to a new simulation, or None."""
        m_lat, m_lon = self._m_per_e7  # simulator_position_m, written out (once per control step)
        pos = (msg.lat * m_lat, msg.lon * m_lon, -(msg.alt / 1000.0))
        t, last_usec, last_pos = msg.time_usec, self._last_usec, self._last_pos_m
        self._last_usec, self._last_pos_m = t, pos
        if last_usec is None or last_pos is None:
            return None
        if t < last_usec or math.dist(last_pos, pos) > JUMP_SLACK_M + MAX_SPEED_M_S * ((t - last_usec) / 1e6):
            return new_simulation(last_usec, last_pos, t, pos)  # the reason, said
        return None
