"""A closed-loop rig for the mode state machine: the in-process plant (sitl's motors model, 250 Hz
control, 1 kHz physics) flown by ``Autopilot`` and the controller ``RCT_CTRL`` selects inside the
flight envelope (``mavreact.vehicle.control_step``), the way the controller process flies it
through MAVLink. Shared by the commander's and the navigator's tests."""
from __future__ import annotations

from mavreact.control.attitude import AttitudeTarget
from mavreact.control.mixer import mix
from mavreact.estimation.state import VehicleState
from mavreact.vehicle.commander.state_machine import Autopilot
from mavreact.vehicle.control_step import controls
from mavreact.vehicle.services.params import ParamTable
from sitl.airframe import load_airframe
from sitl.fastpath import motors_steps
from sitl.model import PlantParams

PLANT = PlantParams.from_airframe(load_airframe())
RATE_HZ = 250


class Rig:
    def __init__(self, x0=None) -> None:
        self.params = ParamTable()
        self.texts: list[str] = []
        self.ap = Autopilot(self.params, lambda text, sev=6: self.texts.append(text))
        self.x = tuple(x0) if x0 is not None else (0.0, 0.0, 0.0, 1.0) + (0.0,) * 13
        self.k = 0
        self.motors_off_while_disarmed = True

    def state(self) -> VehicleState:
        x = self.x
        return VehicleState(self.k * 4000, x[0:3], x[7:10], x[3:7], x[10:13], 0.0, 0.0, 0.0)

    def run(self, seconds: float, until=None) -> bool:
        for _ in range(int(seconds * RATE_HZ)):
            st = self.state()
            ref = self.ap.step(st)
            if ref is None:
                u = (0.0, 0.0, 0.0, 0.0)
            elif isinstance(ref, AttitudeTarget):
                u = mix(*controls(st, None, ref, self.params), self.params.mixer_geometry)
            else:
                assert self.ap.armed
                u = mix(*controls(st, ref, None, self.params), self.params.mixer_geometry)
            self.x = motors_steps(self.x, *u, PLANT, 1e-3, 4)
            self.k += 1
            if until is not None and until(self):
                return True
        return False

    @property
    def pos(self):
        return self.x[0:3]
