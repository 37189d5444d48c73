"""What the dashboard shows, as immutable snapshots of the telemetry of a fleet.

``TelemetrySnapshot`` (one instant, every vehicle) and ``VehicleSnapshot`` (one vehicle) are
frozen values in SI units and degrees for display; the views are pure functions of them.
``mavreact.dashboard.tracker.TelemetryTracker`` builds them from pymavlink messages.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

LINK_LOST_S = 3.0  # no heartbeat for longer than this: the link is shown as lost
ERR_WINDOW_S = 60.0  # tracking error history kept (sim seconds)
DEFAULT_ALPHA_NM = 5.0  # RCT_ALPHA until the vehicle says otherwise (paper case 1)
DEFAULT_K_OMEGA = 3.0  # RCT_KW until the vehicle says otherwise


class SigningState(str, enum.Enum):
    """MAVLink 2 signing as seen on the frames received from a vehicle."""

    UNSIGNED = "unsigned"  # no signed frame seen
    SIGNED = "signed"  # every frame seen was signed
    MIXED = "mixed"  # both signed and unsigned frames seen


@dataclass(frozen=True)
class LinkSnapshot:
    """The ground link to one vehicle.

    ``rates_hz`` lists (message name, messages per second over the last few wall seconds),
    highest first; ``lost`` counts frames missing from sequence-number gaps.
    """

    frames: int = 0
    lost: int = 0
    rate_hz: float = 0.0
    rates_hz: tuple[tuple[str, float], ...] = ()
    heartbeat_age_s: float | None = None
    lost_link: bool = True
    signing: SigningState = SigningState.UNSIGNED
    signed_frames: int = 0

    @property
    def loss_pct(self) -> float:
        total = self.frames + self.lost
        return 100.0 * self.lost / total if total else 0.0


@dataclass(frozen=True)
class VehicleSnapshot:
    """One vehicle at one instant. ``None`` means "not received yet".

    Positions NED in m relative to the vehicle's local origin; ``alt_amsl_m`` above mean sea
    level, ``rel_alt_m`` above home; attitude in degrees; body rate norm in rad/s against the
    paper's bound ``alpha / k_omega``; thrust in N and torque in N m against ``alpha``;
    motors normalised to [0, 1]; ``err_history`` is (sim time s, position error m) over the
    last minute; ``statustext`` holds (severity, text) of the last few STATUSTEXT, newest last.
    """

    sysid: int
    mode: str = "?"
    armed: bool = False
    system_status: str = "?"
    sim_time_s: float | None = None
    rtf: float | None = None
    pos_ned_m: tuple[float, float, float] | None = None
    lat_deg: float | None = None
    lon_deg: float | None = None
    alt_amsl_m: float | None = None
    rel_alt_m: float | None = None
    speed_m_s: float | None = None
    attitude_deg: tuple[float, float, float] | None = None  # roll, pitch, yaw
    rate_rad_s: float | None = None
    alpha_nm: float = DEFAULT_ALPHA_NM
    k_omega: float = DEFAULT_K_OMEGA
    params_from_vehicle: bool = False
    thrust_n: float | None = None
    torque_nm: tuple[float, float, float] | None = None
    motors: tuple[float, ...] | None = None
    mission_seq: int | None = None
    mission_total: int | None = None
    dist_to_next_m: float | None = None
    time_to_next_s: float | None = None
    err_m: float | None = None
    err_history: tuple[tuple[float, float], ...] = ()
    statustext: tuple[tuple[int, str], ...] = ()
    crash: str | None = None  # the simulator's "crash: ..." text once the vehicle said it
    link: LinkSnapshot = field(default_factory=LinkSnapshot)
    fence_enabled: bool = False  # SYS_STATUS geofence bit present and enabled
    fence_breached: bool = False  # ... and not healthy (or FENCE_STATUS breach_status)
    fence_breaches: int | None = None  # FENCE_STATUS breach_count
    fence_action: int | None = None  # GF_ACTION, when the vehicle answered it
    estimator: tuple | None = None  # ESTIMATOR_STATUS: (flags, vel, pos_h, pos_v, mag test ratios, pos_h accuracy m)
    gps_ok: bool | None = None  # SYS_STATUS GPS health bit (None: not reported)
    controller: int | None = None  # RCT_CTRL, when the vehicle answered it (None: the paper's law)
    # the feed-forward law's settings, when the vehicle answered them (None: the law's defaults)
    ff_rate_max_rad_s: float | None = None  # RCT_FF_WMAX
    ff_torque_max_nm: float | None = None  # RCT_FF_TMAX
    ff_inertia_kg_m2: tuple | None = None  # RCT_JXX, RCT_JYY, RCT_JZZ (its rate bound depends on J)

    @property
    def controller_name(self) -> str:
        from mavreact.control.controllers import ControllerName
        try:
            return ControllerName.from_code(self.controller or 0).value
        except ValueError:
            return f"RCT_CTRL={self.controller}"

    def controller_bounds(self) -> dict:
        """The flying controller's proven bounds (None where it proves none)."""
        from dataclasses import replace

        from mavreact.control.controllers import controller_bounds
        from mavreact.control.feedforward import DEFAULT_FEEDFORWARD
        from mavreact.control.gains import Gains
        known = {k: v for k, v in (("rate_max_rad_s", self.ff_rate_max_rad_s),
                                   ("torque_max_nm", self.ff_torque_max_nm),
                                   ("inertia_kg_m2", self.ff_inertia_kg_m2)) if v is not None}
        try:
            return controller_bounds(self.controller_name, Gains(alpha=self.alpha_nm, k_omega=self.k_omega),
                                     replace(DEFAULT_FEEDFORWARD, **known))
        except ValueError:
            return {"omega_bound_rad_s": None, "torque_bound_nm": None}

    @property
    def rate_bound_rad_s(self) -> float | None:
        """The flying controller's angular-rate bound, rad/s: the paper's alpha / k_omega
        (Theorem 2) for its law, omega_B with feed-forward, None for SE(3)."""
        if not self.controller:
            return self.alpha_nm / self.k_omega
        return self.controller_bounds()["omega_bound_rad_s"]

    @property
    def torque_norm_nm(self) -> float | None:
        if self.torque_nm is None:
            return None
        return math.sqrt(sum(c * c for c in self.torque_nm))

    @property
    def height_m(self) -> float | None:
        """Height above home: relative altitude, else minus the NED down coordinate."""
        if self.rel_alt_m is not None:
            return self.rel_alt_m
        return -self.pos_ned_m[2] if self.pos_ned_m is not None else None


@dataclass(frozen=True)
class TelemetrySnapshot:
    """Every vehicle heard from, by sysid, at wall time ``wall_s``."""

    wall_s: float
    vehicles: tuple[VehicleSnapshot, ...] = ()

    def vehicle(self, sysid: int) -> VehicleSnapshot | None:
        for v in self.vehicles:
            if v.sysid == sysid:
                return v
        return None
