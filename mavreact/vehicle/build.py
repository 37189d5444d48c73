"""``build(config)``: the ``Vehicle`` a ``VehicleConfig`` describes, every collaborator made up
front (sockets bound, files opened, storage restored; nothing running yet).

``build`` makes what comes from outside the vehicle, in this order, so that a refusal comes
before anything is bound or written: the storage directory, the parameters (``--params`` or the
storage's, over the airframe's defaults; ``--estimator`` and ``--controller`` set for this run),
the flight-log directory, the terrain, the estimator and its log, the law log, the payload's
logs, the flight logger, then the ground links. ``Vehicle`` makes the parts that are its own
(commander, navigator, mission, payload, services, persistence) from these. A failure closes
whatever was opened and is a ``UserError`` naming the option.
"""
from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from mavreact.errors import UserError
from mavreact.vehicle.config import VehicleConfig
from mavreact.vehicle.services.params import ParamTable

if TYPE_CHECKING:
    from mavreact.vehicle.link.transport import Link
    from mavreact.vehicle.services.dataman import VehicleStorage
    from mavreact.vehicle.vehicle import Vehicle


def build(config: VehicleConfig, *, clock: Callable[[], float] = time.monotonic,
          extra_links: tuple[Link, ...] = ()) -> Vehicle:
    """The vehicle of ``config``. ``clock``: its wall clock (a test's own); ``extra_links``:
    ground links made by the caller, after the config's: the zenoh bus link (``mavreact.bus``
    is above the vehicle and makes it), a test's in-process link. The vehicle owns them (a
    failed build closes them)."""
    from mavreact.vehicle.vehicle import Vehicle, sysid_for_instance
    sysid = sysid_for_instance(config.instance)
    with contextlib.ExitStack() as opened:
        for link in extra_links:
            opened.callback(link.close)
        storage = _storage(config)
        params = _params(config, sysid, storage)
        opened.callback(params.close)
        log_dir = _log_dir(config)
        from mavreact.mission.terrain import terrain_from_option
        terrain = terrain_from_option(list(config.terrain))  # a bad tile is an error before any link opens
        estimator = _estimator(config, params)
        estimator_log = law_log = None
        if config.estimator_csv:
            estimator_log = _open(config.estimator_csv, "--estimator-csv", opened, _estimator_log)
        if config.law_csv:
            from mavreact.vehicle.logger.law_log import LawLog
            law_log = _open(config.law_csv, "--law-csv", opened, LawLog)
        payload_logs = _payload_logs(config, opened)
        flight_logger = None
        if log_dir is not None:
            from mavreact.vehicle.logger.flight_logger import FlightLogger
            flight_logger = FlightLogger(log_dir, params, sysid)
        links = _links(config, sysid, opened) + list(extra_links)
        vehicle = Vehicle(config, links=links, params=params, estimator=estimator, storage=storage,
                          terrain=terrain, law_log=law_log, estimator_log=estimator_log,
                          flight_logger=flight_logger, payload_logs=payload_logs, clock=clock)
        opened.pop_all()  # the vehicle owns them now (``Vehicle.close``)
    for log in (law_log, estimator_log, *(payload_logs or ())):
        if log is not None:  # a full disk or an I/O error stops the log, said once; the flight goes on
            log.on_error = vehicle.log_write_failed
    if vehicle.persistence is not None and storage is not None:
        for note in vehicle.persistence.restore():
            print(f"controller instance {config.instance}: storage {storage.dir}: {note}", flush=True)
    return vehicle


def _storage(config: VehicleConfig) -> VehicleStorage | None:
    if config.storage_dir is None:
        return None
    from mavreact.vehicle.services.dataman import VehicleStorage
    return VehicleStorage(config.storage_dir)


def _params(config: VehicleConfig, sysid: int, storage: VehicleStorage | None) -> ParamTable:
    defaults = None
    if config.airframe is not None:
        from mavreact.vehicle.services.battery import airframe_defaults
        from mavreact.vehicle.services.params import SPECS_BY_NAME
        defaults = airframe_defaults(config.airframe, SPECS_BY_NAME)
    path = config.params_file or (storage.params_path if storage is not None else None)
    if path:
        params = ParamTable(path=path, sysid=sysid, defaults=defaults,
                            writer=storage.writer if storage is not None else None)
    else:
        params = ParamTable(sysid=sysid, defaults=defaults)
    if config.estimator is not None:  # for this run only: not saved to --params
        params.values["EKF2_EN"] = 1.0 if config.estimator == "ekf" else 0.0
    if config.controller is not None:
        params.set("RCT_CTRL", config.controller.code)  # as a parameter: QGC and MAVProxy see it, and can change it
    return params


def _log_dir(config: VehicleConfig) -> str | None:
    log_dir = config.flight_log_dir
    if log_dir is not None:
        try:
            os.makedirs(log_dir, exist_ok=True)
        except OSError as exc:
            raise UserError(f"--log-dir {log_dir}: cannot create it ({exc.strerror})") from None
        if not os.access(log_dir, os.W_OK):
            raise UserError(f"--log-dir {log_dir}: not a writable directory")
    return log_dir


def _estimator(config: VehicleConfig, params: ParamTable) -> Any:
    """The EKF when ``EKF2_EN`` is 1, else the truth-fed estimator (with the case 2 noise)."""
    if params["EKF2_EN"] == 1:
        from mavreact.estimation.estimator import EkfEstimator
        return EkfEstimator(config.home, params)
    from mavreact.estimation.state import Estimator, make_noise
    if config.estimator_csv:
        raise UserError("--estimator-csv: the vehicle flies on ground truth (use --estimator ekf)")
    return Estimator(config.home, make_noise(config.noise_psd, config.noise_seed, config.noise_sample_time_s))


def _estimator_log(path: str) -> Any:
    from mavreact.estimation.log import EstimatorLog
    return EstimatorLog(path)


def _open(path: str, option: str, opened: contextlib.ExitStack, make: Callable[[str], Any]) -> Any:
    """``make(path)``, closed again if the build fails later."""
    try:
        log = make(path)
    except OSError as exc:
        raise UserError(f"{option} {path}: cannot write {path}.part ({exc.strerror})") from None
    opened.callback(log.close)
    return log


def _payload_logs(config: VehicleConfig, opened: contextlib.ExitStack) -> tuple[Any, Any]:
    if not (config.captures_csv or config.events_csv):
        return None, None
    from mavreact.vehicle.payload.service import open_logs
    try:
        logs = open_logs(config.captures_csv, config.events_csv)
    except OSError as exc:
        raise UserError(f"--captures-csv/--events-csv: cannot write {exc.filename} ({exc.strerror})") from None
    for log in logs:
        if log is not None:
            opened.callback(log.close)
    return logs


def _links(config: VehicleConfig, sysid: int, opened: contextlib.ExitStack) -> list[Link]:
    """The UDP ground links."""
    from mavreact.vehicle.link.transport import UdpLink
    links: list[Link] = []
    try:
        for spec in config.links:
            link = UdpLink(spec.name, sysid, spec.bind, spec.peer)
            opened.callback(link.close)
            links.append(link)
    except OSError as exc:
        raise UserError(str(exc.strerror or exc)) from None
    return links
