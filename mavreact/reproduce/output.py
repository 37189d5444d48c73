"""Writing a reproduction: ``<case>.csv``, ``<case>.json`` and the figures, all or nothing.

Every file is first written into a private temporary directory inside the output directory
and only moved into place (``os.replace``, atomic on one file system) once all of them exist,
so a run that fails leaves the output directory as it was.
"""
from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from .run import RunResult

CSV_HEADER = "t,px,py,pz,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz,thrust,tau_x,tau_y,tau_z,pdx,pdy,pdz"


class OutputError(OSError):
    """The output directory cannot be created or written; the message names it."""


def csv_text(result: RunResult) -> str:
    """The 100 Hz log as CSV text with :data:`CSV_HEADER` (SI, NED/FRD)."""
    table = np.column_stack([result.t_s, result.state, result.command, result.pos_des_ned_m]) + 0.0  # no "-0"
    lines = [CSV_HEADER]
    lines.extend(",".join(f"{v:.10g}" for v in row) for row in table.tolist())
    return "\n".join(lines) + "\n"


def json_text(result: RunResult) -> str:
    """The run's figures (``RunResult.summary``) as indented JSON text."""
    return json.dumps(result.summary(), indent=2) + "\n"


def prepare_out_dir(out_dir: str | Path) -> Path:
    """Create ``out_dir`` if needed and check it takes a new file (``mavreact.out_dir``)."""
    from mavreact.errors import UserError
    from mavreact.out_dir import writable_dir
    try:
        return writable_dir(out_dir, "output directory")
    except UserError as exc:
        raise OutputError(str(exc)) from None


def write_outputs(result: RunResult, out_dir: str | Path, figures: bool = True) -> list[Path]:
    """Write ``<case>.csv``, ``<case>.json`` and (``figures``) the PNGs; return their paths."""
    out = prepare_out_dir(out_dir)
    name = result.case.name.value
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{name}-", dir=out))
    except OSError as exc:
        raise OutputError(f"cannot write in output directory {out}: {exc.strerror or exc}") from None
    try:
        (tmp / f"{name}.csv").write_text(csv_text(result), encoding="utf-8")
        (tmp / f"{name}.json").write_text(json_text(result), encoding="utf-8")
        if figures:
            from .figures import write_figures
            write_figures(result, tmp)
        staged = sorted(tmp.iterdir())
        final = []
        for path in staged:
            target = out / path.name
            os.replace(path, target)
            final.append(target)
        return final
    except OSError as exc:
        raise OutputError(f"cannot write in output directory {out}: {exc.strerror or exc}") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
