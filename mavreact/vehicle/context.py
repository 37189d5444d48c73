"""What the vehicle offers to plug-in services (the mission service, the bus).

``MissionService(ctx)`` gets one of these: ``send(msg, link=None)`` (None: every ground link),
``statustext(text, severity)``, ``write_allowed(msg, link)`` (the signing rule), ``home``
(``sitl.geodesy.Home`` of the home position, or None), ``origin`` (the local NED origin),
``params`` (the ``ParamTable``), ``sysid``, ``t_s`` (latest sim time) and ``state`` (latest
``VehicleState`` or None), ``sensors`` (``sensors.SensorReadings``: the latest IMU and GPS samples).
"""
from __future__ import annotations


class VehicleContext:
    def __init__(self, vehicle) -> None:
        self._vehicle = vehicle

    def send(self, msg, link=None) -> None:
        self._vehicle.send(msg, link)

    def statustext(self, text: str, severity: int = 6) -> None:
        self._vehicle.statustext(text, severity)

    def write_allowed(self, msg, link) -> bool:
        return self._vehicle.write_allowed(msg, link)

    @property
    def home(self):
        return self._vehicle.home_geodetic()

    @property
    def origin(self):
        return self._vehicle.origin

    @property
    def params(self):
        return self._vehicle.params

    @property
    def sysid(self) -> int:
        return self._vehicle.sysid

    @property
    def t_s(self) -> float:
        return self._vehicle.autopilot.t_s

    @property
    def terrain(self):
        """The terrain model of ``--terrain`` (None: flat ground at home's altitude)."""
        return getattr(self._vehicle, "terrain", None)

    @property
    def sensors(self):
        return self._vehicle.sensors

    @property
    def state(self):
        return self._vehicle.autopilot.state

    def set_mode(self, mode):
        """Switch flight mode (a ``modes.FlightMode``); returns (MavResult, reason)."""
        return self._vehicle.autopilot.set_mode(mode, self._vehicle.wall())

    @property
    def autopilot(self):
        return self._vehicle.autopilot

    def run_command(self, cmd):
        """Run a ``commands.Command`` through the vehicle's command handler, as COMMAND_LONG /
        COMMAND_INT would (no answer is sent: a mission item has no one to answer);
        returns (MavResult, reason)."""
        from mavreact.vehicle.link.commands import dispatch
        return dispatch(self._vehicle, cmd, None)
