"""The vehicle's speed caps hold in every mode that flies the auto limits: cruise within
``MPC_XY_VEL_MAX``, climb and takeoff within ``MPC_Z_VEL_MAX_UP``, descent and landing within
``MPC_Z_VEL_MAX_DN`` (PX4's ``PositionControl::setConstraints``), a mission's DO_CHANGE_SPEED
included; Land flown on the plant descends no faster than ``MPC_Z_VEL_MAX_DN``."""
from __future__ import annotations

from types import SimpleNamespace

from _autopilot_rig import Rig

from mavreact.mission import flight
from mavreact.mission.items import FRAME_MISSION, MissionItem
from mavreact.mission.limits import Limits
from mavreact.vehicle.services.params import ParamTable


def _params(**values) -> ParamTable:
    p = ParamTable()
    for name, value in values.items():
        assert p.set(name, value)[1] == ""
    return p


def test_that_the_auto_speeds_are_kept_within_the_speed_caps():
    lim = Limits.from_params(_params(MPC_XY_CRUISE=18.0, MPC_XY_VEL_MAX=10.0, MPC_Z_V_AUTO_UP=6.0, MPC_TKO_SPEED=5.0,
                                     MPC_Z_VEL_MAX_UP=2.5, MPC_Z_V_AUTO_DN=3.0, MPC_LAND_SPEED=2.0,
                                     MPC_Z_VEL_MAX_DN=1.2))
    assert (lim.cruise_speed_m_s, lim.climb_speed_m_s, lim.takeoff_speed_m_s) == (10.0, 2.5, 2.5)
    assert (lim.descent_speed_m_s, lim.land_speed_m_s) == (1.2, 1.2)
    assert Limits.from_params(ParamTable()) == Limits()  # the defaults are within the caps


def test_that_a_mission_speed_change_is_flown_at_most_at_the_cap():
    lim = Limits.from_params(_params(MPC_XY_VEL_MAX=10.0))
    ex = SimpleNamespace(limits=lim, default_limits=lim)
    flight.change_speed(ex, MissionItem(0, FRAME_MISSION, 178, param1=1.0, param2=15.0))
    assert ex.limits.cruise_speed_m_s == 10.0
    flight.change_speed(ex, MissionItem(1, FRAME_MISSION, 178, param1=2.0, param2=9.0))
    assert ex.limits.climb_speed_m_s == 3.0


def test_that_land_descends_no_faster_than_the_descent_cap():
    rig = Rig()
    rig.params.set("MPC_LAND_SPEED", 3.0)
    rig.run(0.1)
    rig.ap.arm(False, sim_alive=True)
    rig.ap.takeoff(20.0)
    assert rig.run(40.0, until=lambda r: r.ap.mode.name == "HOLD")
    rig.run(2.0)
    rig.ap.land()
    fastest = 0.0
    while rig.ap.armed and rig.k < 250 * 200:
        rig.run(0.1)
        fastest = max(fastest, rig.x[9])
    assert not rig.ap.armed and fastest <= rig.params["MPC_Z_VEL_MAX_DN"] + 0.1
