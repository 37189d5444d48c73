"""What ``mavreact compare`` flies: the paper's cases, a steady circle, or a mission file.

- ``case1``, ``case2``: the paper's cases exactly as ``mavreact reproduce`` flies them (rest
  start at the origin; case 2 with its noise unless ``--noise`` says otherwise). Case 2 is a
  circle: its errors are taken after the first 20 s, as the circles' are.
- ``circle:R,V``: a circle of radius R m at V m/s in the paper's case 2 form (10 m up, no yaw
  control), started *on* the circle at its velocity, level, for 60 s; the errors are taken
  after the first 20 s, when the start has died out (the steady state).
- a mission file: flown in-process by the mission executor from rest on the ground at home,
  the law at 250 Hz; the errors are taken in flight (the landing's descent, whose reference
  goes below the ground, is left out).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

from mavreact.errors import UserError

CIRCLE_DURATION_S = 60.0
CIRCLE_STEADY_AFTER_S = 20.0


@dataclass(frozen=True)
class Scenario:
    """One reference to fly: ``kind`` is case, circle or mission; ``case`` the reproduce Case
    (case and circle), ``mission_path`` the file (mission); ``error_after_s`` where the error
    statistics start; ``noise_psd`` the noise on the law's inputs."""

    spec: str
    kind: str
    noise_psd: float
    error_after_s: float = 0.0
    case: object = None
    mission_path: Path | None = None
    radius_m: float | None = None
    speed_m_s: float | None = None

    def describe(self) -> dict:
        out = {"spec": self.spec, "kind": self.kind, "noise_psd": self.noise_psd,
               "errors": f"after the first {self.error_after_s:g} s" if self.error_after_s else "whole run"}
        if self.kind == "circle":
            out.update(radius_m=self.radius_m, speed_m_s=self.speed_m_s, start="on the circle, level")
        elif self.kind == "mission":
            out.update(mission=str(self.mission_path), errors="in flight (landing descent left out)")
        else:
            out.update(start="rest at the origin, level")
            if self.error_after_s:
                out["errors"] = f"after the first {self.error_after_s:g} s"
        return out


def parse_circle(text: str) -> tuple[float, float]:
    body = text[len("circle:"):]
    parts = body.split(",")
    try:
        r, v = (float(p) for p in parts) if len(parts) == 2 else (None, None)
    except ValueError:
        r = v = None
    if r is None or not (math.isfinite(r) and math.isfinite(v) and r > 0 and v > 0):
        raise UserError(f"reference {text!r}: expected circle:R,V with radius R > 0 m and speed V > 0 m/s, "
                        "e.g. circle:10,5")
    return r, v


def scenario(spec: str, noise_psd: float | None = None, duration_s: float | None = None) -> Scenario:
    """The Scenario ``spec`` names (case1, case2, circle:R,V or a mission file); UserError otherwise."""
    from mavreact.reproduce.cases import circle_case, get_case
    if duration_s is not None and not (math.isfinite(duration_s) and duration_s > 0):
        raise UserError(f"--duration must be a finite number of seconds > 0, got {duration_s:g}")
    if noise_psd is not None and not (math.isfinite(noise_psd) and noise_psd >= 0):
        raise UserError(f"--noise must be a finite PSD >= 0, got {noise_psd:g}")
    if spec in ("case1", "case2"):
        case = get_case(spec)
        if duration_s is not None:
            case = dataclasses.replace(case, duration_s=duration_s)
        after = CIRCLE_STEADY_AFTER_S if spec == "case2" and case.duration_s > CIRCLE_STEADY_AFTER_S else 0.0
        return Scenario(spec, "case", case.noise_psd if noise_psd is None else noise_psd, after, case=case)
    if spec.startswith("circle:"):
        r, v = parse_circle(spec)
        case = circle_case(r, v, duration_s or CIRCLE_DURATION_S)
        p0 = case.reference(0.0)
        case = dataclasses.replace(case, initial_state=(*p0.pos_ned_m, 1.0, 0.0, 0.0, 0.0, *p0.vel_ned_m_s,
                                                        0.0, 0.0, 0.0))
        after = CIRCLE_STEADY_AFTER_S if case.duration_s > CIRCLE_STEADY_AFTER_S else 0.0
        return Scenario(spec, "circle", noise_psd or 0.0, after, case=case, radius_m=r, speed_m_s=v)
    from mavreact.fly.options import read_flyable_mission, resolve_mission
    path = resolve_mission(spec)
    if not path.exists():
        raise UserError(f"reference {spec!r}: not case1, case2, circle:R,V or a mission file")
    read_flyable_mission(path)  # every problem of the file, or no items, before anything flies
    return Scenario(spec, "mission", noise_psd or 0.0, mission_path=path)
