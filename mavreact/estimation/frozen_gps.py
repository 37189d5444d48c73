"""A GPS receiver whose data froze: the same fix over and over while the baro says the vehicle moves.

A live receiver's fixes differ from one to the next: its noise alone moves the position by
centimetres (1e-7 deg is 1.1 cm) and the velocity by cm/s. A receiver that hangs, or a link
that replays its last message (PX4 SITL's ``FAILURE_TYPE_STUCK`` for GPS, mavreact's
``fault inject gps stuck``), repeats the fix bit for bit under new timestamps. Fused, such
fixes pin the filter's position and velocity (a frozen vertical velocity of 0 fused at its
0.05 m/s noise outweighs the baro), and the vehicle drifts, climbs or falls while its estimate
holds still.

In the air (the baro more than ``in_air.IN_AIR_BARO_HEIGHT_M`` above the origin) the fixes are
taken as frozen once ``FROZEN_MIN_FIXES`` have repeated bit for bit: a flying receiver's fix
never does (its noise and the vehicle's own sway move it every fix), so the freeze is found
within half a second at 10 Hz and the frozen fixes are fused for no longer, where waiting for
the baro to move took 3-12 s in a hover and let the pinned estimate drag the vehicle 15-440 m.
On the ground (a receiver's static hold repeats its fix legitimately) they are frozen once
``FROZEN_MIN_FIXES`` have repeated while the baro moved by more than ``FROZEN_BARO_M`` within
``FROZEN_BARO_WINDOW_US`` (five times the baro's 0.1 m noise: a vehicle that really stands
still keeps its baro within that). Frozen fixes are refused as failed ones are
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

    def update(self, msg: GpsSample, t_us: int, baro_alt_m: float | None, flying: bool = False) -> bool:
        """One fix (position and velocity compared), the latest baro altitude and whether the
        baro says the vehicle is in the air."""
        key = (msg.lat_deg, msg.lon_deg, msg.alt_m, msg.vel_ned_m_s)
        if key != self._key:
            self._key, self._repeats, self.frozen = key, 1, False
            self._baro_anchor = None if baro_alt_m is None else (t_us, baro_alt_m)
            return False
        self._repeats += 1
        if flying and self._repeats >= FROZEN_MIN_FIXES:
            self.frozen = True
        if self.frozen or baro_alt_m is None:
            return self.frozen
        anchor = self._baro_anchor
        if anchor is None or t_us - anchor[0] > FROZEN_BARO_WINDOW_US:
            self._baro_anchor = anchor = (t_us, baro_alt_m)  # a slow baro drift never adds up
        if self._repeats >= FROZEN_MIN_FIXES and abs(baro_alt_m - anchor[1]) > FROZEN_BARO_M:
            self.frozen = True
        return self.frozen
