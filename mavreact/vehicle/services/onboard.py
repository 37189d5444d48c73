"""The vehicle's on-board services, installed on a built ``Vehicle`` (``install``): the flight
log (when there is a log directory), the log download protocol and MAVLink FTP (always: with no
log directory they answer "no logs" / "file not found" at once, as a vehicle without an SD card
does), sensor calibration and the simulated battery."""
from __future__ import annotations

from pathlib import Path


def install(vehicle, log_dir: str | Path | None = None) -> None:
    from mavreact.vehicle.services.ftp import FtpService
    from mavreact.vehicle.services.log_download import LogService
    logger = None
    if log_dir is not None:
        from mavreact.vehicle.logger.flight_logger import FlightLogger
        logger = FlightLogger(log_dir, vehicle.params, vehicle.sysid)
        vehicle.flight_logger = logger
        vehicle.services.add(logger)
    from mavreact.vehicle.services.calibration import CalibrationService
    vehicle.services.add(CalibrationService(vehicle.ctx))
    from mavreact.vehicle.services.battery import Battery
    vehicle.battery = Battery(vehicle.params, vehicle.statustext, vehicle.autopilot)
    vehicle.services.add(vehicle.battery)
    vehicle.services.add(LogService(vehicle.ctx, Path(log_dir) if log_dir is not None else None, logger))
    vehicle.services.add(FtpService(vehicle.ctx, log_dir, logger))
