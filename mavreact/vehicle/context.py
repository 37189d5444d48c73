"""What the vehicle offers to the ground-link handlers (``mavreact.vehicle.link.registry``) and
to its services (the mission service, logs, FTP, calibration): one small, explicit facade.

The link: ``send(msg, link=None, compid=None, to=None)`` (None: every ground link; ``to``: the
request it answers, whose sender gets it too), ``answer(inbound, msg)`` (to the sender of ``inbound``
only), ``requester()`` (the request being handled), ``send_named(name, link=None)`` / ``message(name)``
(a telemetry message by name), ``statustext(text, severity, link=None, to=None)``; the gate: ``write_allowed(inbound)`` (the
signing rule), ``admits(inbound)``, ``reject()`` (counts a well-formed frame with unusable
content); the facts: ``sysid``, ``wall()``, ``sim_alive()``, ``home`` (``sitl.geodesy.Home`` of
the home position, or None), ``home_alt_m()``, ``origin`` (the local NED origin), ``params``
(the ``ParamTable``), ``t_s`` (latest sim time), ``state`` (latest ``VehicleState`` or None),
``sensors`` (the latest IMU and GPS samples), ``terrain``, ``estimator`` (its ``frame``); the
collaborators a handler acts on: ``autopilot``, ``payload``, ``streams(link)`` (the links' schedules),
``mission``, ``battery``; ``heard_ground_station()`` (a ground station's heartbeat), ``set_mode``
and ``run_command``.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the types only: the context is built by the vehicle that holds them
    from mavreact.vehicle.commander.state_machine import Autopilot
    from mavreact.vehicle.link.mission_protocol import MissionService
    from mavreact.vehicle.link.registry import Inbound, Registry
    from mavreact.vehicle.link.streams import Scheduler
    from mavreact.vehicle.payload.service import Payload
    from mavreact.vehicle.services.battery import Battery
    from mavreact.vehicle.services.params import ParamTable
    from mavreact.vehicle.simlink.sensors import SensorReadings


class VehicleContext:
    def __init__(self, vehicle) -> None:
        self._vehicle = vehicle

    # ------------------------------------------------------------------ the link
    def send(self, msg, link=None, compid: int | None = None, to: Inbound | None = None) -> None:
        self._vehicle.send(msg, link, compid, to)

    def requester(self) -> Inbound | None:
        """The request being handled now (None outside a handler): a service that answers it
        later, over many steps, sends ``to=`` it, so its sender gets every answer."""
        return self._vehicle._answering

    def answer(self, inbound: Inbound, msg) -> None:
        """``msg`` to the sender of ``inbound`` only (on UDP: its address, admitted or not)."""
        inbound.link.answer(msg, inbound.address)

    def send_named(self, name: str, link=None) -> bool:
        return self._vehicle.send_named(name, link)

    def message(self, name: str):
        """The telemetry message ``name`` as it stands now (``streams.ON_REQUEST``), or None."""
        return self._vehicle.named_message(name)

    def statustext(self, text: str, severity: int = 6, link=None, to: Inbound | None = None) -> None:
        self._vehicle.statustext(text, severity, link, to)

    @property
    def registry(self) -> Registry:
        """The vehicle's ``link.registry.Registry`` (the core's handlers and its services')."""
        return self._vehicle.registry

    # ------------------------------------------------------------------ the gate
    def write_allowed(self, inbound: Inbound) -> bool:
        return self._vehicle.write_allowed(inbound)

    def admits(self, inbound: Inbound) -> bool:
        return self._vehicle.admits(inbound)

    def reject(self) -> None:
        """A well-formed frame with unusable content (NaN, absurd values, an unknown parameter)."""
        self._vehicle.rejected += 1

    def unsupported(self) -> None:
        """A legal request this vehicle does not support (answered UNSUPPORTED): not bad input."""
        self._vehicle.unsupported += 1

    # ------------------------------------------------------------------ facts
    @property
    def sysid(self) -> int:
        return self._vehicle.sysid

    def wall(self) -> float:
        return self._vehicle.wall()

    def sim_alive(self) -> bool:
        return self._vehicle.sim_alive()

    def send_to_simulator(self, command: int, params) -> bool:
        """A ``COMMAND_LONG`` to the simulator over the sim link (what only the plant can do: a
        motor failure); False when the sim link is down."""
        return self._vehicle.sim.send_command(command, params)

    def set_simulator_param(self, name: str, value: float) -> bool:
        """A ``PARAM_SET`` of one of the simulator's parameters (``SIM_WIND_*``); False when the
        sim link is down."""
        return self._vehicle.sim.send_param(name, value)

    @property
    def home(self):
        return self._vehicle.home_geodetic()

    def home_alt_m(self) -> float:
        return self._vehicle.home_alt_m()

    @property
    def origin(self):
        return self._vehicle.origin

    @property
    def params(self) -> ParamTable:
        return self._vehicle.params

    @property
    def t_s(self) -> float:
        return self._vehicle.autopilot.t_s

    @property
    def terrain(self):
        """The terrain model of ``--terrain`` (None: flat ground at home's altitude)."""
        return self._vehicle.terrain

    @property
    def sensors(self) -> SensorReadings:
        return self._vehicle.sensors

    @property
    def state(self):
        return self._vehicle.autopilot.state

    @property
    def estimator(self):
        """The estimator flying now (its ``frame``: NED <-> geodetic); a new simulation may replace it."""
        return self._vehicle.estimator

    # ------------------------------------------------------------------ collaborators
    @property
    def autopilot(self) -> Autopilot:
        return self._vehicle.autopilot

    @property
    def payload(self) -> Payload:
        return self._vehicle.payload

    def streams(self, link) -> list[Scheduler]:
        """The telemetry schedule of ``link`` (each link has its own, as each PX4 mavlink
        instance has), or of every ground link when ``link`` is None (a command from the
        vehicle itself)."""
        return [link.streams] if link is not None else [lk.streams for lk in self._vehicle.links]

    @property
    def mission(self) -> MissionService:
        return self._vehicle.mission

    @property
    def battery(self) -> Battery:
        """The simulated battery."""
        return self._vehicle.battery

    def heard_ground_station(self) -> None:
        """A ground station that may command the vehicle is there: the data-link failsafe hears it."""
        v = self._vehicle
        v.gcs_heartbeat_wall = v.wall()
        v.failsafe.heartbeat(v.gcs_heartbeat_wall)

    def set_mode(self, mode):
        """Switch flight mode (a ``modes.FlightMode``); returns (MavResult, reason)."""
        return self._vehicle.autopilot.set_mode(mode, self._vehicle.wall())

    def run_command(self, cmd):
        """Run a ``commands.Command`` through the vehicle's command handler, as COMMAND_LONG /
        COMMAND_INT would (no answer is sent: a mission item has no one to answer);
        returns (MavResult, reason)."""
        from mavreact.vehicle.link.commands import dispatch
        return dispatch(self, cmd, None)
