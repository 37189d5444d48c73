"""The payload's logs in a flight directory: ``captures.csv`` (the pictures, with their
geotags) and ``payload_events.csv`` (servo, relay, gripper, winch, parachute, camera and ROI
events), as the controller writes them (``mavreact.vehicle.payload.log``). The report marks
both on the path figures and counts them in its summary.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from mavreact.errors import UserError

CAPTURES_NAME = "captures.csv"
EVENTS_NAME = "payload_events.csv"


class PayloadLogs(NamedTuple):
    captures_t_s: np.ndarray  # (n,) sim s
    captures_ned_m: np.ndarray  # (n, 3) where each picture was taken
    events: list  # (t_s, kind, detail, (n, e, d))


def _float(row: dict, key: str, path: Path, line: int) -> float:
    try:
        return float(row[key])
    except (KeyError, TypeError, ValueError):
        raise UserError(f"{path}:{line}: column {key!r} is not a number ({row.get(key)!r})") from None


def load_payload_logs(directory: Path) -> PayloadLogs | None:
    """Both logs of ``directory`` (None when it has neither)."""
    cap, ev = directory / CAPTURES_NAME, directory / EVENTS_NAME
    if not cap.is_file() and not ev.is_file():
        return None
    t, ned, events = [], [], []
    if cap.is_file():
        with open(cap, newline="", encoding="ascii") as f:
            for line, row in enumerate(csv.DictReader(f), start=2):
                t.append(_float(row, "t", cap, line))
                ned.append([_float(row, k, cap, line) for k in ("north", "east", "down")])
    if ev.is_file():
        with open(ev, newline="", encoding="ascii") as f:
            for line, row in enumerate(csv.DictReader(f), start=2):
                where = tuple(_float(row, k, ev, line) for k in ("north", "east", "down"))
                events.append((_float(row, "t", ev, line), row.get("kind", ""), row.get("detail", ""), where))
    return PayloadLogs(np.array(t, dtype=float), np.array(ned, dtype=float).reshape(-1, 3), events)


def summary(logs: PayloadLogs | None) -> dict:
    if logs is None:
        return {"captures": None, "payload_events": []}
    return {"captures": len(logs.captures_t_s),
            "payload_events": [{"t_s": t, "kind": k, "detail": d,
                                "ned_m": [None if not math.isfinite(x) else x for x in ned]}
                               for t, k, d, ned in logs.events]}


def draw_top(ax, logs: PayloadLogs | None) -> None:
    """Capture marks (camera triangles) and labelled event marks on a top view (east, north)."""
    if logs is None:
        return
    c = logs.captures_ned_m
    if len(c):
        ax.plot(c[:, 1], c[:, 0], "v", color="tab:purple", ms=6, mfc="none", label=f"pictures ({len(c)})")
    shown = [(t, k, d, ned) for t, k, d, ned in logs.events if math.isfinite(ned[0]) and k != "camera"]
    for t, _kind, detail, (n, e, _) in shown:
        ax.plot(e, n, "*", color="tab:red", ms=10)
        ax.annotate(f"{detail} ({t:.1f} s)", (e, n), textcoords="offset points", xytext=(6, -10), fontsize=7,
                    color="tab:red")
    if shown:
        ax.plot([], [], "*", color="tab:red", ms=10, label="payload events")
