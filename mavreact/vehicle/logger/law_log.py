"""The law's own log: what the reactive law was asked and what it commanded, on sim time.

The ground sees the law through telemetry on the wall clock (``NAMED_VALUE_FLOAT`` ``RCT_*``
at 10 Hz of wall time). At ``--speed max`` that is one sample every few seconds of flight:
too few for an RMS tracking error, and a different few in every run. So the controller can
keep its own record on the vehicle, as PX4 keeps its ulog: ``--law-csv FILE``, one row per
control step that reaches the next ``1 / rate_hz`` of sim time (50 Hz by default, every
fifth step at 250 Hz), while the law runs (armed, motors driven).

Columns: ``t`` (sim s), the reference position ``pdx, pdy, pdz`` and the position the law
saw ``px, py, pz`` (NED m), the commanded ``thrust`` (N) and ``tau_x, tau_y, tau_z`` (N m),
``mission_seq``: the mission item being flown, or -1 outside a mission in progress (before
it starts, in another mode, after its end), ``landing``: 1 while the vehicle descends to
touchdown or rests on the ground (the reference then goes below the ground, out of reach),
and ``ctrl``: the controller that flew the step (``RCT_CTRL``: 0 reactive, 1 reactive-ff,
2 se3). The report's tracking statistics take the mission rows not landing, so how long a
vehicle waited or hovered around its mission, and a reference sinking below the ground, do
not change them; the landing is reported on its own.
Written as a ``SampledCsv`` (``FILE.part``, renamed to ``FILE`` on ``close()``, as the
simulator's truth CSV); floats with ``repr``, so two identical flights give byte-identical logs.
"""
from __future__ import annotations

from pathlib import Path

from mavreact.sampled_csv import SampledCsv

LAW_HEADER = "t,pdx,pdy,pdz,px,py,pz,thrust,tau_x,tau_y,tau_z,mission_seq,landing,ctrl"
LAW_RATE_HZ = 50.0


class LawLog(SampledCsv):
    def __init__(self, path: str | Path, rate_hz: float = LAW_RATE_HZ, on_error=None) -> None:
        super().__init__(path, LAW_HEADER, rate_hz, on_error)

    def record(self, time_usec: int, pd_ned_m, p_ned_m, thrust_n: float, tau_nm, mission_seq: int = -1,
               landing: int = 0, ctrl: int = 0) -> None:
        """One row if ``time_usec`` reached the next sample time (else nothing)."""
        if not self.due(time_usec):
            return
        self.write_row(time_usec, ",".join(map(repr, (time_usec * 1e-6, *map(float, pd_ned_m), *map(float, p_ned_m),
                                                      float(thrust_n), *map(float, tau_nm), int(mission_seq),
                                                      int(landing), int(ctrl)))))
