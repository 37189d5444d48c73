"""The vehicle's on-board services (``services(vehicle, log_dir)``, made by ``Vehicle``): the flight
log (when there is a log directory), the log download protocol and MAVLink FTP (always: with no
log directory they answer "no logs" / "file not found" at once, as a vehicle without an SD card
does), sensor calibration and the simulated battery."""
from __future__ import annotations

from pathlib import Path
from typing import Any


def services(vehicle: Any, log_dir: str | Path | None = None) -> list:
    """The services of ``vehicle`` (its ``flight_logger``, ``battery`` and ``ctx`` made), in the
    order ``Services`` runs them."""
    from mavreact.vehicle.services.calibration import CalibrationService
    from mavreact.vehicle.services.ftp import FtpService
    from mavreact.vehicle.services.log_download import LogService
    logger = vehicle.flight_logger
    return [s for s in (logger, CalibrationService(vehicle.ctx), vehicle.battery,
                        LogService(vehicle.ctx, Path(log_dir) if log_dir is not None else None, logger),
                        FtpService(vehicle.ctx, log_dir, logger)) if s is not None]
