"""Ground-truth CSV at a fixed sim-time rate (plus the row of a crash's impact), with the header of ``mavreact reproduce``.

Written to ``FILE.part`` while running and renamed to ``FILE`` on ``close()``, so a reader
never sees a half-written file under the final name. Floats are written with ``repr``
(shortest round trip): two identical runs give byte-identical files.
"""
from __future__ import annotations

from pathlib import Path

TRUTH_HEADER = ("t,px,py,pz,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz,"
                "thrust,tau_x,tau_y,tau_z,pdx,pdy,pdz,wind_n,wind_e,wind_d,crash")
STILL_AIR = (0.0, 0.0, 0.0)
TRUTH_RATE_HZ = 100.0


def part_path(path: Path) -> Path:
    return path.with_name(path.name + ".part")


class TruthLog:
    """Rows ``t, 13 rigid-body states, rotor wrench (thrust, tau_x, tau_y, tau_z), pd* empty,
    the air velocity at the vehicle (NED, m/s: steady wind, gusts and turbulence, ``sitl.air``),
    crash (0 or 1)``."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.part = part_path(self.path)
        self._file = open(self.part, "w", encoding="ascii", newline="\n")
        self._file.write(TRUTH_HEADER + "\n")
        self.rows = 0

    def write(self, t_s: float, x, wrench, wind_ned_m_s=STILL_AIR, crashed: bool = False) -> None:
        """One row: sim time (s), state ``x`` (first 13 components used), wrench (N, N m), wind,
        crash (1 from the ground impact of a crash on, ``sitl.motor_faults``)."""
        self._file.write(",".join(map(repr, (t_s, *x[:13], *wrench))) + ",,,,"
                         + ",".join(map(repr, wind_ned_m_s)) + (",1\n" if crashed else ",0\n"))
        self.rows += 1

    def close(self) -> None:
        """Flush, close and move ``FILE.part`` to ``FILE`` (idempotent)."""
        if self._file.closed:
            return
        self._file.flush()
        self._file.close()
        self.part.replace(self.path)
