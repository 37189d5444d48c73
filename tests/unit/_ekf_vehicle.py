"""The real controller (``Vehicle``) on the EKF fed the real simulator's frames in one process:
the sim link's bytes both ways, no sockets; what it says is collected from its STATUSTEXTs."""
from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

from mavreact.vehicle.build import build
from mavreact.vehicle.config import VehicleConfig
from sitl.exchange import Exchange, SitlConfig
from sitl.wire import Controls, StateReader

RATE_HZ = 250


def ekf_vehicle(ex: Exchange, fly_setpoint=None):
    """A controller on the EKF (no storage) fed ``ex``'s frames: (vehicle, run(seconds), texts)."""
    v = build(VehicleConfig(sim=("127.0.0.1", 1), estimator="ekf", fly_setpoint=fly_setpoint))
    v.sim.parser = StateReader()
    controls = []
    v.sim.send_controls = lambda t, motors, armed, aux=None: controls.append(
        Controls(t, tuple(motors) + (0.0,) * 12, 129 if armed else 0, 1))
    texts = []

    def send(msg, link=None, compid=None, to=None):
        for m in (msg if isinstance(msg, (list, tuple)) else (msg,)):
            if isinstance(m, mavlink.MAVLink_statustext_message):
                texts.append(m.text)
    v.send = send

    def run(seconds: float) -> None:
        for _ in range(int(seconds * RATE_HZ)):
            v._on_sim_readable(ex.frames)
            assert ex.answer(controls.pop())

    return v, run, texts


def flying_ekf_vehicle():
    """A vehicle on the EKF holding 5 m up (the set-point taken once the EKF is ready)."""
    ex = Exchange(SitlConfig(sensors="realistic", seed=7, speed=None))
    v, run, texts = ekf_vehicle(ex, fly_setpoint=(0.0, 0.0, -5.0))
    run(25.0)
    assert v.autopilot.armed and -ex.x[2] > 4.0, "the vehicle did not take off on the EKF"
    return v, ex, run, texts
