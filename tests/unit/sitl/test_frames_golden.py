"""Golden bytes: a fleet's frames and states for fixed seeds and fixed controls equal what the
simulator sent before its frame building was made faster (main at bce069d, the tree these
digests were taken from: ``flight_digest`` below, run with that tree's ``sitl`` on the path).

Every byte a vehicle's simulator sends is part of the contract with the controller and of the
flights' reproducibility (same seed, same flight): a change of any byte, any draw of a random
stream or any bit of a state changes a digest.
"""
from __future__ import annotations

import hashlib
import random
import struct

from sitl.air import Weather
from sitl.block import BlockStepper
from sitl.exchange import Exchange, SitlConfig
from sitl.geodesy import Home
from sitl.motor_faults import MAV_CMD_INJECT_FAILURE
from sitl.wire import CommandLong, Controls, ParamSet

NAN = float("nan")

# The vehicles of the fleet: each a SitlConfig's keywords (instance, seed and position added).
KINDS = (
    {"sensors": "realistic"},
    {"sensors": "realistic"},
    {"sensors": "ideal"},
    {"sensors": "ideal", "odometry": True},
    {"sensors": "realistic", "payload_kg": 0.4},
    {"sensors": "realistic", "weather": Weather(wind_ned_m_s=(2.0, -3.0, 0.0), turbulence="moderate")},
    {"sensors": "realistic", "weather": Weather(drag=True)},
    {"sensors": "realistic", "home": Home(-33.9, 179.9999, 20.0)},
    {"sensors": "realistic", "sensor_noise": True},
    {"sensors": "ideal", "sensor_noise": True, "odometry": True},
    {"sensors": "realistic", "home": Home(89.9, 10.0, 3000.0)},  # near the pole: the exact geodetic
    {"sensors": "realistic", "initial_pos_ned_m": (4999.99, 0.0, -2.0)},  # leaves the fit's radius
    {"sensors": "realistic", "odometry": True},
    {"sensors": "realistic"},
)


def _controls(rng: random.Random, i: int, step: int) -> tuple:
    if i == 1:  # up at full climb for 1.2 s, then motors nearly off: a fall and an impact
        u = [0.85 + 0.01 * rng.random() if step < 300 else 0.05 * rng.random() for _ in range(4)]
    elif i == 13 and step % 97 == 5:
        u = [NAN, 1.5, -0.5, rng.random()]  # NaN and out-of-range controls, sanitised
    else:
        u = [0.66 + 0.14 * rng.random() for _ in range(4)]
    u += [0.0] * 12
    if i == 4 and step == 300:
        u[8] = 1.0  # the gripper opens
    if i == 12 and step >= 700:
        u[10] = 1.0  # the canopy opens: this vehicle leaves the block
    return tuple(u)


def flight_digest(steps: int = 900, block_min: int = 2) -> list:
    """The sha256 per vehicle of every frame it sent and every state's bits, over ``steps``
    exchanges flown by one ``BlockStepper`` (so the block physics and the vehicle-alone
    physics both take part), with commands and parameter sets in flight."""
    rng = random.Random(2026)
    fleet = []
    for i, kw in enumerate(KINDS):
        kw = dict(kw)
        kw.setdefault("initial_pos_ned_m", (0.0, 3.0 * i, -0.0 if i % 2 else 0.0))
        fleet.append(Exchange(SitlConfig(instance=i + 1, seed=100 + i, **kw)))
    hashes = [hashlib.sha256() for _ in fleet]
    for h, ex in zip(hashes, fleet):
        h.update(ex.frames)
    stepper = BlockStepper(block_min)
    for step in range(steps):
        if step == 200:
            fleet[0].command(CommandLong((101.0, 1.0, 3.0, 0.0, 0.0, 0.0, 0.0), MAV_CMD_INJECT_FAILURE, 1, 1, 0))
            fleet[3].command(CommandLong((101.0, 4.0, 0.0, 60.0, 0.0, 0.0, 0.0), MAV_CMD_INJECT_FAILURE, 1, 1, 0))
            fleet[2].command(CommandLong((0.0,) * 7, 400, 1, 1, 0))  # not ours: unsupported
        if step == 250:
            fleet[6].command(ParamSet("SIM_WIND_SPD", 4.0))
            fleet[6].command(ParamSet("SIM_WIND_DIR", 400.0))
            fleet[5].command(ParamSet("SIM_WIND_TURB", 9.0))  # refused: a STATUSTEXT
        stepper.answer(fleet, [Controls(ex.time_usec, _controls(rng, i, step), 128, 1) for i, ex in enumerate(fleet)])
        for i, (h, ex) in enumerate(zip(hashes, fleet)):
            h.update(ex.frames)
            h.update(struct.pack("<17d", *ex.x))
            if (step + i) % 3:
                ex.prepare()
    assert stepper.block_steps > 0 and fleet[1].crash is not None
    return [h.hexdigest()[:32] for h in hashes]


GOLDEN = [
    '62d150b6fa7f8c3f0a1efd46b68270bc',
    '37c23ab45b3c1c912d43688e1ce302d2',
    '7fb6200e60a19fdb3ad00baabe39287f',
    '95be4a44aba1b7830a5ed6ba9980ca7a',
    '25cc93930fe9fc1d830b6a2d53bf650c',
    'c5f5045a5dd3acb17655ad19e99e0cb5',
    '79d5fce15c1d7bbf41e553e0df5e5c8d',
    'ac9f5c0a58f96a1013a7ff124b1087bb',
    '49a2bb897f05dc19c942cd6b114ea341',
    'b38b56d6a707a5c65f0b5f714d4fabf2',
    'adc08e251aee79550417b82e1ac69682',
    '0c15d36edee45100b0b3c85492d20029',
    '098c89490df1d893bcf4f7eb424c6b61',
    '01f88c0edd3ce66953cf1fc1a924f990',
]


def test_that_a_fleets_frames_and_states_are_the_old_simulators_bytes():
    assert flight_digest() == GOLDEN
