"""What ``mavreact fly`` says at the end: a result value and its few lines of text (pure)."""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from pathlib import Path


class Outcome(enum.Enum):
    """How the command ended, with its exit status."""

    COMPLETE = 0
    FAILED = 1
    CRASHED = 3  # a vehicle hit the ground (the simulator's crash, sitl.motor_faults)
    INTERRUPTED = 130

    @property
    def exit_code(self) -> int:
        return self.value


@dataclass(frozen=True)
class VehicleResult:
    """One vehicle's part: items reached of ``total``, sim seconds flown since the start of
    the mission, and its report summary (``mavreact report``'s dict) if one was written."""

    sysid: int
    items_reached: int
    total: int
    flown_sim_s: float | None
    directory: Path
    report: dict | None = None


@dataclass(frozen=True)
class FlightResult:
    """The whole command: outcome, what failed (one or two lines), times in wall seconds
    (``flight_wall_s``: from the mission start to its end; ``total_wall_s``: the command)."""

    outcome: Outcome
    message: str
    out_dir: Path
    vehicles: tuple[VehicleResult, ...] = ()
    flight_wall_s: float | None = None
    total_wall_s: float = 0.0
    files: tuple[str, ...] = ()  # names of the files written into out_dir
    notes: tuple[str, ...] = field(default_factory=tuple)
    signal_number: int | None = None  # the signal that interrupted the flight

    @property
    def exit_code(self) -> int:
        """0 complete, 1 failed, 3 crashed, 128 + the signal when interrupted (130 Ctrl-C, 143 SIGTERM)."""
        if self.outcome is Outcome.INTERRUPTED and self.signal_number:
            return 128 + self.signal_number
        return self.outcome.exit_code


def _num(value, fmt: str) -> str:
    return "?" if value is None or (isinstance(value, float) and not math.isfinite(value)) else format(value, fmt)


def vehicle_lines(v: VehicleResult, flight_wall_s: float | None) -> list[str]:
    """Two short lines (they fit 80 columns): items and times; the tracking error."""
    first = f"vehicle {v.sysid}: {v.items_reached}/{v.total} items reached"
    if v.flown_sim_s is not None:
        first += f", {v.flown_sim_s:.1f} s sim"
        if flight_wall_s and flight_wall_s > 0:
            first += f" in {flight_wall_s:.1f} s wall ({v.flown_sim_s / flight_wall_s:.1f}x real time)"
    lines = [first]
    r = v.report
    if r is not None and r.get("rms_error_m") is not None:
        who = f" ({r['controller']})" if r.get("controller") else ""
        lines.append(f"  tracking error{who} RMS {_num(r.get('rms_error_m'), '.3f')} m, "
                     f"max {_num(r.get('max_error_m'), '.3f')} m in flight")
    land = r.get("landing") if r is not None else None
    if land:
        lines.append(f"  landing: touchdown at {_num(land.get('touchdown_speed_m_s'), '.2f')} m/s, "
                     f"{_num(land.get('distance_from_target_m'), '.2f')} m from the target")
    return lines


def summary_lines(result: FlightResult) -> list[str]:
    """The lines printed at the end: what happened, each vehicle, where the log is."""
    head = {Outcome.COMPLETE: "mission complete", Outcome.FAILED: "flight failed",
            Outcome.CRASHED: "crashed", Outcome.INTERRUPTED: "flight interrupted"}[result.outcome]
    lines = [f"{head}: {result.message}" if result.message else head]
    for v in result.vehicles:
        lines += vehicle_lines(v, result.flight_wall_s)
    lines.append(f"the whole command took {result.total_wall_s:.1f} s wall; log in {result.out_dir}/")
    data = [f for f in sorted(result.files) if not f.endswith(".png")]
    figures = sum(1 for f in result.files if f.endswith(".png"))
    listed = " ".join(data + ([f"+ {figures} figures"] if figures else []))
    if listed:
        lines.append(f"  {listed}")
    lines += list(result.notes)
    return lines
