"""Where each vehicle of a ``fly`` starts and what it flies: pure functions, no IO.

Vehicle ``k`` (instance ``first + k``) spawns ``k * spacing_m`` east of the mission's home,
and that spawn point is its home and its local NED origin (``--home`` of both its simulator
and its controller), so a ``MAV_FRAME_LOCAL_NED`` mission is flown relative to each vehicle's
own spawn point as it stands. Global items name absolute latitudes and longitudes: they are
moved by the same spawn offset (through the tangent plane at the mission's home); their
altitudes are left as they are (relative ones start at each vehicle's home, which is at the
same altitude). Items without a horizontal position (take off / land "here") stay as they are.
"""
from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from mavreact.contract import gcs_url, vehicle_sysid
from mavreact.mission.geo import has_horizontal
from mavreact.mission.items import GLOBAL_FRAMES, MissionItem
from sitl.geodesy import Home, geodetic_to_ned, ned_to_geodetic
from sitl.units import deg_to_e7, e7_to_deg

DEFAULT_SPACING_M = 3.0


@dataclass(frozen=True)
class VehicleSpec:
    """One vehicle of the flight: instance, sysid, spawn offset (NED m from the mission's
    home), its own home, its files, the mission it flies."""

    index: int
    instance: int
    sysid: int
    offset_ned_m: tuple[float, float, float]
    home: Home
    directory: Path
    items: tuple[MissionItem, ...]

    @property
    def truth_csv(self) -> Path:
        return self.directory / "truth.csv"

    @property
    def law_csv(self) -> Path:
        return self.directory / "law.csv"

    @property
    def estimator_csv(self) -> Path:
        return self.directory / "estimator.csv"

    @property
    def log_dir(self) -> Path:
        """The vehicle's on-board log directory (the ULog flight logs, PX4's /fs/microsd/log)."""
        return self.directory / "log"

    @property
    def captures_csv(self) -> Path:
        return self.directory / "captures.csv"

    @property
    def events_csv(self) -> Path:
        return self.directory / "payload_events.csv"

    @property
    def mission_file(self) -> Path:
        return self.directory / "mission.waypoints"

    @property
    def gcs_url(self) -> str:
        """Where the project's ground tools talk to this vehicle (its GCS port)."""
        return gcs_url(self.instance)


def spawn_home(base: Home, offset_ned_m: tuple[float, float, float]) -> Home:
    """The geodetic point ``offset_ned_m`` from ``base``, at ``base``'s altitude."""
    lat, lon, _ = ned_to_geodetic(offset_ned_m[0], offset_ned_m[1], 0.0, base)
    return Home(lat, lon, base.alt_m)


def offset_item(item: MissionItem, base: Home, offset_ned_m: tuple[float, float, float]) -> MissionItem:
    """``item`` moved horizontally by ``offset_ned_m`` if it is a global item with a position."""
    if item.frame not in GLOBAL_FRAMES or not has_horizontal(item) or offset_ned_m[:2] == (0.0, 0.0):
        return item
    n, e, _ = geodetic_to_ned(e7_to_deg(item.x), e7_to_deg(item.y), base.alt_m, base)
    lat, lon, _ = ned_to_geodetic(n + offset_ned_m[0], e + offset_ned_m[1], 0.0, base)
    return item.replace(x=deg_to_e7(lat), y=deg_to_e7(lon))


def plan_vehicles(items: list[MissionItem], base: Home, count: int, first_instance: int, out_dir: Path,
                  spacing_m: float = DEFAULT_SPACING_M, own_items: Sequence[list] | None = None) -> list[VehicleSpec]:
    """Every vehicle of the flight. One vehicle writes into ``out_dir``; several each into
    ``out_dir/vehicle-<sysid>``. Each flies ``items`` shifted to its spawn point, or with
    ``own_items`` its own mission as written (``--mission-per-vehicle``)."""

    specs = []
    for k in range(count):
        instance = first_instance + k
        sysid = vehicle_sysid(instance)
        offset = (0.0, k * spacing_m, 0.0)
        directory = out_dir if count == 1 else out_dir / f"vehicle-{sysid}"
        mine = tuple(own_items[k]) if own_items is not None else tuple(offset_item(it, base, offset) for it in items)
        specs.append(VehicleSpec(k, instance, sysid, offset, spawn_home(base, offset), directory, mine))
    return specs


def _home_arg(home: Home) -> str:
    return f"{home.lat_deg:.9f},{home.lon_deg:.9f},{home.alt_m:.3f}"


def _home_option(home: Home) -> str:
    """``--home=LAT,LON,ALT`` in one word: a southern latitude ("-35.36,...") given as its own
    word would be read by argparse as an option, not as the value."""
    return f"--home={_home_arg(home)}"


def sitl_argv(spec: VehicleSpec, speed: str, python: str = sys.executable, sensors: str = "ideal",
              weather: Sequence[str] = (), seed: int = 0) -> list[str]:
    """The simulator of ``spec``; its sensor noise is seeded by ``seed + spec.index``, its GPS
    offset follows its index (``launcher.gps_offset_argv``)."""
    from mavreact.launcher import gps_offset_argv
    return [python, "-m", "mavreact", "sitl", "--instance", str(spec.instance), "--speed", speed,
            _home_option(spec.home), "--truth-csv", str(spec.truth_csv), "--sensors", sensors,
            "--seed", str(seed + spec.index), *gps_offset_argv(spec.index), *weather]


def controller_argv(spec: VehicleSpec, python: str = sys.executable, extra: Sequence[str] = (),
                    estimator: str = "truth", gcs_peer_port: int | None = None) -> list[str]:
    """The controller of ``spec``; ``extra``: the bus and signing options every controller gets;
    ``gcs_peer_port``: where it sends GCS telemetry (None: the controller's default, QGC's 14550)."""
    own = ["--estimator", estimator] + (["--estimator-csv", str(spec.estimator_csv)] if estimator == "ekf" else [])
    if gcs_peer_port is not None:
        from mavreact.contract import gcs_port
        own += ["--gcs", f"0.0.0.0:{gcs_port(spec.instance)},127.0.0.1:{gcs_peer_port}"]
    return [python, "-m", "mavreact", "controller", "--instance", str(spec.instance), _home_option(spec.home),
            "--law-csv", str(spec.law_csv), "--captures-csv", str(spec.captures_csv),
            "--events-csv", str(spec.events_csv), "--log-dir", str(spec.log_dir),
            "--storage", str(spec.directory / "storage"), *own, *extra]
