"""The data-link failsafe: ground-station heartbeat loss while flying a mission or offboard.

As PX4's ``COM_DL_LOSS_T``: once a ground station (a ``HEARTBEAT`` of type GCS, on any link)
has been heard, silence longer than ``COM_DL_LOSS_T`` seconds of wall time is a lost data link
(0 disables the check). The loss is reported once (``STATUSTEXT`` critical); if the vehicle is
armed, in the air and in MISSION or OFFBOARD, it starts a return (RETURN mode, as PX4's
``NAV_DLL_ACT`` = return). A heartbeat again reports the link regained; the vehicle stays in
the mode the failsafe chose, as PX4 does. Wall time, not sim time: the ground station lives on
the wall clock (docs/architecture.md, "Timeouts about the ground link use wall time").
"""
from __future__ import annotations

import enum

from mavreact.protocol.modes import FlightMode

SEV_CRITICAL, SEV_NOTICE = 2, 5
ACTS_IN = frozenset({FlightMode.MISSION, FlightMode.OFFBOARD})


class LinkEvent(enum.Enum):
    NONE = "none"
    LOST = "lost"
    REGAINED = "regained"


def link_event(was_lost: bool, last_heartbeat_s: float | None, now_s: float, loss_timeout_s: float) -> LinkEvent:
    """What happened to the data link now (pure): LOST, REGAINED or NONE."""
    if last_heartbeat_s is None or loss_timeout_s <= 0:
        return LinkEvent.REGAINED if was_lost else LinkEvent.NONE
    silent = now_s - last_heartbeat_s > loss_timeout_s
    if silent and not was_lost:
        return LinkEvent.LOST
    if not silent and was_lost:
        return LinkEvent.REGAINED
    return LinkEvent.NONE


class DatalinkFailsafe:
    """Tracks the GCS heartbeat and acts on the autopilot (``tick`` from the wall-clock timer)."""

    def __init__(self, autopilot, params, statustext) -> None:
        self.autopilot = autopilot
        self.params = params
        self.statustext = statustext
        self.last_heartbeat_s: float | None = None
        self.lost = False
        self.acted = False  # the return for this loss has been commanded
        self.triggers = 0

    def heartbeat(self, now_s: float) -> None:
        self.last_heartbeat_s = now_s

    def tick(self, now_s: float) -> None:
        timeout = self.params["COM_DL_LOSS_T"]
        event = link_event(self.lost, self.last_heartbeat_s, now_s, timeout)
        if event is LinkEvent.LOST:
            self.lost, self.acted = True, False
            self.statustext(f"data link lost: no GCS heartbeat for {timeout:g} s", SEV_CRITICAL)
        elif event is LinkEvent.REGAINED:
            self.lost = False
            self.statustext("data link regained", SEV_NOTICE)
        if self.lost and not self.acted and self._should_return():
            self.acted = True
            self.triggers += 1
            self.statustext("failsafe: data link lost, returning", SEV_CRITICAL)
            self.autopilot.return_to_launch()

    def _should_return(self) -> bool:
        ap = self.autopilot
        return (ap.armed and ap.in_air and ap.mode in ACTS_IN
                and not ap.offboard_persistent)  # --fly-setpoint (bench flights) has no ground station
