"""What one vehicle's autopilot is made of: every choice the ``controller`` command line makes,
in one frozen, validated ``VehicleConfig`` (``mavreact.vehicle.build.build`` turns it into a
``Vehicle``).

A config that cannot be flown is refused when it is made: ``ConfigError`` (a ``UserError``)
with one line per problem, each naming the command-line option it comes from. Checks that look
at the disk (a log file's directory writable) are made here too; what needs the disk to change
(a storage or log directory created, a file opened) is ``build``'s.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from mavreact.contract import (
    GCS_PEER_PORT,
    LOCALHOST,
    SIM_HOST,
    api_peer_port,
    api_port,
    gcs_port,
    sim_port,
)
from mavreact.errors import UserError
from sitl.geodesy import DEFAULT_HOME, Home

if TYPE_CHECKING:
    from mavreact.control.controllers import ControllerName

Endpoint = tuple[str, int]
ESTIMATORS = ("truth", "ekf")
MAX_INSTANCE = 10000


class ConfigError(UserError):
    """A ``VehicleConfig`` that cannot be flown: one line per problem."""


@dataclass(frozen=True)
class LinkConfig:
    """A UDP ground link: listen on ``bind``, send to ``peer`` (None: to whoever is admitted)."""

    name: str
    bind: Endpoint
    peer: Endpoint | None = None


def default_links(instance: int) -> tuple[LinkConfig, ...]:
    """The contract's ground links of ``instance``: the GCS link and the offboard API link."""
    return (LinkConfig("gcs", ("0.0.0.0", gcs_port(instance)), (LOCALHOST, GCS_PEER_PORT)),
            LinkConfig("api", ("0.0.0.0", api_port(instance)), (LOCALHOST, api_peer_port(instance))))


@dataclass(frozen=True)
class VehicleConfig:
    """One vehicle's autopilot (the options of ``mavreact controller``; ``None``: not asked for).

    ``links`` are the UDP ground links as given (``default_links(instance)`` is what the
    command line uses when none is); a config for a test may have none."""

    instance: int = 0  # --instance: sysid 1 + instance, the contract's ports
    sim: Endpoint | None = None  # --sim (None: the contract's simulator address of the instance)
    links: tuple[LinkConfig, ...] = ()  # --gcs, --api (the bus link of --zenoh is the caller's: ``build``)
    params_file: str | None = None  # --params
    storage_dir: str | None = None  # --storage
    airframe: str | None = None  # --airframe: its [battery] table's parameter defaults
    controller: ControllerName | None = None  # --controller (None: the parameter RCT_CTRL)
    estimator: str | None = None  # --estimator: "truth" or "ekf" (None: EKF2_EN)
    home: Home = Home(*DEFAULT_HOME)  # --home: the local NED origin
    terrain: tuple[str, ...] = ()  # --terrain: SRTM tiles (none: flat at home's altitude)
    noise_psd: float = 0.0  # --noise-psd
    noise_seed: int = 0  # --noise-seed
    noise_sample_time_s: float = 0.004  # --noise-sample-time
    fly_setpoint: tuple[float, float, float] | None = None  # --fly-setpoint (NED m)
    exit_after_s: float | None = None  # --exit-after (sim s)
    timing_file: str | None = None  # --timing
    law_csv: str | None = None  # --law-csv
    estimator_csv: str | None = None  # --estimator-csv
    captures_csv: str | None = None  # --captures-csv
    events_csv: str | None = None  # --events-csv
    log_dir: str | None = None  # --log-dir (None with --storage: its log/ directory)
    signing_key: bytes | None = field(default=None, repr=False)  # --signing-key, the 32-byte secret

    def __post_init__(self) -> None:
        problems = self.problems()
        if problems:
            raise ConfigError("\n".join(problems))

    # ------------------------------------------------------------------ derived
    @property
    def sim_address(self) -> Endpoint:
        return self.sim if self.sim is not None else (SIM_HOST, sim_port(self.instance))

    @property
    def flight_log_dir(self) -> str | None:
        """Where the ULog flight logs go: ``--log-dir``, else beside the storage, else nowhere."""
        if self.log_dir is not None:
            return self.log_dir
        return os.path.join(self.storage_dir, "log") if self.storage_dir is not None else None

    # ------------------------------------------------------------------ validation
    def problems(self) -> list[str]:
        """What is wrong with this config: one line each, naming the option."""
        out = []
        if not 0 <= self.instance <= MAX_INSTANCE:
            out.append(f"--instance must be in [0, {MAX_INSTANCE}], got {self.instance}")
        h = self.home
        if not (len(h) == 3 and all(math.isfinite(v) for v in h) and -90 <= h[0] <= 90 and -180 <= h[1] <= 180):
            out.append(f"--home {','.join(f'{v:g}' for v in h)!r} is not a valid latitude, longitude, altitude")
        if self.fly_setpoint is not None and not (len(self.fly_setpoint) == 3
                                                  and all(math.isfinite(v) for v in self.fly_setpoint)):
            out.append(f"--fly-setpoint: expected 3 comma-separated finite numbers, got {self.fly_setpoint!r}")
        if self.noise_psd < 0 or not math.isfinite(self.noise_psd):
            out.append(f"--noise-psd must be >= 0, got {self.noise_psd}")
        if self.noise_seed < 0:
            out.append(f"--noise-seed must be >= 0, got {self.noise_seed}")
        if not (math.isfinite(self.noise_sample_time_s) and self.noise_sample_time_s > 0):
            out.append(f"--noise-sample-time must be a finite number of seconds > 0, got {self.noise_sample_time_s}")
        if self.exit_after_s is not None and not (math.isfinite(self.exit_after_s) and self.exit_after_s > 0):
            out.append(f"--exit-after must be a finite number of seconds > 0, got {self.exit_after_s}")
        if self.estimator is not None and self.estimator not in ESTIMATORS:
            out.append(f"--estimator must be one of {', '.join(ESTIMATORS)}, got {self.estimator!r}")
        if self.signing_key is not None and len(self.signing_key) != 32:
            out.append(f"--signing-key: a key is 32 bytes, got {len(self.signing_key)}")
        names = [lk.name for lk in self.links]
        if len(set(names)) != len(names):
            out.append(f"--gcs/--api: each ground link needs its own name, got {names}")
        if self.params_file is not None:
            why = _unwritable(self.params_file)
            if why:
                out.append(f"--params {self.params_file}: cannot save parameter changes there ({why})")
        for option, path in (("--estimator-csv", self.estimator_csv), ("--law-csv", self.law_csv),
                             ("--captures-csv", self.captures_csv), ("--events-csv", self.events_csv),
                             ("--timing", self.timing_file)):
            why = _unwritable(path) if path else None
            if why:
                out.append(f"{option} {path}: {why}")
        return out


def _unwritable(path: str) -> str | None:
    """Why a file cannot be written at ``path`` (None: it can): a directory in its place, or a
    directory to write it in that is not a writable one."""
    if Path(path).is_dir():
        return "is a directory; give a file name"
    where = Path(path).resolve().parent
    return None if where.is_dir() and os.access(where, os.W_OK) else f"{where} is not a writable directory"
