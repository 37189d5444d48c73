"""Which module builds the plan of each mode the autopilot does not fly itself: orbit,
follow-me and the stick modes (``Autopilot.mode_plans``)."""
from __future__ import annotations

from typing import TYPE_CHECKING

from mavreact.protocol.modes import STICK_MODES, FlightMode
from mavreact.vehicle.navigator.follow import follow_mode_plan
from mavreact.vehicle.navigator.manual import stick_mode_plan
from mavreact.vehicle.navigator.orbit import orbit_mode_plan

if TYPE_CHECKING:
    from mavreact.vehicle.commander.state_machine import ModePlanBuilder


def mode_plan_builders() -> dict[FlightMode, ModePlanBuilder]:
    """FlightMode -> ``build(autopilot) -> (plan | None, reason)``."""
    builders = {FlightMode.ORBIT: orbit_mode_plan, FlightMode.FOLLOW: follow_mode_plan}
    builders.update({mode: stick_mode_plan(mode) for mode in STICK_MODES})
    return builders
