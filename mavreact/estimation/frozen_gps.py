"""A GPS receiver whose data froze: the same fix over and over while the baro says the vehicle moves.

A live receiver's fixes differ from one to the next: its noise alone moves the position by
centimetres (1e-7 deg is 1.1 cm) and the velocity by cm/s. A receiver that hangs, or a link
that replays its last message (PX4 SITL's ``FAILURE_TYPE_STUCK`` for GPS, mavreact's
``fault inject gps stuck``), repeats the fix bit for bit under new timestamps. Fused, such
fixes pin the filter's position and velocity (a frozen vertical velocity of 0 fused at its
0.05 m/s noise outweighs the baro), and the vehicle drifts, climbs or falls while its estimate
holds still.

The fixes are taken as frozen once ``FROZEN_MIN_FIXES`` have repeated while the baro moved by
more than ``FROZEN_BARO_M`` within ``FROZEN_BARO_WINDOW_US`` (five times the baro's 0.1 m noise:
a vehicle that really stands still, on the ground, keeps its baro within that, and a receiver's
static hold there repeats its fix legitimately). Frozen fixes are refused as failed ones are
(``EstimatorHealth.gps_frozen``), so the vehicle dead-reckons and PX4's no-position failsafe
holds and lands it, as with GPS lost. The first fix that differs is a live receiver again.
"""
from __future__ import annotations

from mavreact.estimation.samples import GpsSample

FROZEN_MIN_FIXES = 5
FROZEN_BARO_M = 0.5
FROZEN_BARO_WINDOW_US = 30_000_000


class FrozenFixWatch:
    """Follows the repeated HIL_GPS fixes; ``update`` says whether the fixes are frozen."""

    def __init__(self) -> None:
        self._key: tuple | None = None
        self._repeats = 0
        self._baro_anchor: tuple[int, float] | None = None  # (sim time us, baro altitude m)
        self.frozen = False

    def update(self, msg: GpsSample, t_us: int, baro_alt_m: float | None) -> bool:
        """One fix (position and velocity compared) and the latest baro altitude."""
        key = (msg.lat_deg, msg.lon_deg, msg.alt_m, msg.vel_ned_m_s)
        if key != self._key:
            self._key, self._repeats, self.frozen = key, 1, False
            self._baro_anchor = None if baro_alt_m is None else (t_us, baro_alt_m)
            return False
        self._repeats += 1
        if self.frozen or baro_alt_m is None:
            return self.frozen
        anchor = self._baro_anchor
        if anchor is None or t_us - anchor[0] > FROZEN_BARO_WINDOW_US:
            self._baro_anchor = anchor = (t_us, baro_alt_m)  # a slow baro drift never adds up
        if self._repeats >= FROZEN_MIN_FIXES and abs(baro_alt_m - anchor[1]) > FROZEN_BARO_M:
            self.frozen = True
        return self.frozen
