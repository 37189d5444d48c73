"""``fly`` with a ``.plan``: its geofence and rally points go up with the mission (all three
types, as ``mavreact mission upload`` sends them), are downloaded back and checked, and are
written to the flight directory as ``fence_rally.plan`` for the report."""
from __future__ import annotations

from pathlib import Path


def mission_file_of(mission_path: Path, index: int) -> Path | None:
    """The mission file vehicle ``index`` flies: the MISSION itself, or with
    ``--mission-per-vehicle DIR`` the ``index``-th .waypoints/.plan file of DIR (name order)."""
    path = Path(mission_path)
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.suffix in (".waypoints", ".plan") and p.is_file())
        return files[index] if index < len(files) else None
    return path if path.is_file() else None


def upload_areas(conn, mission_path: Path | None, out_path: Path) -> str:
    """Upload the plan's fence and rally items, check them by download, write ``out_path``;
    a sentence saying what went up ("" for a WPL file). Raises RuntimeError."""
    from mavreact.ground import mission_client
    from mavreact.mission.files import (
        atomic_write_text,
        format_mission,
        read_plan_areas_of,
        same_items,
    )
    from mavreact.mission.files.plan_areas import with_areas

    areas = None if mission_path is None else read_plan_areas_of(mission_path)
    if areas is None:
        return ""
    fence, rally = areas
    back = {}
    for kind, items, name in ((1, fence, "geofence"), (2, rally, "rally points")):
        up = mission_client.upload(conn, items, mission_type=kind)
        if not up.ok:
            raise RuntimeError(f"upload of the {name} rejected: {up.message()}")
        down = mission_client.download(conn, mission_type=kind)
        if not down.ok or not same_items(items, down.items):
            raise RuntimeError(f"the {name} downloaded back differs from the one uploaded")
        back[kind] = down.items
    atomic_write_text(out_path, with_areas(format_mission([], "plan", None), back[1], back[2]))
    return f"{len(fence)} geofence items and {len(rally)} rally points"
