"""The simulator's weather as vehicle parameters, ArduPilot's names (its SITL's ``SIM_WIND_*``):
a ground station changes the wind in flight by setting them, and the controller forwards each
change to the simulator over the sim link (``PARAM_SET``), which owns the air (``sitl.air``).

- ``SIM_WIND_SPD`` (m/s): the horizontal wind speed;
- ``SIM_WIND_DIR`` (deg): where the wind comes from, clockwise from north (ArduPilot's sense:
  270 blows from the west toward the east);
- ``SIM_WIND_TURB``: this project's Dryden level, 0 none, 1 light, 2 moderate, 3 severe
  (ArduPilot's SIM_WIND_TURB is an amplitude in m/s; the Dryden model here has levels).

Only a change is forwarded: the simulator starts with the weather of its own options
(``sitl --wind/--turbulence``), which these defaults do not describe. The simulator answers
with a STATUSTEXT naming the weather now, which the controller passes on.
"""
from __future__ import annotations

PARAMS = ("SIM_WIND_SPD", "SIM_WIND_DIR", "SIM_WIND_TURB")


def param_rows():
    """(name, default, min, max, unit, description, integer) of the weather parameters."""
    return [("SIM_WIND_SPD", 0.0, 0.0, 50.0, "m/s", "simulated wind speed (forwarded to the simulator)", False),
            ("SIM_WIND_DIR", 0.0, 0.0, 360.0, "deg", "simulated wind: where it comes from, clockwise from north",
             False),
            ("SIM_WIND_TURB", 0, 0, 3, "", "simulated Dryden turbulence: 0 none, 1 light, 2 moderate, 3 severe",
             True)]


def forward(ctx, name: str) -> None:
    """A weather parameter was set: hand it to the simulator (said when the sim link is down)."""
    if name in PARAMS and not ctx.set_simulator_param(name, float(ctx.params[name])):
        ctx.statustext(f"{name}: no sim link, the weather is unchanged", 4)
