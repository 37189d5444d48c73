"""The campaign's table: one row per run in spec order, ``runs.csv`` always and ``runs.parquet``
when pyarrow is installed (the ``campaign`` extra brings it)."""
from __future__ import annotations

import csv
import io
from pathlib import Path

from mavreact.atomic_file import write_atomic

from .run import COLUMNS

# the columns that do not depend on the machine, the load or the order of the runs: what a
# campaign on 1 worker and one on 2 (or warm and cold) agree on exactly, every metric among them:
# fly at --speed max acts at holds of the simulator on fixed sim times (``fly.gate``) and the
# report is cut at the flight's end on sim time (``flightlog.report.flight_window``). Not in it:
# the wall time, the attempts (a killed worker's run is flown twice) and the host.
NOT_DETERMINISTIC = ("wall_s", "attempts", "host")
DETERMINISTIC = tuple(c for c in COLUMNS if c not in NOT_DETERMINISTIC)


def csv_text(rows: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(COLUMNS), extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in COLUMNS})
    return buf.getvalue()


def read_csv(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def write_tables(out: Path, rows: list[dict]) -> list[Path]:
    """``runs.csv`` and, with pyarrow, ``runs.parquet`` in ``out``; the paths written."""
    written = [out / "runs.csv"]
    write_atomic(written[0], csv_text(rows), new_mode=0o644)
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return written
    columns = {k: [row.get(k) for row in rows] for k in COLUMNS}
    table = pa.table(columns)
    buf = pa.BufferOutputStream()
    pq.write_table(table, buf)
    write_atomic(out / "runs.parquet", buf.getvalue().to_pybytes(), new_mode=0o644)
    written.append(out / "runs.parquet")
    return written
